/* The input-signal sources of an exported container FMU: one FMI 2.0 co-simulation FMU
 * whose Real outputs are a scenario's input signals (eha-cosim export-fmu,
 * docs/exchange.md "Container FMU").
 *
 * Model independent: the signals, the container's fixed step and the GUID come from the
 * generated sources_data.h (eha_cosim/exchange/sources.py). Value references:
 *   Real    0 .. SRC_N-1        outputs, the signals (unit: that of the driven input)
 *   Real    SRC_N .. 2 SRC_N-1  inputs, the external values of the same signals
 *   Boolean 0                   parameter use_external_inputs (fixed, start false)
 *   Boolean 1 .. SRC_N          parameters use_external.<input i-1> (fixed, start false)
 * Output i is external input i (direct feedthrough) when use_external_inputs or its own
 * use_external.<input> is true, else signal i at the current time: one input can be
 * given from outside while the others keep the scenario's signals.
 *
 * Time: the signals are evaluated on the grid t0 + k*SRC_GRID_STEP (t0 from
 * fmi2SetupExperiment), the communication points of eha-cosim's master, so that a step
 * at t = 0.05 s switches at the same point whatever rounding the importer's time has
 * (the container adds its step to its time, our master multiplies). A time farther than
 * 1e-3 steps from that grid is used as it is. Each formula is written as in
 * eha_cosim/scenario/signals.py, operation for operation.
 *
 * Modes (FMI 2.0 section 4.2.4, reduced to what this FMU has): instantiated ->
 * initialization -> step -> terminated; a call out of sequence returns fmi2Error and is
 * logged. FMU state, derivatives and the asynchronous status calls are not supported
 * (capability flags false in the modelDescription): they return fmi2Error. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { SRC_CONSTANT, SRC_STEP, SRC_RAMP, SRC_SQUARE, SRC_SINE, SRC_CHIRP, SRC_TABLE };

/* one signal; the fields a kind does not use stay 0 */
typedef struct {
    int kind;
    double value;     /* constant: value; step, ramp: height; square, sine, chirp: amplitude */
    double offset;    /* held outside the active interval */
    double start;     /* step: time; others: start of the active interval [s] */
    double duration;  /* ramp (has_duration), chirp [s] */
    int has_duration; /* ramp: 0 = slope only (no end) */
    double slope;     /* ramp [unit/s] */
    double frequency; /* square, sine: frequency; chirp: f0 [Hz] */
    double f1;        /* chirp: end frequency [Hz] */
    double duty;      /* square: fraction of the period at +amplitude */
    double phase;     /* sine [rad] */
    double stop;      /* square, sine (has_stop): end of the active interval [s] */
    int has_stop;
    int logarithmic; /* chirp: 0 linear, 1 logarithmic sweep */
    int n;           /* table: number of points */
    const double *t; /* table: strictly increasing times [s] */
    const double *v; /* table: values */
} src_signal;

#include "sources_data.h"

#define SRC_PI 3.141592653589793

/* linear interpolation, held at the ends: numpy.interp, case for case */
static double table(const src_signal *s, double t) {
    const double *x = s->t, *y = s->v;
    int lo = 0, hi = s->n - 1;
    if (!(t > x[0])) return y[0]; /* t <= x[0] (numpy: left value; equal: y[0]) */
    if (t >= x[hi]) return y[hi];
    while (hi - lo > 1) { /* x[lo] < t < x[hi] */
        int mid = lo + (hi - lo) / 2;
        if (x[mid] <= t) lo = mid;
        else hi = mid;
    }
    if (t == x[lo]) return y[lo];
    return (y[lo + 1] - y[lo]) / (x[lo + 1] - x[lo]) * (t - x[lo]) + y[lo];
}

static int active(const src_signal *s, double t) {
    return t >= s->start && (!s->has_stop || t < s->stop);
}

static double signal_value(const src_signal *s, double t) {
    switch (s->kind) {
    case SRC_CONSTANT:
        return s->value;
    case SRC_STEP:
        return t >= s->start ? s->offset + s->value : s->offset;
    case SRC_RAMP: {
        double dt = t - s->start > 0.0 ? t - s->start : 0.0;
        double r;
        if (!s->has_duration) return s->offset + s->slope * dt;
        r = dt / s->duration;
        return s->offset + s->value * (r < 1.0 ? r : 1.0);
    }
    case SRC_SQUARE: {
        /* numpy.mod(x, 1.0): the remainder with the sign of the divisor */
        double frac = fmod((t - s->start) * s->frequency, 1.0);
        if (frac < 0.0) frac += 1.0;
        if (!active(s, t)) return s->offset;
        return (frac < s->duty ? s->value : -s->value) + s->offset;
    }
    case SRC_SINE:
        if (!active(s, t)) return s->offset;
        return s->offset + s->value * sin(2 * SRC_PI * s->frequency * (t - s->start) + s->phase);
    case SRC_CHIRP: {
        /* the integrated phase (signals.py Chirp): linear f = f0 + (f1 - f0) tau/T,
         * logarithmic f = f0 k^(tau/T) */
        double tau = t - s->start, T = s->duration, f0 = s->frequency, ph;
        if (tau < 0.0 || tau > T) return s->offset;
        if (!s->logarithmic) {
            ph = 2 * SRC_PI * (f0 * tau + (s->f1 - f0) * (tau * tau) / (2 * T));
        } else {
            double lk = log(s->f1 / f0);
            if (fabs(lk) < 1e-12) ph = 2 * SRC_PI * f0 * tau;
            else ph = 2 * SRC_PI * f0 * T * expm1(lk * tau / T) / lk;
        }
        return s->offset + s->value * sin(ph);
    }
    case SRC_TABLE:
        return table(s, t);
    }
    return NAN;
}

typedef enum { M_INSTANTIATED, M_INIT, M_STEP, M_TERMINATED } mode_t_;

static const char *MODE_NAMES[] = {"instantiated", "initialization", "step", "terminated"};

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logging;
    mode_t_ mode;
    double t0;   /* start time (fmi2SetupExperiment) [s] */
    double time; /* current time, on the grid where it is close to it [s] */
    fmi2Boolean external;                       /* every input from outside */
    fmi2Boolean external_one[SRC_N > 0 ? SRC_N : 1]; /* input i from outside */
    double u[SRC_N > 0 ? SRC_N : 1];
} inst;

static void logmsg(inst *c, fmi2Status st, const char *fmt, const char *a, const char *b) {
    char buf[256];
    if (c == NULL || c->cb.logger == NULL) return;
    snprintf(buf, sizeof buf, fmt, a, b);
    c->cb.logger(c->cb.componentEnvironment, c->name, st, st == fmi2Error ? "logError" : "logAll",
                 "%s", buf);
}

/* 1 if the call is allowed in the instance's current mode (mask of modes), else logged */
static int allowed(inst *c, const char *fn, unsigned modes) {
    if (c == NULL) return 0;
    if (modes & (1u << c->mode)) return 1;
    logmsg(c, fmi2Error, "%s: not allowed in %s mode", fn, MODE_NAMES[c->mode]);
    return 0;
}

#define IN(m) (1u << (m))
#define ANY (IN(M_INSTANTIATED) | IN(M_INIT) | IN(M_STEP) | IN(M_TERMINATED))

static double on_grid(const inst *c, double t) {
    double k = floor((t - c->t0) / SRC_GRID_STEP + 0.5);
    double g = c->t0 + k * SRC_GRID_STEP;
    return fabs(g - t) <= 1e-3 * SRC_GRID_STEP ? g : t;
}

static double output(const inst *c, int i) {
    return (c->external || c->external_one[i]) ? c->u[i]
                                                : signal_value(&SRC_SIGNALS[i], c->time);
}

/* ---- FMI 2.0 common functions ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    inst *c = (inst *)comp;
    (void)n;
    (void)categories;
    if (!allowed(c, "fmi2SetDebugLogging", ANY)) return fmi2Error;
    c->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    inst *c;
    int i;
    (void)resources;
    (void)visible;
    if (cb == NULL || cb->allocateMemory == NULL || cb->freeMemory == NULL) return NULL;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, SRC_GUID) != 0) {
        if (cb->logger)
            cb->logger(cb->componentEnvironment, name ? name : "?", fmi2Error, "logError",
                       "fmi2Instantiate: %s",
                       type != fmi2CoSimulation ? "only co-simulation is supported"
                                                : "the GUID does not match this FMU's");
        return NULL;
    }
    c = (inst *)cb->allocateMemory(1, sizeof(inst));
    if (c == NULL) return NULL;
    c->cb = *cb;
    c->name = (char *)cb->allocateMemory(strlen(name ? name : "") + 1, 1);
    if (c->name == NULL) {
        cb->freeMemory(c);
        return NULL;
    }
    strcpy(c->name, name ? name : "");
    c->logging = logging;
    c->mode = M_INSTANTIATED;
    c->t0 = c->time = 0.0;
    c->external = fmi2False;
    for (i = 0; i < SRC_N; i++) {
        c->external_one[i] = fmi2False;
        c->u[i] = SRC_U_START[i];
    }
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    inst *c = (inst *)comp;
    if (c == NULL) return;
    c->cb.freeMemory(c->name);
    c->cb.freeMemory(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real tStart, fmi2Boolean stopDefined, fmi2Real tStop) {
    inst *c = (inst *)comp;
    (void)tolDefined;
    (void)tol;
    (void)stopDefined;
    (void)tStop;
    if (!allowed(c, "fmi2SetupExperiment", IN(M_INSTANTIATED))) return fmi2Error;
    c->t0 = c->time = tStart;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    inst *c = (inst *)comp;
    if (!allowed(c, "fmi2EnterInitializationMode", IN(M_INSTANTIATED))) return fmi2Error;
    c->mode = M_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    inst *c = (inst *)comp;
    if (!allowed(c, "fmi2ExitInitializationMode", IN(M_INIT))) return fmi2Error;
    c->mode = M_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    inst *c = (inst *)comp;
    if (!allowed(c, "fmi2Terminate", IN(M_STEP))) return fmi2Error;
    c->mode = M_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    inst *c = (inst *)comp;
    int i;
    if (!allowed(c, "fmi2Reset", ANY)) return fmi2Error;
    c->mode = M_INSTANTIATED;
    c->t0 = c->time = 0.0;
    c->external = fmi2False;
    for (i = 0; i < SRC_N; i++) {
        c->external_one[i] = fmi2False;
        c->u[i] = SRC_U_START[i];
    }
    return fmi2OK;
}

/* ---- variables ---- */

#define VR_ERROR(fn, what)                                                                    \
    do {                                                                                      \
        logmsg(c, fmi2Error, "%s: %s", fn, what);                                             \
        return fmi2Error;                                                                     \
    } while (0)

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    inst *c = (inst *)comp;
    size_t k;
    if (!allowed(c, "fmi2GetReal", ANY)) return fmi2Error;
    if (n > 0 && (vr == NULL || value == NULL)) VR_ERROR("fmi2GetReal", "null argument");
    for (k = 0; k < n; k++) {
        if (vr[k] < (fmi2ValueReference)SRC_N) value[k] = output(c, (int)vr[k]);
        else if (vr[k] < (fmi2ValueReference)(2 * SRC_N)) value[k] = c->u[vr[k] - SRC_N];
        else VR_ERROR("fmi2GetReal", "unknown value reference");
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    inst *c = (inst *)comp;
    size_t k;
    if (!allowed(c, "fmi2SetReal", IN(M_INSTANTIATED) | IN(M_INIT) | IN(M_STEP)))
        return fmi2Error;
    if (n > 0 && (vr == NULL || value == NULL)) VR_ERROR("fmi2SetReal", "null argument");
    for (k = 0; k < n; k++) {
        if (vr[k] < (fmi2ValueReference)SRC_N || vr[k] >= (fmi2ValueReference)(2 * SRC_N))
            VR_ERROR("fmi2SetReal", "only the external inputs can be set");
        c->u[vr[k] - SRC_N] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    inst *c = (inst *)comp;
    size_t k;
    if (!allowed(c, "fmi2GetBoolean", ANY)) return fmi2Error;
    if (n > 0 && (vr == NULL || value == NULL)) VR_ERROR("fmi2GetBoolean", "null argument");
    for (k = 0; k < n; k++) {
        if (vr[k] > (fmi2ValueReference)SRC_N)
            VR_ERROR("fmi2GetBoolean", "unknown value reference");
        value[k] = vr[k] == 0 ? c->external : c->external_one[vr[k] - 1];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    inst *c = (inst *)comp;
    size_t k;
    /* the use_external switches are fixed parameters: before the end of initialization only */
    if (!allowed(c, "fmi2SetBoolean", IN(M_INSTANTIATED) | IN(M_INIT))) return fmi2Error;
    if (n > 0 && (vr == NULL || value == NULL)) VR_ERROR("fmi2SetBoolean", "null argument");
    for (k = 0; k < n; k++) {
        if (vr[k] > (fmi2ValueReference)SRC_N)
            VR_ERROR("fmi2SetBoolean", "unknown value reference");
        if (vr[k] == 0) c->external = value[k] ? fmi2True : fmi2False;
        else c->external_one[vr[k] - 1] = value[k] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    inst *c = (inst *)comp;
    (void)vr;
    (void)value;
    if (!allowed(c, "fmi2GetInteger", ANY)) return fmi2Error;
    if (n > 0) VR_ERROR("fmi2GetInteger", "this FMU has no Integer variable");
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    inst *c = (inst *)comp;
    (void)vr;
    (void)value;
    if (!allowed(c, "fmi2SetInteger", ANY)) return fmi2Error;
    if (n > 0) VR_ERROR("fmi2SetInteger", "this FMU has no Integer variable");
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    inst *c = (inst *)comp;
    (void)vr;
    (void)value;
    if (!allowed(c, "fmi2GetString", ANY)) return fmi2Error;
    if (n > 0) VR_ERROR("fmi2GetString", "this FMU has no String variable");
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    inst *c = (inst *)comp;
    (void)vr;
    (void)value;
    if (!allowed(c, "fmi2SetString", ANY)) return fmi2Error;
    if (n > 0) VR_ERROR("fmi2SetString", "this FMU has no String variable");
    return fmi2OK;
}

/* ---- co-simulation ---- */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    inst *c = (inst *)comp;
    (void)noSetPrior;
    if (!allowed(c, "fmi2DoStep", IN(M_STEP))) return fmi2Error;
    if (!(h >= 0.0)) VR_ERROR("fmi2DoStep", "negative communication step size");
    c->time = on_grid(c, t + h);
    return fmi2OK;
}

/* ---- not supported (capability flags false) ---- */

#define UNSUPPORTED(fn)                                                                       \
    do {                                                                                      \
        inst *c = (inst *)comp;                                                               \
        if (c != NULL) logmsg(c, fmi2Error, "%s: %s", fn, "not supported by this FMU");       \
        return fmi2Error;                                                                     \
    } while (0)

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *s) {
    (void)s;
    UNSUPPORTED("fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate s) {
    (void)s;
    UNSUPPORTED("fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *s) {
    (void)s;
    UNSUPPORTED("fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate s, size_t *n) {
    (void)s;
    (void)n;
    UNSUPPORTED("fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s;
    (void)b;
    (void)n;
    UNSUPPORTED("fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)s;
    (void)b;
    (void)n;
    UNSUPPORTED("fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)du;
    (void)dz;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component comp) { UNSUPPORTED("fmi2CancelStep"); }
fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind k, fmi2Status *v) {
    (void)k;
    (void)v;
    UNSUPPORTED("fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind k, fmi2Real *v) {
    (void)k;
    (void)v;
    UNSUPPORTED("fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k;
    (void)v;
    UNSUPPORTED("fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)k;
    (void)v;
    UNSUPPORTED("fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind k, fmi2String *v) {
    (void)k;
    (void)v;
    UNSUPPORTED("fmi2GetStringStatus");
}
