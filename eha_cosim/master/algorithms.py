"""Coupling algorithms. Each is a small class with one interface:

    algorithm.requirements(sim) -> [(capability flag, reason)]   checked for every FMU it steps
    algorithm.setup(sim)                                           once, before the loop
    algorithm.step(sim, t, h) -> StepReport                        one macro step [t, t+h]

`sim` is the running `CoSimulation` runtime (see cosim.py); algorithms use only its
primitives: `sim.fast` (plans of the FMUs stepped every macro step, in Gauss-Seidel
order), `sim.set_inputs(p, t, fresh)`, `sim.do_step(p, t, h)`, `sim.read(p, t)`,
`sim.save(slot)`, `sim.restore(slot)`, `sim.vals` (all exchanged values) and
`sim.coupled_dst` / `sim.coupled_src` (indices of the coupled inputs among the fast FMUs
and of the outputs that feed them).

FMUs with a step multiple k > 1 (e.g. a 1 kHz controller beside 10 kHz plants) are not
the algorithm's business: the master samples them at their own instants (inputs at t,
outputs at t, doStep(t, k*h)) before the fast FMUs step, and holds their outputs between.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["StepReport", "Algorithm", "Jacobi", "GaussSeidel", "Iterative", "make_algorithm"]


@dataclass
class StepReport:
    h: float                      # the macro step taken (or attempted, when not accepted)
    accepted: bool = True
    iterations: int = 1
    residual: float = 0.0         # scaled interface residual of the last iteration (<= 1: converged)
    converged: bool = True
    error: float = math.nan       # scaled Richardson estimate of the coupling error (<= 1: within tolerance)
    h_next: float | None = None   # proposed next macro step (adaptive)


class Algorithm:
    name = "algorithm"
    variable_step = False   # may change the macro step (needs canHandleVariableCommunicationStepSize)

    def requirements(self, sim) -> list[tuple[str, str]]:
        return []

    def setup(self, sim) -> None:
        pass

    def step(self, sim, t: float, h: float) -> StepReport:  # pragma: no cover - interface
        raise NotImplementedError

    def __repr__(self):
        return f"{type(self).__name__}()"


class Jacobi(Algorithm):
    """All FMUs step in parallel on the values exchanged at the start of the step."""

    name = "jacobi"

    def step(self, sim, t, h):
        fast = sim.fast
        for p in fast:
            sim.set_inputs(p, t, False)
        for p in fast:
            sim.do_step(p, t, h)
        for p in fast:
            sim.read(p, t + h)
        rep = sim._report
        rep.h = h
        return rep


class GaussSeidel(Algorithm):
    """FMUs step one after the other in the order of the connection graph
    (`SystemDescription.gauss_seidel_order()`); each uses the outputs already updated in
    this step and the previous (or extrapolated) outputs of the FMUs that follow it."""

    name = "gauss-seidel"

    def step(self, sim, t, h):
        th = t + h
        for p in sim.fast:
            sim.set_inputs(p, t, True)
            sim.do_step(p, t, h)
            sim.read(p, th)
        rep = sim._report
        rep.h = h
        return rep


class Iterative(Algorithm):
    """Iterative coupling with rollback (fmi2GetFMUstate / fmi2SetFMUstate).

    Each macro step starts with a Gauss-Seidel sweep, then repeats the step from the saved
    state with the coupled inputs held at the interface value computed from the partners'
    outputs, until the scaled change of those inputs is below `tolerance` (relative, with
    per-variable scales) or `max_iterations` is reached.

    interface: "mid" holds each coupled input at the mean of the partner's output at t and
               at t+h (second order, keeps oscillators' energy); "end" holds it at the value
               at t+h (first order, implicit-Euler-like, damps).
    error_estimate: Richardson step doubling: the step is also taken as two half steps
               (the more accurate half-step result is kept); the difference / (2^p - 1) of
               the coupled outputs, scaled by error_rtol*|y| + error_atol*nominal, is
               reported (<= 1: within tolerance).
    adaptive:  change the macro step from that estimate (between h_min and h_max; a step
               whose estimate exceeds 1 is rejected and retried smaller).
    """

    name = "iterative"

    def __init__(self, tolerance=1e-8, max_iterations=20, interface="mid", relaxation=1.0,
                 error_estimate=False, adaptive=False, error_rtol=1e-4, error_atol=1e-6,
                 h_min=None, h_max=None, safety=0.9):
        if interface not in ("mid", "end"):
            from .errors import MasterError
            raise MasterError(f"Iterative: interface '{interface}': expected 'mid' or 'end'")
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.interface = interface
        self.relaxation = float(relaxation)
        self.adaptive = bool(adaptive)
        self.error_estimate = bool(error_estimate) or self.adaptive
        self.error_rtol, self.error_atol = float(error_rtol), float(error_atol)
        self.h_min, self.h_max, self.safety = h_min, h_max, safety
        self.order = 2 if interface == "mid" else 1
        self.variable_step = self.error_estimate

    def __repr__(self):
        return (f"Iterative(tolerance={self.tolerance:g}, max_iterations={self.max_iterations}, "
                f"interface={self.interface!r}, adaptive={self.adaptive})")

    def requirements(self, sim):
        req = [("canGetAndSetFMUstate", "the Iterative algorithm rolls the FMUs back with fmi2GetFMUstate/fmi2SetFMUstate")]
        if self.error_estimate:
            req.append(("canHandleVariableCommunicationStepSize",
                        "the Richardson error estimate / adaptive macro step changes the communication step"))
        return req

    def setup(self, sim):
        self._cd = sim.coupled_dst
        self._cs = sim.coupled_src
        self._nom = np.maximum(np.abs(sim.vals[self._cs]), sim.coupled_nominal)
        self.not_converged = 0
        self.max_residual = 0.0

    def _scale(self, u):
        np.maximum(self._nom, np.abs(u), out=self._nom)
        return self._nom

    def _iterated(self, sim, t, h):
        vals = sim.vals
        cd, cs = self._cd, self._cs
        fast = sim.fast
        sim.save("it", t)
        y0 = vals[cs].copy()
        th = t + h
        for p in fast:                       # predictor: a Gauss-Seidel sweep
            sim.set_inputs(p, t, True)
            sim.do_step(p, t, h, False)
            sim.read(p, th)
        if cd.size == 0:
            return 1, 0.0, True
        u_prev = vals[cd].copy()
        res = math.inf
        it = 1
        mid = self.interface == "mid"
        while True:
            y = vals[cs]
            u = 0.5 * (y0 + y) if mid else y.copy()
            if self.relaxation != 1.0:
                u = u_prev + self.relaxation * (u - u_prev)
            scale = self._scale(u)
            res = float(np.max(np.abs(u - u_prev) / scale)) / self.tolerance
            if not math.isfinite(res):
                res = math.inf
                break
            if res <= 1.0 or it >= self.max_iterations:
                break
            sim.restore("it", t)
            vals[cd] = u
            for p in fast:
                sim.set_inputs(p, t, None)   # None: coupled inputs already in vals
                sim.do_step(p, t, h, False)
            for p in fast:
                sim.read(p, th)
            u_prev = u
            it += 1
        conv = res <= 1.0
        if not conv:
            self.not_converged += 1
        if res > self.max_residual and math.isfinite(res):
            self.max_residual = res
        return it, res, conv

    def step(self, sim, t, h):
        if not self.error_estimate:
            it, res, conv = self._iterated(sim, t, h)
            return StepReport(h, True, it, res, conv)
        vals = sim.vals
        cs = self._cs
        sim.save("base", t)
        base = vals.copy()
        it1, r1, c1 = self._iterated(sim, t, h)
        y_full = vals[cs].copy()
        sim.restore("base", t)
        vals[:] = base
        it2, r2, c2 = self._iterated(sim, t, 0.5 * h)
        it3, r3, c3 = self._iterated(sim, t + 0.5 * h, 0.5 * h)
        y_half = vals[cs]
        den = (2 ** self.order - 1) * (self.error_rtol * np.abs(y_half) + self.error_atol * self._nom)
        err = float(np.max(np.abs(y_full - y_half) / den)) if cs.size else 0.0
        if not math.isfinite(err):
            err = math.inf
        rep = StepReport(h, True, it1 + it2 + it3, max(r1, r2, r3), c1 and c2 and c3, err)
        if self.adaptive:
            h_min = self.h_min if self.h_min is not None else sim.step * 1e-3
            h_max = self.h_max if self.h_max is not None else sim.step * 100
            fac = 2.0 if err == 0 else min(2.0, max(0.2, self.safety * err ** (-1.0 / (self.order + 1))))
            rep.h_next = min(h_max, max(h_min, h * fac))
            if err > 1.0 and h > h_min * (1 + 1e-9):
                sim.restore("base", t)
                vals[:] = base
                rep.accepted = False
        return rep


def make_algorithm(spec, **options) -> Algorithm:
    """An Algorithm from a name ('jacobi', 'gauss-seidel'/'gs', 'iterative') or an instance."""
    if isinstance(spec, Algorithm):
        return spec
    key = str(spec).lower().replace("_", "-").replace(" ", "-")
    if key in ("jacobi",):
        return Jacobi()
    if key in ("gauss-seidel", "gaussseidel", "gs", "seidel"):
        return GaussSeidel()
    if key in ("iterative", "iteration", "strong", "implicit"):
        return Iterative(**options)
    from .errors import MasterError
    raise MasterError(f"unknown coupling algorithm '{spec}': expected jacobi, gauss-seidel or iterative")
