"""Optional compiled inner loop for the fixed-step Jacobi and Gauss-Seidel algorithms.

The Python loop costs ~4-6 us per FMU per macro step (ctypes argument conversion and
interpreter overhead), more than our FMUs' own work. This kernel runs the same loop in C,
calling the fmi2SetReal/fmi2DoStep/fmi2GetReal pointers fmpy loaded, with the same
semantics as `CoSimulation`'s Python path (which stays the reference and the fallback:
no compiler, FMI 3.0 FMUs, the Iterative algorithm, `use_kernel=False`).
It is compiled once with the system C compiler into a per-user cache directory.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from ctypes import POINTER, c_double, c_int, c_uint, c_void_p
from pathlib import Path

SOURCE = r"""
#include <math.h>
#include <stddef.h>
typedef int (*setR_t)(void*, const unsigned*, size_t, const double*);
typedef int (*getR_t)(void*, const unsigned*, size_t, double*);
typedef int (*doS_t)(void*, double, double, int);

typedef struct {
    void *comp; void *set; void *get; void *step;
    int multiple; int can_var; int read_after;
    int nw; const unsigned *wvr; int woff;
    int nr; const unsigned *rvr; int roff;
    int nplain; const int *plain_d; const int *plain_s;
    int nstale; const int *stale_d; const int *stale_s;
} KFmu;

/* fail[0]=kind (1 diverged, 2 fmu error), [1]=fmu index (fast: i, slow: 1000+i),
   [2]=function (0 set, 1 get, 2 step), [3]=status, [4]=column */
static inline void cp(double *v, const KFmu *f, double r, const double *y0) {
    for (int k = 0; k < f->nplain; k++) v[f->plain_d[k]] = v[f->plain_s[k]];
    if (r != 0.0) {
        for (int k = 0; k < f->nstale; k++) { double x = v[f->stale_s[k]]; v[f->stale_d[k]] = x + r * (x - y0[f->stale_s[k]]); }
    } else {
        for (int k = 0; k < f->nstale; k++) v[f->stale_d[k]] = v[f->stale_s[k]];
    }
}

#define CALLSET(f, i, code) do { int st_ = ((setR_t)(f)->set)((f)->comp, (f)->wvr, (size_t)(f)->nw, v + (f)->woff); \
    if (st_ > 1) { fail[0]=2; fail[1]=(i); fail[2]=0; fail[3]=st_; return n; } } while (0)
#define CALLGET(f, i) do { int st_ = ((getR_t)(f)->get)((f)->comp, (f)->rvr, (size_t)(f)->nr, v + (f)->roff); \
    if (st_ > 1) { fail[0]=2; fail[1]=(i); fail[2]=1; fail[3]=st_; return n; } } while (0)
#define CALLSTEP(f, i, tt, hh) do { int st_ = ((doS_t)(f)->step)((f)->comp, (tt), (hh), 1); \
    if (st_ > 1) { fail[0]=2; fail[1]=(i); fail[2]=2; fail[3]=st_; return n; } } while (0)

int eha_run(int mode, int nfast, const KFmu *fast, int nslow, const KFmu *slow,
            double *v, int nv, double *y0, double *ystart, int extrap, double *hprev_io, int *hist_io,
            const double *tgrid, int n0, int n1, double h, double t1,
            int next, const int *ext_idx, const double *ext_table,
            int nrec, const int *rec_cols, double *rec, const double *lim, int *fail)
{
    double h_prev = *hprev_io; int hist = *hist_io;
    int n;
    for (n = n0; n < n1; n++) {
        double t = tgrid[n], hn = tgrid[n + 1] - t, th = tgrid[n + 1];
        double r = (extrap && hist) ? 0.5 * hn / h_prev : 0.0;
        for (int i = 0; i < nslow; i++) {
            const KFmu *f = &slow[i];
            if (n % f->multiple) continue;
            for (int k = 0; k < f->nplain; k++) v[f->plain_d[k]] = v[f->plain_s[k]];
            CALLSET(f, 1000 + i, 0);
            if (!f->read_after) CALLGET(f, 1000 + i);
            double hs = f->multiple * h;
            if (t + hs > t1 + 1e-9 * h && f->can_var) hs = t1 - t;
            CALLSTEP(f, 1000 + i, t, hs);
            if (f->read_after) CALLGET(f, 1000 + i);
        }
        if (mode == 0) {
            for (int i = 0; i < nfast; i++) { cp(v, &fast[i], r, y0); CALLSET(&fast[i], i, 0); }
            for (int i = 0; i < nfast; i++) CALLSTEP(&fast[i], i, t, hn);
            for (int i = 0; i < nfast; i++) CALLGET(&fast[i], i);
        } else {
            for (int i = 0; i < nfast; i++) {
                cp(v, &fast[i], r, y0); CALLSET(&fast[i], i, 0); CALLSTEP(&fast[i], i, t, hn); CALLGET(&fast[i], i);
            }
        }
        for (int k = 0; k < next; k++) v[ext_idx[k]] = ext_table[(size_t)(n + 1) * next + k];
        if (extrap) { for (int k = 0; k < nv; k++) { y0[k] = ystart[k]; ystart[k] = v[k]; } hist = 1; }
        h_prev = hn;
        double *row = rec + (size_t)(n + 1) * nrec;
        for (int k = 0; k < nrec; k++) row[k] = v[rec_cols[k]];
        for (int k = 0; k < nv; k++) {
            if (!(fabs(v[k]) <= lim[k])) { fail[0] = 1; fail[4] = k; *hprev_io = h_prev; *hist_io = hist; return n + 1; }
        }
    }
    *hprev_io = h_prev; *hist_io = hist;
    return n;
}
"""


class KFmu(ctypes.Structure):
    _fields_ = [("comp", c_void_p), ("set", c_void_p), ("get", c_void_p), ("step", c_void_p),
                ("multiple", c_int), ("can_var", c_int), ("read_after", c_int),
                ("nw", c_int), ("wvr", POINTER(c_uint)), ("woff", c_int),
                ("nr", c_int), ("rvr", POINTER(c_uint)), ("roff", c_int),
                ("nplain", c_int), ("plain_d", POINTER(c_int)), ("plain_s", POINTER(c_int)),
                ("nstale", c_int), ("stale_d", POINTER(c_int)), ("stale_s", POINTER(c_int))]


_lib = None
_error = None


def load():
    """The compiled kernel (ctypes CDLL) or None when it cannot be built here."""
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    if os.environ.get("EHA_COSIM_NO_KERNEL"):
        _error = "disabled by EHA_COSIM_NO_KERNEL"
        return None
    try:
        key = hashlib.sha1(SOURCE.encode()).hexdigest()[:12]
        base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "eha_cosim"
        try:
            base.mkdir(parents=True, exist_ok=True)
        except OSError:
            base = Path(tempfile.gettempdir()) / f"eha_cosim_{os.getuid()}"
            base.mkdir(parents=True, exist_ok=True)
        so = base / f"kernel_{key}.so"
        if not so.exists():
            src = base / f"kernel_{key}.c"
            src.write_text(SOURCE)
            tmp = base / f"kernel_{key}.{os.getpid()}.so"
            r = subprocess.run([os.environ.get("CC", "cc"), "-O2", "-shared", "-fPIC", "-o", str(tmp), str(src), "-lm"],
                               capture_output=True, text=True, timeout=120)
            if r.returncode:
                raise RuntimeError(r.stderr.strip()[:500])
            os.replace(tmp, so)
        lib = ctypes.CDLL(str(so))
        f = lib.eha_run
        f.restype = c_int
        f.argtypes = [c_int, c_int, POINTER(KFmu), c_int, POINTER(KFmu),
                      c_void_p, c_int, c_void_p, c_void_p, c_int, POINTER(c_double), POINTER(c_int),
                      c_void_p, c_int, c_int, c_double, c_double,
                      c_int, c_void_p, c_void_p,
                      c_int, c_void_p, c_void_p, c_void_p, POINTER(c_int)]
        _lib = lib
    except Exception as e:  # no compiler, read-only cache, ...
        _error = str(e)
        _lib = None
    return _lib


def kfmu(p, plain, stale) -> KFmu:
    """A KFmu for plan `p` (a cosim._Plan with a bound Slave); keeps its arrays alive on p."""
    s = p.slave
    k = KFmu()
    k.comp = s.component
    k.set = ctypes.cast(s._set, c_void_p).value
    k.get = ctypes.cast(s._get, c_void_p).value
    k.step = ctypes.cast(s._do, c_void_p).value
    k.multiple = p.multiple
    k.can_var = int(p.info.capability("canHandleVariableCommunicationStepSize"))
    k.read_after = int(getattr(p, "read_after", 0))
    k.nw, k.woff = p.wr[1], p.i_off
    k.wvr = ctypes.cast(p.wr[0], POINTER(c_uint))
    k.nr, k.roff = p.rd[1], p.o_off
    k.rvr = ctypes.cast(p.rd[0], POINTER(c_uint))
    arrs = []
    for name, pairs in (("plain", plain), ("stale", stale)):
        d = (c_int * max(1, len(pairs)))(*[a for a, b in pairs])
        s_ = (c_int * max(1, len(pairs)))(*[b for a, b in pairs])
        arrs += [d, s_]
        setattr(k, "n" + name, len(pairs))
        setattr(k, name + "_d", ctypes.cast(d, POINTER(c_int)))
        setattr(k, name + "_s", ctypes.cast(s_, POINTER(c_int)))
    p._karrs = arrs
    return k
