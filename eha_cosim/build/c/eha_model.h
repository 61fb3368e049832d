/*
 * Contract between the generated model code and the generic FMI 2.0 CS wrapper.
 *
 * The builder (eha_cosim/build) generates two files per FMU:
 *   model_funcs.c / model_funcs.h  CasADi CodeGenerator output (functions below)
 *   model_data.h                   sizes, start values, value-reference table (this
 *                                  header's macros and arrays, filled in)
 * The wrapper (fmi2_wrapper.c, solver.c) is the same for every FMU.
 *
 * Every generated CasADi function uses the standard CasADi C API:
 *   int  NAME(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
 *   int  NAME_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);
 * All of them are pure (no static state), so several instances are independent.
 *
 * Arguments of the "model" functions, in this order (dense column vectors):
 *   t [1]   time [s]
 *   x [NX]  continuous states
 *   u [NU]  FMU inputs (held constant over a communication step)
 *   p [NP]  real parameters
 *   z [NZ]  discrete variables (changed only at sample instants)
 *   d [ND]  current values of delay(expr_i, tau_i), supplied by the wrapper from history
 *
 *   eha_ode (t,x,u,p,z,d) -> xdot [NX]
 *   eha_jac (t,x,u,p,z,d) -> J [NX*NX]  d(xdot)/dx, dense, column-major
 *   eha_out (t,x,u,p,z,d) -> y [NY]     every exposed non-state variable
 *   eha_dly (t,x,u,p,z,d) -> e [ND]     the delayed expressions expr_i evaluated now
 *   eha_disc(t,x,u,p,z,d) -> zn [NZ]    new values of z at a sample instant (uses z as pre(z))
 *   eha_init(t,u,p)       -> x0 [NX], z0 [NZ]   start values (may depend on parameters)
 *   eha_par (p)           -> tau [ND], clk [2]  delay durations; sample clock {start, period}
 * With NX, NZ or ND equal to 0 the corresponding vectors are empty (pass NULL is fine).
 *
 * Semantics the wrapper implements:
 *  - states integrate xdot = eha_ode(...) with inputs u held; d_i(t) = e_i(t - tau_i)
 *    from a history buffer (constant extrapolation e_i(t0) before start); the history is
 *    part of the FMU state (get/set/serialize restores it exactly);
 *  - if NZ > 0: sample instants t_k = clk[0] + k*clk[1]; at each t_k (including start
 *    time at exitInitializationMode when t_k == start time) z := eha_disc(...); an instant
 *    that coincides (within 1e-9*period) with a communication point t is handled at the
 *    start of doStep(t, h), after the inputs for t have been set;
 *  - x0, z0 come from eha_init at exitInitializationMode unless the importer set a state
 *    (EHA_KIND_STATE) or discrete variable in instantiated/initialization mode.
 */
#ifndef EHA_MODEL_H
#define EHA_MODEL_H

/* Kinds of variables in the value-reference table eha_vars[] of model_data.h */
enum {
    EHA_KIND_PARAM = 0,    /* index into p */
    EHA_KIND_INPUT = 1,    /* index into u */
    EHA_KIND_STATE = 2,    /* index into x */
    EHA_KIND_DERIV = 3,    /* index into xdot (read only) */
    EHA_KIND_OUTPUT = 4,   /* index into y (read only) */
    EHA_KIND_DISCRETE = 5, /* index into z */
    EHA_KIND_SOLVER = 6    /* index into the solver settings, see EHA_SOLVER_* */
};

/* Solver settings exposed as FMU parameters (causality parameter, variability fixed) */
enum {
    EHA_SOLVER_RTOL = 0,   /* "solver.rtol"  relative tolerance [1], default 1e-6 */
    EHA_SOLVER_ATOL = 1,   /* "solver.atol"  absolute tolerance as a fraction of each state's nominal [1], default 1e-6 */
    EHA_SOLVER_HMAX = 2,   /* "solver.h_max" largest internal step [s], default 1e-3 */
    EHA_SOLVER_N = 3
};

typedef struct {
    unsigned int vr;       /* value reference */
    int kind;              /* EHA_KIND_* */
    int index;             /* index into the array of that kind */
    const char* name;      /* FMI variable name, for log messages */
} eha_var_t;

/*
 * model_data.h provides:
 *   #define EHA_MODEL_IDENTIFIER "Name"      (string)
 *   #define EHA_GUID "{...}"
 *   #define EHA_NX .. EHA_NU .. EHA_NP .. EHA_NZ .. EHA_ND .. EHA_NY ..
 *   #define EHA_NVARS ..
 *   static const double eha_p_start[EHA_NP > 0 ? EHA_NP : 1];
 *   static const double eha_u_start[EHA_NU > 0 ? EHA_NU : 1];
 *   static const double eha_x_nominal[EHA_NX > 0 ? EHA_NX : 1];
 *   static const double eha_solver_start[EHA_SOLVER_N];
 *   static const eha_var_t eha_vars[EHA_NVARS];   (sorted by vr)
 *   and includes "model_funcs.h".
 */

#endif
