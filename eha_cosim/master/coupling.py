"""Coupling elements of the non-iterative algorithms: what value a coupled input gets for a
macro step, the energy correction at the power ports, and the step-size control.

**Input kinds.** A Co-Simulation FMU without `canInterpolateInputs` holds an input
constant over the step, so the best constant is the *mean* of the partner's output over
[t, t + H]. The mean of a polynomial through the last exchanged values is a quadrature
rule with the Adams weights (constant step; the kernel and `input_mean` use the
variable-step Newton forms below):

====== ============================================= ============================
kind   the source has                                 the mean of
====== ============================================= ============================
HOLD   a sampled / discrete output, or order 0       y (the latest value)
FRESH1 already stepped to t + H (Gauss-Seidel)       trapezoid y(t), y(t+H): AM2
FRESH2 already stepped to t + H                       parabola y(t-h1), y(t), y(t+H): AM3
STALE1 not stepped yet (at t)                         line y(t-h1), y(t): AB2
STALE2 not stepped yet                                parabola y(t-h1-h2), y(t-h1), y(t): AB3
====== ============================================= ============================

(AM/AB: Adams-Moulton / Adams-Bashforth; constant step: FRESH1 = (y_n + y_n+1)/2,
FRESH2 = (5 y_n+1 + 8 y_n - y_n-1)/12, STALE1 = (3 y_n - y_n-1)/2,
STALE2 = (23 y_n - 16 y_n-1 + 5 y_n-2)/12.) The sampled Controller's command is HOLD:
its value is constant over its sample period. The order falls back while the history is
short (first steps).

**Energy correction** (NEPCE, Benedikt, Watzenig, Hofer 2013, "Modelling and analysis
of the non-iterative coupling process for co-simulation"; its residual energy as in
Sadjina et al. 2017, ECCO): at a power port with flow f (flow side's output) and effort e
(effort side's output), the energy the two sides exchanged in the step differs by

    dE = H (e_in (f_out(t) + f_out(t+H)) / 2 - f_in (e_out(t) + e_out(t+H)) / 2)

(inputs held over the step, outputs trapezoidal). The next step's effort input of the
flow side is corrected so that the flow side gives that energy back:

    e_in <- e_in - g dE f / (H (f^2 + f_n^2))

with f = f_out(t) and a regularised division (f_n = `flow_fraction` x the largest |f| so
far): for |f| >> f_n this is e_in - g dE / (H f), the NEPCE correction; near f = 0 it
fades out instead of dividing by zero. The correction is limited to `clip` x |e_in|: a
motor holding a load (f near 0, e large) early in a run would otherwise get a correction
that destabilises it (measured: the 110 N.m step diverges at 0.12 s without the limit).

**Step-size control** (ECCO, Sadjina et al. 2017, eqs. for the PI controller): the error
indicator is the scaled residual energy of the step over every power port,

    err = max_j |dE_j| / (atol + rtol max(|E_flow side|, |E_effort side|))

and the next step is h_next = h safety err^(-k_I) (err_prev / err)^(k_P), limited to a
change in [min_rate, max_rate] and to [h_min, h_max]. No step is rejected (no rollback).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .cosim import CoSimulation

__all__ = [
    "FRESH1",
    "FRESH2",
    "HOLD",
    "KIND_NAMES",
    "STALE1",
    "STALE2",
    "EnergyCorrection",
    "History",
    "PIStepControl",
    "input_kinds",
    "input_mean",
]

HOLD, FRESH1, FRESH2, STALE1, STALE2 = 0, 2, 3, 4, 5
KIND_NAMES: dict[int, str] = {
    HOLD: "hold",
    FRESH1: "AM2",
    FRESH2: "AM3",
    STALE1: "AB2",
    STALE2: "AB3",
}


def input_mean(
    kind: int,
    y: float,
    ya: float,
    yb: float,
    yc: float,
    H: float,
    h1: float,
    h2: float,
    n_hist: int,
) -> float:
    """The mean over [t, t + H] of the source's polynomial of kind `kind`: y its value now
    (at t + H when FRESH, at t when STALE), ya/yb/yc its values at t, t - h1, t - h1 - h2,
    n_hist how many of ya, yb, yc are known. Same arithmetic as kernel.c's `mean_of`."""
    if kind == FRESH1:  # trapezoid (Adams-Moulton 2)
        return 0.5 * (ya + y)
    if kind == FRESH2:  # parabola's mean (Adams-Moulton 3), Newton form
        if n_hist < 2:
            return 0.5 * (ya + y)
        e1 = (y - ya) / H
        d1 = (ya - yb) / h1
        e2 = (e1 - d1) / (H + h1)
        return 0.5 * (ya + y) - e2 * H * H / 6.0
    if kind == STALE1:  # line's mean (Adams-Bashforth 2)
        if n_hist < 2:
            return y
        r = 0.5 * H / h1
        return y + r * (y - yb)
    if kind == STALE2:  # parabola's mean (Adams-Bashforth 3), Newton form
        if n_hist < 2:
            return y
        d1 = (y - yb) / h1
        if n_hist < 3:
            r = 0.5 * H / h1
            return y + r * (y - yb)
        d1p = (yb - yc) / h2
        d2 = (d1 - d1p) / (h1 + h2)
        return y + 0.5 * H * d1 + d2 * (H * H / 3.0 + 0.5 * h1 * H)
    return y


def input_kinds(
    sim: CoSimulation, sequential: bool, order: int | None
) -> dict[str, list[tuple[int, int, int]]]:
    """Per fast FMU (by name): [(dst index, src index, kind)] for its coupled inputs.

    sequential: Gauss-Seidel (sources already stepped in this step are FRESH) or Jacobi
    (every fast source is STALE). order None: the master's `extrapolation` (0: HOLD,
    1: STALE1 for stale sources, fresh ones held), as before the kinds existed; 0, 1, 2:
    that order for every continuous source. Sources outside the fast FMUs (sampled FMUs,
    external inputs) are HOLD."""
    fast = {p.name for p in sim.fast}
    out = {}
    done: set[str] = set()
    for p in sim.fast:
        pairs = []
        for d, s, sf in p.pairs:
            if sf not in fast:
                k = HOLD
            elif sequential and sf in done:
                k = HOLD if not order else (FRESH1 if order == 1 else FRESH2)
            elif order is None:
                k = STALE1 if sim.extrapolation else HOLD
            else:
                k = {0: HOLD, 1: STALE1}.get(order, STALE2)
            pairs.append((d, s, k))
        out[p.name] = pairs
        done.add(p.name)
    return out


class History:
    """The exchanged values at the last three communication points and the steps between."""

    def __init__(self, vals: np.ndarray, h: float) -> None:
        self.ya = vals.copy()
        self.yb = vals.copy()
        self.yc = vals.copy()
        self.h1 = self.h2 = float(h)
        self.n_hist = 0

    def start(self, vals: np.ndarray) -> None:
        """A step starts from `vals` (the values at t)."""
        self.ya, self.yb, self.yc = self.yc, self.ya, self.yb
        np.copyto(self.ya, vals)
        self.n_hist = min(3, self.n_hist + 1)

    def end(self, H: float) -> None:
        self.h2, self.h1 = self.h1, float(H)

    def set_inputs(self, v: np.ndarray, pairs: Iterable[tuple[int, int, int]], H: float) -> None:
        ya, yb, yc, h1, h2, nh = self.ya, self.yb, self.yc, self.h1, self.h2, self.n_hist
        for d, s, k in pairs:
            v[d] = input_mean(k, v[s], ya[s], yb[s], yc[s], H, h1, h2, nh)


@dataclass
class EnergyCorrection:
    """NEPCE correction and ECCO residual energy at the power ports (module docstring).

    cols: per port (flow out, effort in, flow in, effort out) indices into `sim.vals`."""

    cols: list[tuple[int, int, int, int]]
    gain: float = 1.0
    flow_fraction: float = 0.1
    flow_floor: float = 1e-3
    clip: float = 0.1

    def __post_init__(self) -> None:
        n = len(self.cols)
        self.dE = np.zeros(n)
        self.E = np.zeros(n)  # energy the port carried in the step (for the indicator)
        self.fn = np.full(n, float(self.flow_floor))

    def correct(self, v: np.ndarray, hist: History, woff: int, nw: int, H: float) -> None:
        """Correct the effort inputs in v[woff:woff+nw] (one FMU's inputs) before its step."""
        if self.gain == 0.0 or hist.n_hist < 2:
            return
        for j, (fo, ei, _fi, _eo) in enumerate(self.cols):
            if woff <= ei < woff + nw:
                f = hist.ya[fo]
                fn = self.fn[j]
                de = self.gain * self.dE[j] * f / (H * (f * f + fn * fn))
                cap = self.clip * abs(v[ei])
                v[ei] -= cap if de > cap else (-cap if de < -cap else de)

    def residual(self, v: np.ndarray, hist: History, H: float) -> None:
        """The residual energy of the step just taken (after every FMU stepped)."""
        ya = hist.ya
        for j, (fo, ei, fi, eo) in enumerate(self.cols):
            e1 = v[ei] * 0.5 * (ya[fo] + v[fo])
            e2 = v[fi] * 0.5 * (ya[eo] + v[eo])
            self.dE[j] = H * (e1 - e2)
            self.E[j] = H * max(abs(e1), abs(e2))
            self.fn[j] = max(self.fn[j], self.flow_fraction * abs(v[fo]))

    def indicator(self, atol: float, rtol: float) -> float:
        """ECCO's error indicator of the last step: max_j |dE_j| / (atol + rtol |E_j|)."""
        if not len(self.cols):
            return 0.0
        return float(np.max(np.abs(self.dE) / (atol + rtol * self.E)))


@dataclass
class PIStepControl:
    """PI step-size controller on an error indicator (ECCO, Sadjina et al. 2017; the PI form
    of Gustafsson/Soederlind): h_next = h safety err^-kI (err_prev/err)^kP."""

    h_min: float
    h_max: float
    safety: float = 0.9
    k_i: float = 0.15
    k_p: float = 0.2
    min_rate: float = 0.2
    max_rate: float = 1.5

    def __post_init__(self) -> None:
        self.err_prev = 1.0

    def next(self, h: float, err: float) -> float:
        if not math.isfinite(err):
            fac = self.min_rate
        else:
            e = max(err, 1e-10)
            fac = self.safety * e ** (-self.k_i) * (self.err_prev / e) ** self.k_p
            self.err_prev = e
        fac = min(self.max_rate, max(self.min_rate, fac))
        return min(self.h_max, max(self.h_min, h * fac))


def step_residual(fo: np.ndarray, ei: np.ndarray, fi: np.ndarray, eo: np.ndarray) -> np.ndarray:
    """The residual power of each recorded macro step (ECCO's energy residual / H): row k+1
    holds the inputs held over step k and the outputs at its end, row k the outputs at
    its start, so res[k+1] = e_in (f_out(t) + f_out(t+H)) / 2 - f_in (e_out(t) + e_out(t+H)) / 2
    (res[0] = 0). With the energy correction, the correction paid back is in e_in."""
    res = np.zeros(len(fo))
    if len(fo) > 1:
        res[1:] = ei[1:] * 0.5 * (fo[1:] + fo[:-1]) - fi[1:] * 0.5 * (eo[1:] + eo[:-1])
    return res


#: the RMS of the step residual may reach this many times the net (mean) limit before the
#: check reports it: a run can alternate around a plausible mean (net residual small) while
#: the exchanged values are far off (the piston alone at 0.5 ms, Gauss-Seidel with held
#: inputs: net 0.08, RMS 1.03, 8561 % off); with the NEPCE correction the energy paid back
#: is part of the residual, so the RMS limit is wider (good corrected runs reach 1.15)
RMS_FACTOR = 5.0
RMS_FACTOR_CORRECTED = 12.5


def coupling_ratios(
    fo: np.ndarray, ei: np.ndarray, fi: np.ndarray, eo: np.ndarray, w: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per window of `w` recorded steps: (|mean residual power|, RMS residual power), each
    / (RMS power carried + 1 W); the first is the net energy the coupling created or
    destroyed in the window relative to the energy the port carried (the coupling check
    of docs/coupling.md)."""
    res = step_residual(fo, ei, fi, eo)
    pw = 0.5 * (np.abs(fo * ei) + np.abs(fi * eo))
    k = len(fo) // w if w > 0 else 0  # the whole windows [a, a + w), a = 0, w, 2w, ...
    # one row per window: numpy's mean along a row sums as it does for the slice alone,
    # so the figures are those of a loop over the windows, bit for bit, 7x faster
    r = res[: k * w].reshape(k, w)
    p = np.sqrt(np.mean(pw[: k * w].reshape(k, w) ** 2, axis=1)) + 1.0
    return np.abs(np.mean(r, axis=1)) / p, np.sqrt(np.mean(r**2, axis=1)) / p
