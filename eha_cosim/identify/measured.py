"""Identification on a user's recordings: fit the uncertain parameters, say what the data
determine, validate on held-out recordings (docs/identification.md).

The unknowns are the uncertain-parameter table declared in the Modelica sources
(``eha_cosim.eha.uncertain``). Each is searched in a normalised coordinate
``z = (g(θ) - g(θ_nom)) / s`` with ``g`` the identity or ``log`` (the table's scale) and
``s`` a quarter of the range in that scale: the prior is a unit Gaussian in ``z`` (the
range is ±2 prior σ about the nominal value) and the range bounds the search.

The data term is the difference simulation - recording of every compared channel on the
analysis grid, divided per channel by ``σ_c · sqrt(N_c / N_eff,c)``: ``σ_c`` is the larger
of the channel's noise floor (estimated from the recording) and the rms of the residual
(what the model cannot explain counts as noise, else a model that is wrong in structure
would be credited with an absurd precision), and ``N_eff,c`` is the number of independent
samples the residual's autocorrelation leaves. The weights are set from the nominal
residual first, and once more from the fitted one, then refitted. ``scipy.optimize.
least_squares`` (trf, bounded) minimises data + prior; the Jacobian is by forward
differences around a cached base run, its columns simulated in a process pool of
``jobs``. The posterior covariance in ``z`` is ``(JᵀJ + I)⁻¹`` at the solution.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..eha.uncertain import UncertainParameter, select, uncertain_parameters
from ..errors import InputError
from ..scenario import HeldTable
from .recording import (
    INPUTS,
    OUTPUTS,
    REQUIRED_INPUT,
    Recording,
    read_recording,
    resample,
    uniform_grid,
)

__all__ = [
    "Experiment",
    "Coordinates",
    "FitResult",
    "make_experiment",
    "simulate",
    "noise_floor",
    "effective_samples",
    "identify_recordings",
    "nrmse",
]

#: lowest noise floor per channel (SI): the resolution below which a clean synthetic
#: recording is treated as exact (x 0.1 µm, w 0.01 rpm, i 1 mA, pressures 1 mbar)
MIN_FLOOR = {"x": 1e-7, "w": 1e-3, "i": 1e-3, "p_a": 100.0, "p_b": 100.0, "p_acc": 100.0}
#: forward-difference step in z (prior σ units)
FD_STEP = 0.05
#: shift of the search coordinates (see identify_recordings)
OFFSET = 10.0
#: a parameter is "determined" by the data when its posterior σ is below this fraction of
#: its prior σ
DETERMINED = 1.0 / 3.0


# ---------------------------------------------------------------------------------------
# experiments: a scenario driven by one recording, compared on the analysis grid


@dataclass
class Experiment:
    """A scenario driven by the commands of one recording, and the recording's outputs
    on the analysis grid."""

    label: str
    scenario: object
    recording: Recording
    grid: np.ndarray
    measured: dict[str, np.ndarray]
    floors: dict[str, float]
    notes: list[str] = field(default_factory=list)

    @property
    def channels(self) -> list[str]:
        return list(self.measured)

    @property
    def sample_times(self) -> np.ndarray:
        """The recording's sample times that the grid's resampling uses."""
        t = self.recording.time
        h = self.grid[1] - self.grid[0] if self.grid.size > 1 else 0.0
        lo = np.searchsorted(t, self.grid[0] - h, side="left")
        hi = np.searchsorted(t, self.grid[-1] + h, side="right")
        return t[max(lo - 1, 0) : hi + 1]


def _system(scenario) -> str:
    s = scenario.system.split(":", 1)[-1]
    s = {"ClosedLoop": "closed_loop", "OpenLoop": "open_loop"}.get(s, s)
    if scenario.system.startswith("monolithic") or s not in REQUIRED_INPUT:
        raise InputError(
            f"identification on recordings needs the component co-simulation "
            f"(system closed_loop or open_loop), not '{scenario.system}'",
            getattr(scenario, "path", None),
            key="system",
        )
    return s


def noise_floor(y: np.ndarray, channel: str = "") -> float:
    """The rms of the recording's white noise: the robust spread (MAD) of its second
    difference, which for white noise has 6 times its variance; smooth signal content
    hardly enters at 1 kHz."""
    y = np.asarray(y, float)
    if y.size < 5:
        return MIN_FLOOR.get(channel, 0.0)
    d = y[2:] - 2.0 * y[1:-1] + y[:-2]
    mad = float(np.median(np.abs(d - np.median(d))))
    return max(1.4826 * mad / math.sqrt(6.0), MIN_FLOOR.get(channel, 0.0))


def make_experiment(
    scenario_path,
    recording: Recording | str,
    *,
    rate: float = 1000.0,
    channels=None,
    label: str | None = None,
) -> Experiment:
    """The scenario ``scenario_path`` driven by ``recording``'s commands, its time span cut
    to the recording; the recording's outputs resampled onto a uniform grid at ``rate``."""
    from ..runner import load_scenario

    scenario = load_scenario(scenario_path)
    rec = read_recording(recording) if isinstance(recording, (str, os.PathLike)) else recording
    system = _system(scenario)
    inputs = dict(scenario.inputs)
    notes = list(rec.notes)
    need = REQUIRED_INPUT[system]
    for ch, var in INPUTS.items():
        if ch == "u_cmd" and system != "open_loop":
            continue  # in the closed loop u_cmd is the controller's output
        if ch in rec.signals:
            inputs[var] = HeldTable(rec.time, rec.signals[ch], source=str(rec.path), column=ch)
        elif ch == need:
            notes.append(f"no recorded '{ch}': the scenario's {var} drives the model")
    t0 = max(float(scenario.start_time), float(rec.time[0]))
    t1 = min(float(scenario.stop_time), float(rec.time[-1]))
    if t1 - t0 < 20.0 / rate:
        raise InputError(
            f"the recording ({rec.time[0]:g}..{rec.time[-1]:g} s) does not overlap "
            f"the scenario ({scenario.start_time:g}..{scenario.stop_time:g} s)",
            rec.path,
        )
    sc = dataclasses.replace(scenario, inputs=inputs, checks=[], stop_time=t1, record=[])
    grid = uniform_grid(t0, t1, rate)
    chosen = rec.outputs if channels is None else [c for c in channels if c in rec.signals]
    if not chosen:
        raise InputError(
            f"none of the channels {', '.join(channels or [])} is in the recording "
            f"(it has {', '.join(rec.outputs)})",
            rec.path,
            key="--channels",
        )
    measured = {c: resample(rec.time, rec.signals[c], grid) for c in chosen}
    # the floor from the recording's own samples (before any averaging onto the grid)
    inside = (rec.time >= t0) & (rec.time <= t1)
    floors = {}
    for c in chosen:
        f = noise_floor(rec.signals[c][inside], c)
        dt = float(np.median(np.diff(rec.time)))
        # a grid cell averages rate-ratio samples: the white noise's rms drops with it
        ratio = max(1.0, (1.0 / rate) / dt)
        floors[c] = max(f / math.sqrt(ratio), MIN_FLOOR.get(c, 0.0))
    return Experiment(label or Path(rec.path).name, sc, rec, grid, measured, floors, notes)


def simulate(exp: Experiment, parameters: dict | None = None) -> dict[str, np.ndarray] | None:
    """The compared channels of ``exp`` on its grid with ``parameters``; None when the run
    fails (a solver failure at an extreme parameter is a bad point, not an error)."""
    from ..runner import run_scenario

    try:
        out = run_scenario(
            exp.scenario, parameters=dict(parameters or {}), write_files=False, plots=False
        )
    except InputError:
        raise
    except Exception:
        return None
    res = out.result
    if not out.complete or res.time.size < 2:
        return None
    sim = {}
    # the model is sampled like the recording (at its own sample times, then the same
    # resampling onto the grid), so that the resampling's smoothing cancels out
    t_rec = exp.sample_times
    for c in exp.channels:
        y = np.interp(t_rec, res.time, res.signals[OUTPUTS[c]])
        if not np.all(np.isfinite(y)):
            return None
        sim[c] = resample(t_rec, y, exp.grid)
    return sim


def nrmse(measured: np.ndarray, simulated: np.ndarray) -> float:
    """rms(sim - measured) / (max - min of measured), a fraction (as the metric ``nrmse``)."""
    rng = float(np.max(measured) - np.min(measured))
    if rng <= 0:
        return float("nan")
    return float(np.sqrt(np.mean((simulated - measured) ** 2)) / rng)


def effective_samples(r: np.ndarray) -> float:
    """Independent samples in a residual: N / (1 + 2 Σ ρ_k), the autocorrelation summed
    up to its first lag below 0.05 (a smooth model error counts as few samples)."""
    r = np.asarray(r, float) - np.mean(r)
    n = r.size
    v = float(r @ r)
    if n < 4 or v <= 0:
        return float(max(n, 1))
    f = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[:n] / v
    s = 0.0
    for k in range(1, n // 2):
        if ac[k] < 0.05:
            break
        s += ac[k]
    return float(min(max(n / (1.0 + 2.0 * s), 1.0), n))


# ---------------------------------------------------------------------------------------
# normalised coordinates


@dataclass(frozen=True)
class Coordinates:
    """``z`` <-> parameter values for a list of uncertain parameters (see the module doc)."""

    params: tuple[UncertainParameter, ...]
    nominal: tuple[float, ...]

    def _g(self, p, v):
        return math.log(v) if p.log else v

    def scale(self, i) -> float:
        p = self.params[i]
        return (self._g(p, p.upper) - self._g(p, p.lower)) / 4.0

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [
            (self._g(p, p.lower) - self._g(p, n)) / self.scale(i)
            for i, (p, n) in enumerate(zip(self.params, self.nominal))
        ]
        hi = [
            (self._g(p, p.upper) - self._g(p, n)) / self.scale(i)
            for i, (p, n) in enumerate(zip(self.params, self.nominal))
        ]
        return np.array(lo), np.array(hi)

    def values(self, z) -> dict[str, float]:
        out = {}
        for i, (p, n) in enumerate(zip(self.params, self.nominal)):
            g = self._g(p, n) + float(z[i]) * self.scale(i)
            v = math.exp(g) if p.log else g
            out[p.name] = float(min(max(v, p.lower), p.upper))
        return out

    def z(self, values: dict) -> np.ndarray:
        return np.array(
            [
                (self._g(p, values[p.name]) - self._g(p, n)) / self.scale(i)
                for i, (p, n) in enumerate(zip(self.params, self.nominal))
            ]
        )


# ---------------------------------------------------------------------------------------
# the fit

_WORKER: dict = {}


def _init_worker(experiments):
    _WORKER["experiments"] = experiments


def _simulate_all(parameters):
    return [simulate(e, parameters) for e in _WORKER["experiments"]]


class _Budget(Exception):
    pass


class _Evaluator:
    """Simulations of all fit experiments at a parameter set, cached by the set, counted
    against the budget, the Jacobian's columns in a pool."""

    def __init__(self, experiments, coords: Coordinates, fixed: dict, jobs: int, budget: int):
        self.experiments = experiments
        self.coords = coords
        self.fixed = dict(fixed)
        self.budget = budget
        self.runs = 0
        self.cache: dict = {}
        self.pool = None
        if jobs > 1:
            self.pool = ProcessPoolExecutor(
                max_workers=jobs, initializer=_init_worker, initargs=(experiments,)
            )

    def close(self):
        if self.pool is not None:
            self.pool.shutdown()

    def _key(self, z):
        return tuple(float(f"{v:.10g}") for v in z)

    def sims(self, zs, *, count=True):
        """Simulations at every z of ``zs`` (list of per-experiment channel dicts)."""
        todo = [z for z in zs if self._key(z) not in self.cache]
        todo = list({self._key(z): z for z in todo}.values())
        if count and self.runs + len(todo) > self.budget:
            raise _Budget
        params = [{**self.fixed, **self.coords.values(z)} for z in todo]
        if self.pool is not None and len(todo) > 1:
            results = list(self.pool.map(_simulate_all, params))
        else:
            results = [[simulate(e, p) for e in self.experiments] for p in params]
        for z, r in zip(todo, results):
            self.cache[self._key(z)] = r
        self.runs += len(todo)
        return [self.cache[self._key(z)] for z in zs]


def _weights(experiments, sims):
    """Per experiment and channel: (σ_eff, N_eff, N) from a residual (see the module doc)."""
    out = []
    for e, s in zip(experiments, sims):
        w = {}
        for c in e.channels:
            r = s[c] - e.measured[c]
            rms = float(np.sqrt(np.mean(r**2)))
            sigma = max(e.floors[c], rms)
            n = r.size
            n_eff = effective_samples(r) if rms > e.floors[c] else float(n)
            w[c] = (sigma, n_eff, n)
        out.append(w)
    return out


def _data_residual(experiments, sims, weights) -> np.ndarray:
    parts = []
    for e, s, w in zip(experiments, sims, weights):
        for c in e.channels:
            sigma, n_eff, n = w[c]
            if s is None:
                parts.append(np.full(e.grid.size, 1e3 / math.sqrt(n / n_eff)))
            else:
                parts.append((s[c] - e.measured[c]) / (sigma * math.sqrt(n / n_eff)))
    return np.concatenate(parts)


def _as_sims(experiments, sims):
    """None for the whole set where one experiment failed."""
    return None if any(s is None for s in sims) else sims


@dataclass
class FitResult:
    params: tuple[UncertainParameter, ...]
    nominal: dict[str, float]
    identified: dict[str, float]
    z: np.ndarray
    posterior_z_sigma: np.ndarray
    correlation: np.ndarray
    sensitivity: np.ndarray
    on_bound: list[str | None]
    weights: list[dict]
    cost_nominal: float
    cost: float
    runs: int
    wall_time: float
    budget_reached: bool
    nominal_sims: list
    identified_sims: list
    passes: list[dict] = field(default_factory=list)

    def interval(self, i) -> tuple[float, float]:
        """±1 posterior σ about the identified value, in the parameter's unit, cut to the
        range (the search never leaves it)."""
        p = self.params[i]
        s = self.posterior_z_sigma[i] * Coordinates(
            self.params, tuple(self.nominal[q.name] for q in self.params)
        ).scale(i)
        v = self.identified[p.name]
        lo, hi = (v * math.exp(-s), v * math.exp(s)) if p.log else (v - s, v + s)
        return max(lo, p.lower), min(hi, p.upper)


def identify_recordings(
    experiments: list[Experiment],
    params: list[UncertainParameter],
    *,
    fixed: dict | None = None,
    max_evaluations: int = 80,
    jobs: int = 1,
    passes: int = 2,
    log=print,
) -> FitResult:
    """Fit ``params`` to the ``experiments`` (module doc); ``fixed`` are further parameter
    overrides. At most ``max_evaluations`` simulations of the experiment set, of which
    ``len(params) + 1`` are kept for the covariance at the solution."""
    from scipy.optimize import least_squares

    log = log or (lambda *a, **k: None)
    if not params:
        raise InputError("no parameter to identify", key="--parameters")
    fixed = dict(fixed or {})
    nominal = {}
    for p in params:
        v = None
        for e in experiments:
            if p.name in e.scenario.parameters:
                v = float(e.scenario.parameters[p.name])
        nominal[p.name] = min(max(p.nominal if v is None else v, p.lower), p.upper)
    coords = Coordinates(tuple(params), tuple(nominal[p.name] for p in params))
    lo, hi = coords.bounds()
    k = len(params)
    reserve = k + 1
    if max_evaluations < 2 * (k + 1) + reserve:
        raise InputError(
            f"--max-evaluations {max_evaluations} is too few for {k} parameters: "
            f"at least {2 * (k + 1) + reserve} (two Jacobians and the covariance)",
            key="--max-evaluations",
        )
    t0 = time.perf_counter()
    ev = _Evaluator(experiments, coords, fixed, jobs, max_evaluations - reserve)
    z0 = np.zeros(k)
    try:
        [nom_sims] = ev.sims([z0])
        if _as_sims(experiments, nom_sims) is None:
            raise InputError("the nominal model does not run with the recorded inputs")
        weights = _weights(experiments, nom_sims)
        cost_nominal = None
        best = {"z": z0, "cost": math.inf}
        budget_reached = False
        history = []

        def fun(z):
            [s] = ev.sims([z])
            r = np.concatenate([_data_residual(experiments, s, weights), z])
            c = float(r @ r)
            if c < best["cost"]:
                best.update(z=np.array(z, float), cost=c)
            return r

        def jac(z):
            zs = []
            steps = []
            for j in range(k):
                h = FD_STEP if z[j] + FD_STEP <= hi[j] else -FD_STEP
                zj = np.array(z, float)
                zj[j] += h
                zs.append(zj)
                steps.append(h)
            base, *cols = ev.sims([np.array(z, float), *zs])
            rb = _data_residual(experiments, base, weights)
            J = np.empty((rb.size + k, k))
            for j, (s, h) in enumerate(zip(cols, steps)):
                J[: rb.size, j] = (_data_residual(experiments, s, weights) - rb) / h
            J[rb.size :, :] = np.eye(k)
            return J

        z = z0
        for n_pass in range(passes):
            best.update(z=z, cost=math.inf)
            c_start = float(np.sum(fun(z) ** 2))
            if cost_nominal is None:
                cost_nominal = c_start
            try:
                # the search runs in z + OFFSET: trf's step tolerance is relative to
                # |x|, which is ~0 at the nominal start
                sol = least_squares(
                    lambda y: fun(y - OFFSET),
                    z + OFFSET,
                    jac=lambda y: jac(y - OFFSET),
                    bounds=(lo + OFFSET, hi + OFFSET),
                    method="trf",
                    x_scale=1.0,
                    xtol=1e-8,
                    ftol=1e-5,
                    gtol=1e-8,
                )
                z = np.array(sol.x, float) - OFFSET
                if best["cost"] < float(np.sum(fun(z) ** 2)):
                    z = best["z"]
            except _Budget:
                budget_reached = True
                z = best["z"]
            history.append(
                {
                    "pass": n_pass + 1,
                    "cost_start": c_start,
                    "cost": best["cost"],
                    "runs": ev.runs,
                    "values": coords.values(z),
                }
            )
            log(
                f"  pass {n_pass + 1}: cost {c_start:.4g} -> {best['cost']:.4g} "
                f"({ev.runs} simulations)"
            )
            [s] = ev.sims([z], count=False)
            if _as_sims(experiments, s) is not None:
                weights = _weights(experiments, s)
            if budget_reached:
                break
        # the covariance at the solution, with the weights of its own residual
        ev.budget = max_evaluations
        J = jac(z)
        [fit_sims] = ev.sims([z], count=False)
    finally:
        ev.close()
    r_final = np.concatenate([_data_residual(experiments, fit_sims, weights), z])
    Jd = J[:-k, :]
    H = Jd.T @ Jd + np.eye(k)
    cov = np.linalg.inv(H)
    sd = np.sqrt(np.diag(cov))
    corr = cov / np.outer(sd, sd)
    sens = np.sqrt(np.sum(Jd**2, axis=0))
    tol = 1e-3 * (hi - lo)
    on_bound = [
        "lower" if z[i] <= lo[i] + tol[i] else "upper" if z[i] >= hi[i] - tol[i] else None
        for i in range(k)
    ]
    return FitResult(
        params=tuple(params),
        nominal=nominal,
        identified=coords.values(z),
        z=z,
        posterior_z_sigma=sd,
        correlation=corr,
        sensitivity=sens,
        on_bound=on_bound,
        weights=weights,
        cost_nominal=float(cost_nominal),
        cost=float(r_final @ r_final),
        runs=ev.runs,
        wall_time=time.perf_counter() - t0,
        budget_reached=budget_reached,
        nominal_sims=nom_sims,
        identified_sims=fit_sims,
        passes=history,
    )


def parameters_for(names) -> list[UncertainParameter]:
    """``--parameters a,b`` (None: the whole table)."""
    if names is None:
        return uncertain_parameters()
    return select(names)
