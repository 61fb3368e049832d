"""The discrepancy workflow (``eha-cosim diagnose``): calibrate the uncertain set (on a
healthy baseline recording, or on the data itself, regularised toward nominal), locate
the gap, try every catalogue effect jointly with a recalibration, give one of three
verdicts (an effect named, nothing missing, a gap no catalogue effect explains), state
what the data can isolate, add a named effect to the model and show the gap shrink.
Method and thresholds: docs/diagnose.md."""

from __future__ import annotations

import itertools
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .calibrate import (
    ON_BOUND,
    coordinate_scan,
    lm_fit,
    posterior_std,
    prior_weights,
    space_filling_starts,
    uncertain_params,
)
from .catalogue import EFFECTS, uncertain_set
from .catalogue import effect as get_effect
from .fit import Problem, bic, effective_samples, fit
from .gap import gap_report, regime_energy, regimes
from .isolability import isolability
from .noise import noise_floor
from .sim import Simulator, load_measured
from .subsystems import SUBSYSTEMS, SubsystemSimulator, subsystems_for

__all__ = ["Settings", "diagnose"]


#: a decoupled half's simulation in units of the whole system's (the budget's basis)
HALF_COST = 0.5


@dataclass
class Settings:
    candidates: tuple[str, ...] | None = None  # None: the whole catalogue
    calib_iterations: int = 8  # Levenberg-Marquardt iterations (calibration)
    calib_scan: bool = True  # coordinate scan before the LM fit
    calib_starts: int = 64  # ... and a Latin hypercube of the ranges
    recal_iterations: int = 3  # ... on the later file after a baseline
    effect_budget: int = 14  # simulations per candidate (calibration fixed)
    pair_budget: int = 16
    joint_rounds: int = 2  # Gauss-Newton rounds effect + calibration
    joint_top: int = 2  # leading candidates refitted by a full LM
    joint_iterations: int = 5  # ... of effect + the whole uncertain set
    # the leading candidates refitted from many starts (a strong effect distorts the
    # calibration it is first fitted on), and each joint point recalibrated without it
    # 3: the screening's two and the coupled ranking's best beside them (with 2 that best
    # replaced the screening's second: on the blind matrix's model/torque_limit seed 0 the
    # leak, significant in the coupled ranking, took the torque limit's place, and the
    # limit (its drive half then rss/N 4.66 against 1.8e4 with the delay) never got its fit)
    global_top: int = 3
    global_starts: int = 48  # Latin hypercube over the effect's and the set's ranges
    global_iterations: int = 5
    recheck_iterations: int = 3
    # each half of the system fitted alone, driven by the measured signals at its cut
    # (subsystems.py): a start for the coupled calibration and the multi-start joint fits
    decoupled: bool = True
    # 256: on the blind matrix's model/entrained_air seed 2 the drive half fitted w at
    # rss/N 282 from 64 starts, 57 from 128, 6.4 from 256 (the plant's own parameters:
    # 8.6); the halves' simulations are cheap (about half a full one each)
    decoupled_starts: int = 256
    decoupled_iterations: int = 8
    decoupled_lm_starts: int = 3  # the halves' cost is rugged too (the loops' gains)
    # an effect's half: LM from its calibration with the magnitudes at this many points
    # of their ranges, and from the screening's magnitude (_effect_spread_lm)
    decoupled_effect_starts: int = 5
    jobs: int = 2
    try_pairs: bool = True
    # wall-time target of one diagnosis: the budgets above shrink to fit it, from the
    # reference cost of one simulation (None: no limit)
    time_budget_s: float | None = 120.0
    # wall seconds one simulation takes per simulated second on the reference machine
    # (2 x86_64 cores: load110_short's 0.6 s in 0.11 s, the 15 s inertia chirp in 2.5 s);
    # the budgets are sized from it, so a verdict does not depend on the machine's load.
    # None: from the measured cost of one simulation here
    reference_cost: float | None = 0.18
    # decision thresholds (docs/diagnose.md)
    gap_ratio: float = 1.5  # rss/N above this on a channel: a gap to explain
    delta_bic: float = -10.0  # joint fit vs calibration alone: at least this lower BIC
    min_closed: float = 0.7  # ... closing at least this share of the excess gap
    min_closed_channel: float = 0.5  # ... and this share on every channel with a gap
    # a gap channel taking less than this share of the effect's signature energy is one
    # it does not move: reported as a gap remaining beside a named effect
    acts_on_share: float = 0.05
    # ... and, when True, exempt from the per-channel closure.  Off: on the blind
    # matrix's seed 0 the exemption named drive_delay for a hidden torque limit and the
    # leak alone for the air + leak pair; in floor-normalised units x dominates every
    # signature's energy, so the pressures count as "not moved" by nearly every effect
    exempt_not_acted_on: bool = False
    survival: float = 0.9973  # the effect's distance from "off" after recalibration (chi²)
    collinear: float = 0.95  # |cos| of recalibrated signatures above this: not isolable
    model_dir: Path | None = None
    overwrite: bool = False  # write into an out_dir that another command wrote
    fmu_dir: Path | None = None
    build: bool = True


# ---------------------------------------------------------------------------------------
# worker (top level: runs in a process of the pool)

_W: dict = {}


def _worker_init(scenario, measured, floors, channels, base_fmus):
    from ..runner import load_scenario
    from ..scenario import Scenario

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sim = Simulator(sc, measured, base_fmus)
    _W.update(sim=sim, meas=sim.measured_channels(), floors=floors, channels=channels)
    _W.update(scenario=sc, measured=measured, base_fmus=base_fmus, halves={})


def _half(name):
    """The worker's simulator of one decoupled half (made on first use)."""
    if name not in _W["halves"]:
        sub = next(s for (s,) in zip(SUBSYSTEMS[_W["scenario"].system]) if s.name == name)
        _W["halves"][name] = SubsystemSimulator(
            _W["scenario"], _W["measured"], sub, _W["base_fmus"]
        )
    return _W["halves"][name]


def _job(job):
    sim, meas, floors, channels = _W["sim"], _W["meas"], _W["floors"], _W["channels"]
    if job.get("half"):
        sim = _half(job["half"])
        channels = sim.channels
    prob = Problem(sim, meas, floors, channels, fixed=job.get("fixed"), fmus=job.get("fmus"))
    if job["kind"] == "run":
        out = prob.run(job["values"])
        return prob.residual_of(out), out
    t0 = time.perf_counter()
    res = fit(
        prob,
        job["params"],
        job["starts"],
        budget=job["budget"],
        n_eff=job["n_eff"],
        scan=job.get("scan", 0),
    )
    return {
        "key": job["key"],
        "values": {**job["fixed"], **res.values},
        "std": res.std,
        "rss": res.rss,
        "evals": res.evals,
        "sim": res.sim,
        "seconds": time.perf_counter() - t0,
        "r": prob.residual_of(res.sim),
        "fmus": job["fmus"],
        "effects": job["effects"],
    }


class _Pool:
    """A process pool (``jobs`` > 1) or in-process execution; counts the simulations."""

    def __init__(self, jobs, init_args):
        self.ex = None
        self.runs = 0
        if jobs > 1:
            import multiprocessing as mp

            self.ex = ProcessPoolExecutor(
                jobs,
                mp_context=mp.get_context("fork"),
                initializer=_worker_init,
                initargs=init_args,
            )
        else:
            _worker_init(*init_args)

    def map(self, jobs, log=None):
        """The jobs' results in order; ``log`` gets one line per finished job (a stage of
        many fits is never silent)."""
        t0 = time.perf_counter()

        def done(i, j):
            if log is not None and len(jobs) > 1:
                log(
                    f"  [{i}/{len(jobs)}] {j.get('key', '?')} fitted "
                    f"({time.perf_counter() - t0:.0f} s)"
                )

        if self.ex is None:
            out = []
            for j in jobs:
                out.append(_job(j))
                done(len(out), j)
            return out
        from concurrent.futures import as_completed

        futures = {self.ex.submit(_job, j): k for k, j in enumerate(jobs)}
        results = [None] * len(jobs)
        for n, f in enumerate(as_completed(futures), 1):
            k = futures[f]
            results[k] = f.result()
            done(n, jobs[k])
        return results

    def runner(self, cal_params, fixed=None, fmus=None, extra=(), half=None):
        """run_many(list of u) for the LM fit: u covers ``extra`` + ``cal_params``;
        ``half``: run that decoupled half of the system instead of the whole."""
        allp = list(extra) + list(cal_params)

        def run_many(us):
            self.runs += len(us)
            jobs = [
                {
                    "kind": "run",
                    "fixed": dict(fixed or {}),
                    "fmus": dict(fmus or {}),
                    "values": {v: p.from_u(x) for (v, p), x in zip(allp, u)},
                    "half": half,
                }
                for u in us
            ]
            return self.map(jobs)

        return run_many

    def close(self):
        if self.ex is not None:
            self.ex.shutdown()


# ---------------------------------------------------------------------------------------


def _start_values(fmu_path, names):
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    out = {}
    for v in md.modelVariables:
        if v.name in names and v.start is not None:
            try:
                out[v.name] = float(v.start)
            except (TypeError, ValueError):
                pass
    return out


def _nominals(scenario, base_fmus, names):
    """Nominal values of ``names`` ("FMU.var"): the scenario's, else the FMU's start."""
    vals, by_host = {}, {}
    for var in names:
        host, p = var.split(".", 1)
        by_host.setdefault(host, []).append(p)
    for host, ps in by_host.items():
        try:
            path = base_fmus.get(host) or scenario.fmu_path(host)
        except (KeyError, InputError, ValueError):  # the system has no such FMU
            continue
        sv = _start_values(path, ps)
        for p in ps:
            var = f"{host}.{p}"
            if var in scenario.parameters:
                vals[var] = float(scenario.parameters[var])
            elif p in sv:
                vals[var] = sv[p]
    return vals


def _applicable(eid, scenario, base_fmus):
    e = EFFECTS[eid]
    if e.needs_load_mass:
        jl = scenario.parameters.get("LoadBench.J_load")
        if jl is None:
            jl = _start_values(
                base_fmus.get("LoadBench") or scenario.fmu_path("LoadBench"), ["J_load"]
            ).get("J_load", 0.0)
        if not jl:
            return False, "needs a load mass (LoadBench.J_load > 0)"
    if scenario.system.startswith("monolithic"):
        return False, "component FMUs needed"
    return True, ""


def _split(r, sizes):
    out, i = [], 0
    for s in sizes:
        out.append(r[i : i + s])
        i += s
    return out


def _r2_total(r, sizes):
    parts = _split(r, sizes)
    return np.sum([p**2 for p in parts], axis=0) / len(parts)


def _per_channel(r, channels, sizes):
    return {c: float(np.mean(p**2)) for c, p in zip(channels, _split(r, sizes))}


class _Data:
    """One measured file: simulator, channels, floors, regimes, sizes."""

    def __init__(self, scenario, path, base_fmus, log):
        self.path = Path(path)
        self.measured = load_measured(path, scenario.system)
        self.sim = Simulator(scenario, self.measured, base_fmus)
        self.meas = self.sim.measured_channels()
        self.t = self.sim.t
        self.channels = self.sim.channels
        self.floors = {ch: noise_floor(self.t, self.meas[ch], ch) for ch in self.channels}
        self.masks = regimes(self.t, self.meas)
        self.sizes = [len(self.meas[c]) for c in self.channels]
        self.N = sum(self.sizes)
        self.nominal = self.sim.run({})
        if self.nominal is None:
            raise InputError("the nominal model does not run with the measured inputs", str(path))
        self.r_nom = Problem(self.sim, self.meas, self.floors, self.channels).residual_of(
            self.nominal
        )
        self.n_eff_nom = effective_samples(_split(self.r_nom, self.sizes))
        self.decoupled = None  # the decoupled halves' calibration (u), when fitted
        log(
            f"{self.path.name}: {len(self.t)} samples, channels {', '.join(self.channels)}; "
            "noise floor " + ", ".join(f"{c} {self.floors[c]:.3g}" for c in self.channels)
        )

    def init_args(self, scenario, base_fmus):
        return (scenario, self.measured, self.floors, self.channels, base_fmus)


def _calibrate(
    data, scenario, base_fmus, cal_params, u_prior, w_prior, iterations, st, log, u_start=None
):
    pool = _Pool(max(1, min(st.jobs, os.cpu_count() or 1)), data.init_args(scenario, base_fmus))
    try:
        u0 = np.array([p.to_u(p.nominal) for _, p in cal_params]) if u_start is None else u_start
        global_search = st.calib_scan and u_start is None
        dec, runs_dec = [], 0
        if global_search and st.decoupled:
            u_dec, runs_dec = _decoupled_fit(
                pool, data, scenario, cal_params, u0, u_prior, w_prior, st, log
            )
            if u_dec is not None:
                dec.append(u_dec)
                data.decoupled = u_dec  # the screening of the candidates starts there
        res = _multistart_lm(
            pool.runner(cal_params),
            u0,
            u_prior,
            w_prior,
            iterations,
            scan=global_search,
            # with the decoupled start the blind hypercube matters less: half of it
            n_starts=(st.calib_starts // (2 if dec else 1)) if global_search else 0,
            lm_starts=2,
            extra_starts=dec,
        )
        res.runs += runs_dec
        log(
            f"calibrated {len(cal_params)} uncertain parameters on {data.path.name}: rss/N "
            f"{float(data.r_nom @ data.r_nom) / data.N:.3g} -> {res.cost / data.N:.3g} "
            f"({res.runs} simulations)"
        )
    finally:
        pool.close()
    if res.sim is None:
        res.sim = data.nominal
    return res


def _decoupled_fit(
    pool,
    data,
    scenario,
    params,
    u0,
    u_prior,
    w_prior,
    st,
    log,
    fmus=None,
    only=None,
    n_effect=0,
):
    """Each half of the system (``subsystems``) fitted alone, driven by the measured
    signals at its cut, on the parameters that act in it; returns the combined point
    in u (a start for the coupled fit; None when no half can run) and the simulations.
    ``only``: fit just the half that owns this parameter (an effect's).  ``n_effect``:
    the first ``n_effect`` of ``params`` are an effect's magnitudes and ``u0`` holds the
    halves' calibration: a half that hosts them is also fitted from that calibration
    with the magnitudes spread over their ranges (``_effect_spread_lm``), and the
    better of that and the blind multi-start is kept."""
    subs, why = subsystems_for(scenario, list(data.measured.signals))
    if why:
        log(f"decoupled start: {why}")
    u = np.asarray(u0, float).copy()
    runs, fitted = 0, False
    for sub in subs:
        idx = [j for j, (v, _) in enumerate(params) if sub.owns(v)]
        if not idx or (only is not None and not sub.owns(only)):
            continue
        mine = [params[j] for j in idx]
        fixed = {v: p.from_u(x) for j, ((v, p), x) in enumerate(zip(params, u)) if j not in idx}
        run_many = pool.runner(mine, fixed=fixed, fmus=fmus, half=sub.name)
        res = _multistart_lm(
            run_many,
            u[idx],
            u_prior[idx],
            w_prior[idx],
            st.decoupled_iterations,
            scan=True,
            n_starts=st.decoupled_starts,
            lm_starts=st.decoupled_lm_starts,
        )
        magnitudes = [i for i, j in enumerate(idx) if j < n_effect]
        if magnitudes:
            # and from the calibration with the magnitudes spread: the better of both
            spread = _effect_spread_lm(run_many, u[idx], u_prior[idx], w_prior[idx], magnitudes, st)
            runs_both = res.runs + spread.runs
            if _penalised(spread, u_prior[idx], w_prior[idx]) < _penalised(
                res, u_prior[idx], w_prior[idx]
            ):
                res = spread
            res.runs = runs_both
        runs += res.runs
        u[idx] = res.u
        fitted = True
        log(
            f"decoupled {sub.name} ({', '.join(sub.compared)} driven by the measured cut): "
            f"{len(idx)} parameters, rss/N {res.cost / max(len(res.r), 1):.3g} "
            f"({res.runs} simulations)"
        )
    return (u if fitted else None), runs


def _effect_spread_lm(run_many, u0, u_prior, w_prior, magnitudes, st):
    """The best LM fit from ``u0`` and from ``st.decoupled_effect_starts`` copies of it
    whose ``magnitudes`` entries are spread over their ranges (a centred Latin hypercube
    in u).  A delay makes the cost multimodal along the effect's magnitude: on the blind
    matrix's model/drive_delay seed 1 the drive half reached rss/N 4.5-6.8 from four of
    five magnitudes spread this way from its calibration (the plant's own drive: 5.0),
    where 256 blind starts over all 14 parameters stopped at 121-427 (four seeds of the
    hypercube) and the starting cost did not tell the good starts apart."""
    n, k = st.decoupled_effect_starts, len(magnitudes)
    rng = np.random.default_rng(0)
    grid = np.tile((np.arange(n)[:, None] + 0.5) / n, (1, k))
    for j in range(1, k):
        grid[:, j] = grid[rng.permutation(n), j]
    starts = [np.asarray(u0, float)]
    for g in grid:
        u = starts[0].copy()
        u[magnitudes] = g
        starts.append(u)
    best, runs = None, 0
    for u in starts:
        r_ = lm_fit(run_many, u, u_prior, w_prior, st.decoupled_iterations)
        runs += r_.runs
        if best is None or _penalised(r_, u_prior, w_prior) < _penalised(best, u_prior, w_prior):
            best = r_
    best.runs = runs
    return best


def _multistart_lm(
    run_many,
    u0,
    u_prior,
    w_prior,
    iterations,
    scan,
    n_starts,
    lm_starts,
    start=None,
    extra_starts=(),
):
    """The best of a Levenberg-Marquardt fit from the ``lm_starts`` best of: ``u0``, a
    coordinate scan around it (``scan``), ``n_starts`` points of a Latin hypercube over
    the ranges (the uncertain set interacts: a current limit the nominal model never
    reaches has no gradient there) and ``extra_starts`` (e.g. the decoupled halves' fit).
    ``start``: the (r, sim) of ``u0`` if known."""
    from .calibrate import penalised_cost as _cost

    runs = 0
    if start is None:
        [start] = run_many([u0])
        runs += 1
    starts = [(u0, start)]
    if scan:
        # the scan's best is the best of u0, the single moves and their combination
        u_s, out_s, n = coordinate_scan(run_many, u0, u_prior, w_prior, start=start)
        runs += n
        starts = [(u_s, out_s)]
    if n_starts:
        # enough of the hypercube's best for ``lm_starts`` LM fits beside the scan's
        keep = max(2, lm_starts - 1)
        for _, u, out in space_filling_starts(
            run_many, len(u0), n_starts, u_prior, w_prior, keep=keep
        ):
            starts.append((u, out))
        runs += n_starts
    extra_starts = [np.asarray(u, float) for u in extra_starts]
    if extra_starts:
        starts += list(zip(extra_starts, run_many(extra_starts)))
        runs += len(extra_starts)
    starts.sort(key=lambda z: _cost(z[1][0], z[0], u_prior, w_prior))
    if extra_starts:
        # the extra starts always get their LM: their coupled cost may be higher at
        # first, yet they lie in the basin a blind start misses
        first = [z for z in starts if any(z[0] is e for e in extra_starts)]
        starts = first + [z for z in starts if not any(z[0] is e for e in extra_starts)]
    res = None
    seen = []
    for u_s, out in starts:
        if len(seen) == lm_starts:
            break
        if any(np.array_equal(u_s, v) for v in seen):
            continue
        seen.append(u_s)
        r_ = lm_fit(run_many, u_s, u_prior, w_prior, iterations, start=out)
        runs += r_.runs
        if res is None or (
            _cost(r_.r, r_.u, u_prior, w_prior) < _cost(res.r, res.u, u_prior, w_prior)
        ):
            res = r_
    res.runs = runs
    return res


@dataclass
class _CalState:
    """A calibration of the uncertain set and what the verdict needs of it."""

    u: np.ndarray  # the calibrated point in u
    r: np.ndarray  # its normalised residual
    sim: dict
    rss: float
    jac: np.ndarray  # d r / d u there (zeros when no LM iteration ran)
    values: dict  # "FMU.var" -> calibrated value
    free: np.ndarray  # not on a bound
    k: int  # free parameters (BIC)
    n_eff: float  # effective samples of the residual
    bic: float
    per: dict  # rss/N per channel
    std: np.ndarray  # posterior 1σ in u
    table: dict  # the report's calibration table
    on_bound: dict
    gap: dict  # gap report of the calibrated model
    gap_channels: list  # channels with rss/N above the gap threshold
    runs: int


def _cal_state(cal, data, cal_params, w_prior, nominals, st) -> _CalState:
    N, n_cal = data.N, len(cal_params)
    free = _bound_flags(cal.u) == 0
    k = int(free.sum())
    n_eff = effective_samples(_split(cal.r, data.sizes))
    per = _per_channel(cal.r, data.channels, data.sizes)
    std = (
        posterior_std(cal.jac, w_prior, max(cal.cost / N, 1.0), N / n_eff, free)
        if cal.jac is not None
        else np.full(n_cal, np.nan)
    )
    table = _cal_table(cal_params, cal.u, std, nominals)
    return _CalState(
        u=cal.u,
        r=cal.r,
        sim=cal.sim,
        rss=cal.cost,
        jac=cal.jac if cal.jac is not None else np.zeros((N, n_cal)),
        values={v: p.from_u(x) for (v, p), x in zip(cal_params, cal.u)},
        free=free,
        k=k,
        n_eff=n_eff,
        bic=bic(cal.cost, N, n_eff, k),
        per=per,
        std=std,
        table=table,
        on_bound={v: c["on_bound"] for v, c in table.items() if c["on_bound"]},
        gap=gap_report(data.t, data.meas, cal.sim, data.floors, data.channels, data.masks),
        gap_channels=[c for c in data.channels if per[c] > st.gap_ratio],
        runs=cal.runs,
    )


def _bound_flags(u):
    return np.where(u <= ON_BOUND, -1, np.where(u >= 1 - ON_BOUND, 1, 0))


def _cal_table(cal_params, u, std_u, nominals):
    out = {}
    for (v, p), x, su in zip(cal_params, u, std_u):
        val = p.from_u(x)
        std = float(su / p.du_dvalue(val)) if np.isfinite(su) else None
        out[v] = {
            "nominal": nominals.get(v),
            "value": val,
            "std": std,
            "bounds": [p.lo, p.hi],
            "unit": p.unit,
            "on_bound": ("lower" if x <= ON_BOUND else "upper" if x >= 1 - ON_BOUND else None),
        }
    return out


def diagnose(
    scenario_path,
    measured_paths,
    out_dir=None,
    settings: Settings | None = None,
    log=print,
    baseline=None,
) -> dict:
    """Run the whole workflow; writes ``out_dir``/report.json, report.md and plots and
    returns the report (a dict).  ``baseline``: a healthy recording of the same rig to
    calibrate on first.  The model (uncertain-parameter table, FMUs, catalogue) is the
    scenario's project's, whatever the current directory."""
    from ..paths import project_of

    with project_of(scenario_path):
        return _diagnose(scenario_path, measured_paths, out_dir, settings, log, baseline)


def _diagnose(scenario_path, measured_paths, out_dir, settings, log, baseline) -> dict:
    from ..runner import load_scenario
    from .models import build_mos, catalogue_fmus, model_name, write_diagnosed_model

    st = settings or Settings()
    wall0 = time.perf_counter()
    log = log or (lambda *a, **k: None)
    if isinstance(measured_paths, (str, os.PathLike)):
        measured_paths = [measured_paths]
    if not measured_paths:
        raise InputError("diagnose: at least one --measured file is needed")
    scenario = load_scenario(scenario_path)
    from ..paths import claim_output_dir, find_project

    out_dir = (
        Path(out_dir) if out_dir else find_project(scenario.path).out / "diagnose" / scenario.name
    )
    claim_output_dir(out_dir, f"diagnose {scenario.name}", overwrite=st.overwrite)
    model_dir = st.model_dir or out_dir / "models"
    base_fmus: dict = {}
    cands = list(st.candidates) if st.candidates else list(EFFECTS)
    for c in cands:
        get_effect(c)
    cat = catalogue_fmus(st.model_dir, st.fmu_dir) if any(EFFECTS[c].switch for c in cands) else {}

    table = uncertain_set()
    data = _Data(scenario, measured_paths[0], base_fmus, log)
    t_sim0 = time.perf_counter()  # a second run: the first one loads the FMUs
    data.sim.run({})
    t_measured = time.perf_counter() - t_sim0
    span = float(data.t[-1] - data.t[0])
    # the budget from the reference cost of a simulated second, not from this machine's
    # momentary load: the same data get the same search, hence the same verdict
    t_sim = st.reference_cost * span if st.reference_cost else t_measured
    log(
        f"one simulation: {t_measured:.2f} s here"
        + (
            f", {t_sim:.2f} s on the reference machine (the budget's basis)"
            if st.reference_cost
            else ""
        )
    )
    st = _fit_budget(st, t_sim, len(table), len(cands), baseline is not None, log)
    held_data = [_Data(scenario, p, base_fmus, log) for p in measured_paths[1:]]
    channels, sizes, N = data.channels, data.sizes, data.N
    nominals = _nominals(scenario, base_fmus, [u.var for u in table])
    cal_params = uncertain_params(table, nominals)
    n_cal = len(cal_params)
    u_nominal = np.array([p.to_u(p.nominal) for _, p in cal_params])
    rss_nom = float(data.r_nom @ data.r_nom)
    gap_nominal = gap_report(data.t, data.meas, data.nominal, data.floors, channels, data.masks)

    # ---- 1. calibration: on the baseline first (then a tight prior), else on the data
    baseline_info = None
    model_floor = {c: 1.0 for c in channels}
    if baseline is not None:
        bdata = _Data(scenario, baseline, base_fmus, log)
        infl_b = bdata.N / bdata.n_eff_nom
        w_b = prior_weights(cal_params, infl_b)
        bres = _calibrate(
            bdata, scenario, base_fmus, cal_params, u_nominal, w_b, st.calib_iterations, st, log
        )
        n_eff_b = effective_samples(_split(bres.r, bdata.sizes))
        free_b = _bound_flags(bres.u) == 0
        std_b = (
            posterior_std(
                bres.jac,
                w_b,
                max(bres.cost / bdata.N, 1.0),
                bdata.N / n_eff_b,
                np.ones(n_cal, bool),
            )
            if bres.jac is not None
            else np.full(n_cal, 0.25)
        )
        per_b = _per_channel(bres.r, bdata.channels, bdata.sizes)
        model_floor = {c: max(1.0, per_b.get(c, 1.0)) for c in channels}
        baseline_info = {
            "file": str(baseline),
            "rss_per_sample": bres.cost / bdata.N,
            "rss_per_sample_by_channel": per_b,
            "parameters": _cal_table(cal_params, bres.u, std_b, nominals),
            "simulations": bres.runs,
            "free": [v for (v, _), f in zip(cal_params, free_b) if f],
        }
        u_prior = bres.u
        # the rig did not change: the later file may move a parameter by its baseline
        # uncertainty (at least 2 % of the range), not across the whole range
        sig = np.clip(np.nan_to_num(std_b, nan=0.25), 0.02, 0.25)
        w_prior = prior_weights(cal_params, data.N / data.n_eff_nom) * 0.25 / sig
        cal = _calibrate(
            data,
            scenario,
            base_fmus,
            cal_params,
            u_prior,
            w_prior,
            st.recal_iterations,
            st,
            log,
            u_start=bres.u,
        )
    else:
        u_prior = u_nominal
        w_prior = prior_weights(cal_params, data.N / data.n_eff_nom)
        cal = _calibrate(
            data, scenario, base_fmus, cal_params, u_prior, w_prior, st.calib_iterations, st, log
        )
    cs = _cal_state(cal, data, cal_params, w_prior, nominals, st)
    floor_energy = {c: n * model_floor[c] for c, n in zip(channels, sizes)}
    log(
        "calibrated: rss/N per channel "
        + ", ".join(f"{c} {cs.per[c]:.3g}" for c in channels)
        + (f"; on a bound: {', '.join(cs.on_bound)}" if cs.on_bound else "")
    )

    # ---- 2. candidates: each effect fitted with the calibration fixed, then jointly
    # recalibrated (linearised in the calibration, verified by simulation)
    skipped, ranked, pairs, signatures = {}, [], [], {}
    refined_by = None  # the candidate whose recalibration without it improved the calibration
    pool = _Pool(max(1, min(st.jobs, os.cpu_count() or 1)), data.init_args(scenario, base_fmus))
    try:
        applicable = []
        for eid in cands:
            ok, why = _applicable(eid, scenario, base_fmus)
            if ok:
                applicable.append(eid)
            else:
                skipped[eid] = why
        # each effect at its default magnitude on the calibrated model: its signature on
        # this experiment (isolability, detectability)
        signatures = _default_signatures(pool, cs, applicable, cat)
        if cs.gap_channels:
            jobs = [
                _candidate_job([e], cs.values, cat, st.effect_budget, cs.n_eff) for e in applicable
            ]
            log(f"fitting {len(jobs)} candidates with the calibration fixed ...")
            fits = pool.map(jobs)
            pool.runs += sum(f["evals"] for f in fits)
            ctx = _ctx_of(pool, cs, cal_params, u_prior, w_prior, data, floor_energy, cat, st)
            ctx.acts_on = _signature_energy(signatures, channels, sizes)
            log("recalibrating jointly with each candidate ...")
            ranked = _joint_all(ctx, fits, st.joint_rounds)
            if st.joint_top and st.joint_iterations:
                lead = ranked[: st.joint_top]
                log(
                    f"full joint fit of {', '.join(c['key'] for c in lead)} with the "
                    "uncertain set ..."
                )
                byk = {f["key"]: f for f in fits}
                for i, c in enumerate(ranked[: st.joint_top]):
                    new = _joint_lm(ctx, byk[c["key"]], c, st.joint_iterations)
                    if new["rss"] < c["rss"]:
                        ranked[i] = new
                ranked.sort(key=lambda c: c["bic"])
            if st.global_top:
                ranked, refit = _global_stage(
                    ctx, ranked, fits, cal, data, scenario, applicable, nominals, log
                )
                if refit is not None:
                    # a better calibration-only explanation: every candidate judged again
                    refined_by, cal, cs, ctx = refit
                    signatures = _default_signatures(pool, cs, applicable, cat)
            for c in ranked:
                if c["rss"] < cs.rss and np.any(c["r"] != cs.r):
                    signatures[c["key"]] = cs.r - c["r_fixed"]
            named = [c for c in ranked if c["named"]]
            if not named and st.try_pairs:
                top = [c for c in ranked if c["closed"] > 0.1][:3]
                pjobs = []
                for a, b in itertools.combinations([c["effects"][0] for c in top], 2):
                    if (
                        EFFECTS[a].switch
                        and EFFECTS[b].switch
                        and EFFECTS[a].host == EFFECTS[b].host
                    ):
                        continue
                    byk = {c["key"]: c for c in ranked}
                    warm = {**_effect_values(byk[a]), **_effect_values(byk[b])}
                    pjobs.append(
                        _candidate_job(
                            sorted([a, b]), cs.values, cat, st.pair_budget, cs.n_eff, warm=warm
                        )
                    )
                if pjobs:
                    log(f"fitting {len(pjobs)} pairs ...")
                    pfits = pool.map(pjobs)
                    pool.runs += sum(f["evals"] for f in pfits)
                    pairs = _joint_all(ctx, pfits, st.joint_rounds)
                    if st.global_top and pairs:
                        # the best pair from many starts too: the singles' magnitudes,
                        # fitted one at a time, are a poor start for two at once
                        lead = min(pairs, key=lambda c: c["bic"])
                        pf = {f["key"]: f for f in pfits}[lead["key"]]
                        log(f"multi-start joint fit of the pair {lead['key']} ...")
                        new, _ = _global_joint(
                            ctx, pf, lead, st, data, scenario, log, _effect_values(lead)
                        )
                        if new["rss"] < lead["rss"]:
                            pairs[pairs.index(lead)] = new
                    best_single = min((c["bic"] for c in ranked), default=cs.bic)
                    for p in pairs:
                        p["named"] = bool(p["named"] and p["bic"] < best_single + st.delta_bic)
    finally:
        pool.close()

    # ---- 3. isolability on this experiment (data-based, after recalibration)
    iso = isolability(signatures, cs.jac, cal_params, cs.free, w_prior, st.collinear, cs.u)
    from .structural import structural_isolability

    iso_struct = structural_isolability(channels, [v for v, _ in cal_params] + applicable)

    # ---- 4. the verdict
    chosen, alternatives = None, []
    named = [c for c in ranked if c["named"]] or [p for p in pairs if p["named"]]
    if cs.gap_channels and named:
        named.sort(key=lambda c: c["bic"])
        chosen = named[0]
        alternatives = [c for c in named[1:] if not iso["pair_isolable"](chosen["key"], c["key"])]
    kind = "effect" if chosen else "nothing_missing" if not cs.gap_channels else "unexplained"
    bound_text = (
        "; on a bound: " + ", ".join(f"{v} ({b})" for v, b in cs.on_bound.items())
        if cs.on_bound
        else ""
    )
    if kind == "effect":
        keys = sorted([chosen["key"]] + [a["key"] for a in alternatives])
        missing = "|".join(keys) if alternatives else chosen["key"]
        verdict = (
            (" or ".join(keys) + ": the data cannot tell them apart (isolability matrix)")
            if alternatives
            else f"missing effect: {chosen['key']}"
        )
        verdict += (
            f"; joint fit with recalibration closes {chosen['closed']:.0%} of the "
            f"excess gap, ΔBIC {chosen['delta_bic']:.0f} against calibration alone" + bound_text
        )
        if chosen["gap_not_acted_on"]:
            # the rest: a gap on channels the effect does not move (another cause)
            per = _per_channel(chosen["r"], channels, sizes)
            verdict += "; a gap remains where it does not act: " + ", ".join(
                f"{c} (rss/N {per[c]:.3g})" for c in chosen["gap_not_acted_on"]
            )
    elif kind == "nothing_missing":
        missing = None
        verdict = (
            "nothing is missing: after calibration the residual energy per sample is "
            f"≤ {st.gap_ratio:g}× the noise floor's on every channel" + bound_text
        )
    else:
        missing = None
        sigt = _signature(cs.gap, cs.gap_channels, cs.per)
        verdict = "a gap remains that no catalogue effect explains: " + sigt + bound_text
        if baseline_info and any(
            baseline_info["rss_per_sample_by_channel"].get(c, 1) > st.gap_ratio
            for c in cs.gap_channels
        ):
            verdict += (
                "; the healthy baseline shows a gap there too (the model, not a change of the rig)"
            )

    # ---- 5. add a named effect to the model, rebuild, rerun; held-out files
    model_info, after_sim, held_out = None, None, []
    if chosen is not None:
        name = model_name(f"{scenario.name}_{'_'.join(chosen['effects'])}")
        eff_vals = {}
        for eid in chosen["effects"]:
            e = EFFECTS[eid]
            eff_vals[eid] = {p.name: chosen["values"][f"{e.host}.{p.name}"] for p in e.params}
        cal_vals = {k: v for k, v in chosen["values"].items() if k in dict(cal_params)}
        info = write_diagnosed_model(
            name,
            eff_vals,
            cal_vals,
            model_dir,
            st.fmu_dir,
            comment=f"fitted on {Path(measured_paths[0]).name}",
        )
        model_info = {
            "path": str(info["model"]),
            "mos": str(info["mos"]),
            "classes": info["classes"],
            "fmus": {k: str(v) for k, v in info["fmus"].items()},
        }
        if st.build:
            log(f"building {info['mos']} ...")
            build_mos(info["mos"])
            after_sim = data.sim.run({}, info["fmus"])
        if after_sim is None:
            after_sim = data.sim.run(chosen["values"], chosen["fmus"])
    gap_after = (
        gap_report(data.t, data.meas, after_sim, data.floors, channels, data.masks)
        if after_sim is not None
        else cs.gap
    )
    for hd in held_data:
        hb = hd.nominal
        hc = hd.sim.run(cs.values)
        ha = None
        if model_info and st.build:
            ha = hd.sim.run({}, model_info["fmus"])
        if ha is None and chosen is not None:
            ha = hd.sim.run(chosen["values"], chosen["fmus"])
        held_out.append(
            {
                "file": str(hd.path),
                "gap_before": _held_gap(hd, hb),
                "gap_calibrated": _held_gap(hd, hc),
                "gap_after": _held_gap(hd, ha if ha is not None else hc),
            }
        )

    report = {
        "scenario": str(scenario_path),
        "measured": [str(p) for p in measured_paths],
        "fit_file": str(measured_paths[0]),
        "baseline": baseline_info,
        "missing_effect": missing,
        "verdict_kind": kind,
        "verdict": verdict,
        "alternatives": [a["key"] for a in alternatives],
        "missing_effects": chosen["effects"] if chosen else [],
        "gap_channels": cs.gap_channels,
        # with a named effect: the gap channels it does not act on, left above the gap
        # threshold (a further cause, unexplained)
        "gap_remaining_channels": chosen["gap_not_acted_on"] if chosen else [],
        "noise_floor": data.floors,
        "model_floor": model_floor,
        "samples": N,
        "effective_samples": cs.n_eff,
        "rss_per_sample": {
            "nominal": rss_nom / N,
            "calibrated": cs.rss / N,
            "chosen": (chosen["rss"] / N) if chosen else None,
        },
        "rss_per_sample_by_channel": {
            "nominal": _per_channel(data.r_nom, channels, sizes),
            "calibrated": cs.per,
            "chosen": (_per_channel(chosen["r"], channels, sizes) if chosen else None),
        },
        "calibration": {
            "parameters": cs.table,
            "on_bound": cs.on_bound,
            "bic": cs.bic,
            "mode": "baseline" if baseline else "on the data, regularised",
            # the calibration was replaced by the recalibration without this candidate
            # from its multi-start joint point (a better calibration-only explanation)
            "refined_by": refined_by,
            "simulations": cal.runs,
        },
        "isolability": iso["public"],
        "isolability_structural": iso_struct,
        "candidates": [_public(c) for c in ranked],
        "pairs": [_public(c) for c in pairs],
        "skipped": skipped,
        "gap_before": gap_nominal,
        "gap_calibrated": cs.gap,
        "gap_after": gap_after,
        "held_out": held_out,
        "model": model_info["path"] if model_info else None,
        "model_build": model_info,
        "settings": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(st).items()},
        "notes": data.sim.notes,
        "simulations": cal.runs + pool.runs,
        "wall_time_s": None,
    }
    from .report import write_report

    report["wall_time_s"] = time.perf_counter() - wall0
    write_report(
        out_dir,
        report,
        data.t,
        data.meas,
        data.nominal,
        cs.sim,
        after_sim,
        data.masks,
        data.floors,
        channels,
        held=[(hd.measured, h) for hd, h in zip(held_data, held_out)],
    )
    log(f"{report['verdict']}  ({report['wall_time_s']:.0f} s; {out_dir / 'report.md'})")
    return report


def _held_gap(hd, sim):
    if sim is None:
        return None
    return gap_report(hd.t, hd.meas, sim, hd.floors, hd.channels, hd.masks)


def _fit_budget(st, t_sim, n_cal, n_cand, with_baseline, log):
    """Settings whose simulation counts fit ``st.time_budget_s`` (one simulation costs
    ``t_sim`` s, ``st.jobs`` run at once): half to the calibration(s), 35 % to the
    candidates, the rest to the joint recalibration and the pairs."""
    import dataclasses

    if not st.time_budget_s:
        return st
    sims = st.time_budget_s * max(st.jobs, 1) / max(t_sim, 1e-3)
    per_iter = n_cal + 2
    per_global = (
        3 * (n_cal + 1)
        + st.global_starts
        + st.global_iterations * (n_cal + 3)
        + st.recheck_iterations * (n_cal + 2)
    )
    cal_share = 0.5 * sims / (2 if with_baseline else 1)
    scan = st.calib_scan and cal_share > (3 * n_cal + 2 + st.calib_starts) + 4 * per_iter
    if scan:
        cal_share -= 3 * n_cal + 2 + st.calib_starts
    cal_share /= 2  # the LM runs from the two best starts
    new = dataclasses.replace(
        st,
        calib_scan=scan,
        calib_iterations=max(1, min(st.calib_iterations, int(cal_share / per_iter))),
        recal_iterations=max(1, min(st.recal_iterations, int(cal_share / per_iter))),
        effect_budget=max(3, min(st.effect_budget, int(0.35 * sims / max(n_cand, 1)))),
        joint_rounds=st.joint_rounds if sims > 400 else 1,
        joint_top=max(
            0, min(st.joint_top, int(0.5 * sims / (max(st.joint_iterations, 1) * (n_cal + 3))))
        ),
        try_pairs=st.try_pairs and sims > 400,
        global_top=max(0, min(st.global_top, int(0.4 * sims / per_global))),
        # the two halves' fits: a scan, a hypercube and LM each, on their share of the set;
        # a half's simulation costs about half a full one (load110_short: drive 0.47,
        # load 0.54 of the full system's time)
        decoupled=st.decoupled
        and scan
        and 0.5 * sims
        > HALF_COST
        * (
            3 * n_cal
            + 2 * st.decoupled_starts
            + st.decoupled_lm_starts * st.decoupled_iterations * (n_cal + 4)
        ),
    )
    if new != st:
        log(
            f"time budget {st.time_budget_s:g} s at {t_sim:.2f} s per simulation: "
            f"{new.calib_iterations} calibration iterations, {new.effect_budget} simulations "
            f"per candidate, {new.joint_top} full joint fits, {new.global_top} multi-start "
            f"joint fits, decoupled start {'on' if new.decoupled else 'off'}, pairs "
            f"{'on' if new.try_pairs else 'off'}"
        )
    return new


def _signature(gap, gap_channels, per_cal):
    parts = []
    for c in gap_channels:
        g = gap.get(c, {})
        regs = sorted(
            g.get("by_regime", {}).items(),
            key=lambda kv: -kv[1]["share_of_gap"] / max(kv[1]["time_share"], 1e-9),
        )
        band = max(g.get("frequency_bands", {"-": 0}).items(), key=lambda kv: kv[1])
        parts.append(
            f"{c} (rss/N {per_cal[c]:.3g}; mostly {band[0]} ({band[1]:.0%})"
            + (f", regime {regs[0][0]}" if regs else "")
            + f", lag {g.get('lag_s', 0.0) * 1e3:.1f} ms)"
        )
    return "; ".join(parts)


def _default_signatures(pool, cs, effects, cat) -> dict:
    """Each effect at its default magnitude on the calibrated model: what it changes in
    the normalised residual on this experiment (isolability, detectability)."""
    jobs = [
        {
            "kind": "run",
            "fixed": dict(cs.values),
            "fmus": _fmus_of([e], cat),
            "values": {f"{EFFECTS[e].host}.{k}": v for k, v in EFFECTS[e].synth_default.items()},
        }
        for e in effects
    ]
    out = {e: cs.r - r_e for e, (r_e, _) in zip(effects, pool.map(jobs))}
    pool.runs += len(jobs)
    return out


def _penalised(res, u_prior, w_prior) -> float:
    return _penalised_r(res.r, res.u, u_prior, w_prior)


def _penalised_r(r, u, u_prior, w_prior) -> float:
    from .calibrate import penalised_cost

    return penalised_cost(r, u, u_prior, w_prior) if r is not None else math.inf


def _recheck(c) -> dict:
    return {k: c[k] for k in ("recheck_rss", "recheck_start") if k in c}


def _decoupled_screen(pool, data, scenario, cal_params, effects, cat, st, n_eff):
    """Each effect fitted on the half of the system that hosts it, driven by the
    measured cut, with the decoupled calibration fixed: the share of that half's
    residual it closes, and the fitted magnitudes ({effect: {var: value}})."""
    subs, _ = subsystems_for(scenario, list(data.measured.signals))
    values = {v: p.from_u(x) for (v, p), x in zip(cal_params, data.decoupled)}
    half_of = {}
    for e in effects:
        for sub in subs:
            if EFFECTS[e].host in sub.hosts:
                half_of[e] = sub.name
    halves = sorted(set(half_of.values()))
    base = pool.map(
        [{"kind": "run", "fixed": values, "fmus": {}, "values": {}, "half": h} for h in halves]
    )
    rss0 = {h: float(r @ r) for h, (r, _) in zip(halves, base)}
    jobs = []
    for e, h in half_of.items():
        job = _candidate_job([e], values, cat, st.effect_budget, n_eff)
        job["half"] = h
        jobs.append(job)
    fits = pool.map(jobs)
    pool.runs += len(halves) + sum(f["evals"] for f in fits)
    share = {
        f["key"]: max(0.0, 1.0 - f["rss"] / max(rss0[half_of[f["key"]]], 1e-300)) for f in fits
    }
    warm = {f["key"]: {v: f["values"][v] for v in f["values"] if v not in values} for f in fits}
    return share, warm


def _fmus_of(effects, cat):
    return {EFFECTS[e].host: cat[e] for e in effects if EFFECTS[e].switch}


def _candidate_job(effects, calibrated, cat, budget, n_eff, warm=None):
    """A fit job for ``effects``' magnitude parameters with the calibration fixed;
    starts at the nominal/default values and each parameter's extra starts, or at
    ``warm`` (``{var: value}`` of an earlier fit)."""
    params = _effect_params(effects)
    starts = []
    if warm:
        starts.append(dict(warm))
    else:
        starts.append({})
        nstart = max((len(p.starts) for _, p in params), default=0)
        for i in range(nstart):
            starts.append({n: p.starts[min(i, len(p.starts) - 1)] for n, p in params if p.starts})
    single_1d = len(params) == 1 and not warm
    return {
        "kind": "fit",
        "key": "+".join(effects),
        "effects": list(effects),
        "fixed": dict(calibrated),
        "fmus": _fmus_of(effects, cat),
        "params": params,
        "starts": starts,
        "budget": budget,
        "n_eff": n_eff,
        "scan": 5 if single_1d else 0,
    }


@dataclass
class _Ctx:
    pool: _Pool
    cal_params: list
    u_cal: np.ndarray
    u_prior: np.ndarray
    w_prior: np.ndarray
    free: np.ndarray
    J_c: np.ndarray
    r_cal: np.ndarray
    rss_cal: float
    N: int
    n_eff: float
    k_cal: int
    bic_cal: float
    channels: list
    sizes: list
    masks: dict
    floor_energy: dict
    gap_channels: list
    calibrated: dict
    cat: dict
    st: Settings
    # {effect: {channel: energy of its default-magnitude signature}} (_signature_energy)
    acts_on: dict = field(default_factory=dict)


def _signature_energy(signatures, channels, sizes) -> dict:
    """Each effect's default-magnitude signature (residual change), its energy by channel."""
    return {
        e: {c: float(np.sum(x**2)) for c, x in zip(channels, _split(r, sizes))}
        for e, r in signatures.items()
    }


def _acts_on(energy, effects) -> dict:
    """The share of each channel in the signature energy of ``effects`` together."""
    tot: dict = {}
    for e in effects:
        for c, x in energy.get(e, {}).items():
            tot[c] = tot.get(c, 0.0) + x
    s = sum(tot.values())
    return {c: (x / s if s > 0 else 0.0) for c, x in tot.items()}


def _ctx_of(pool, cs, cal_params, u_prior, w_prior, data, floor_energy, cat, st) -> _Ctx:
    """The candidates' context: the calibration ``cs`` they are judged against."""
    return _Ctx(
        pool,
        cal_params,
        cs.u,
        u_prior,
        w_prior,
        cs.free,
        cs.jac,
        cs.r,
        cs.rss,
        data.N,
        cs.n_eff,
        cs.k,
        cs.bic,
        data.channels,
        data.sizes,
        data.masks,
        floor_energy,
        cs.gap_channels,
        cs.values,
        cat,
        st,
    )


def _joint_all(ctx, fits, rounds: int = 2):
    """For every fitted candidate, ``rounds`` Gauss-Newton steps of effect + free
    calibration parameters together (the effect's Jacobian by finite differences at the
    current point, the calibration's Jacobian reused; bounded, with the prior), full and
    half step simulated, the best point kept; then the score, the survival test and the
    evidence."""
    h = 0.02
    idx = np.flatnonzero(ctx.free)
    states = []
    for f in fits:
        ps = _effect_params(f["effects"])
        ue = np.array([p.to_u(f["values"][v]) for v, p in ps])
        states.append(
            {
                "f": f,
                "ps": ps,
                "ue": ue,
                "uc": ctx.u_cal.copy(),
                "r": f["r"],
                "sim": f["sim"],
                "rss": f["rss"],
                "H": None,
            }
        )

    def values(stt, ue, uc):
        return {
            **{v: p.from_u(x) for (v, p), x in zip(stt["ps"], ue)},
            **{v: p.from_u(x) for (v, p), x in zip(ctx.cal_params, uc)},
        }

    for _ in range(rounds):
        batch = []
        for stt in states:
            for j in range(len(stt["ps"])):
                uj = stt["ue"].copy()
                uj[j] += h if uj[j] + h <= 1 else -h
                batch.append((stt, j, uj))
        outs = ctx.pool.map(
            [
                {
                    "kind": "run",
                    "fixed": {},
                    "fmus": stt["f"]["fmus"],
                    "values": values(stt, uj, stt["uc"]),
                }
                for stt, j, uj in batch
            ]
        )
        ctx.pool.runs += len(batch)
        for stt in states:
            stt["Je"] = np.zeros((ctx.N, len(stt["ps"])))
        for (stt, j, uj), (rj, _) in zip(batch, outs):
            stt["Je"][:, j] = (rj - stt["r"]) / (uj[j] - stt["ue"][j])
        steps = []
        for stt in states:
            A = np.hstack([stt["Je"], ctx.J_c[:, idx]])
            w = np.concatenate([np.zeros(len(stt["ps"])), ctx.w_prior[idx]])
            stt["H"] = A.T @ A + np.diag(w**2)
            d = _bounded_step(
                A, stt["r"], w, ctx.u_prior[idx] - stt["uc"][idx], stt["ue"], stt["uc"][idx]
            )
            k = len(stt["ps"])
            for scale in (1.0, 0.5):
                ue2 = np.clip(stt["ue"] + scale * d[:k], 0, 1)
                uc2 = stt["uc"].copy()
                uc2[idx] = np.clip(stt["uc"][idx] + scale * d[k:], 0, 1)
                steps.append((stt, ue2, uc2))
        outs = ctx.pool.map(
            [
                {
                    "kind": "run",
                    "fixed": {},
                    "fmus": stt["f"]["fmus"],
                    "values": values(stt, ue2, uc2),
                }
                for stt, ue2, uc2 in steps
            ]
        )
        ctx.pool.runs += len(steps)
        for (stt, ue2, uc2), (r2, s2) in zip(steps, outs):
            rss2 = float(r2 @ r2)
            if s2 is not None and rss2 < stt["rss"]:
                stt.update(ue=ue2, uc=uc2, r=r2, sim=s2, rss=rss2)
    ranked = [_score(ctx, stt["f"], stt["ps"], stt) for stt in states]
    ranked.sort(key=lambda c: c["bic"])
    return ranked


def _effect_params(effects) -> list:
    """(FMU.var, Param) of every magnitude parameter of ``effects``."""
    return [(f"{EFFECTS[e].host}.{p.name}", p) for e in effects for p in EFFECTS[e].params]


def _joint_point(ctx, f, cand):
    """The joint problem of candidate ``cand``: its effect parameters, the start in u
    (effect, then the uncertain set), the prior's centre and weights (none on the
    effect)."""
    ps = _effect_params(f["effects"])
    ue = np.array([p.to_u(cand["effect_values"][v]) for v, p in ps])
    uc = np.array([p.to_u(cand["values"][v]) for v, p in ctx.cal_params])
    u_prior = np.concatenate([ue, ctx.u_prior])
    w = np.concatenate([np.zeros(len(ps)), ctx.w_prior])
    return ps, np.concatenate([ue, uc]), u_prior, w


def _joint_lm(ctx, f, cand, iterations):
    """A full Levenberg-Marquardt fit of the effect's parameters (no prior) together with
    the whole uncertain set (its prior), from the best point the linearised step found."""
    ps, u0, u_prior, w = _joint_point(ctx, f, cand)
    k = len(ps)
    run_many = ctx.pool.runner(ctx.cal_params, fmus=f["fmus"], extra=ps)
    res = lm_fit(run_many, u0, u_prior, w, iterations, start=(cand["r"], cand["sim"]))
    J = res.jac if res.jac is not None else np.zeros((ctx.N, len(u0)))
    H = J.T @ J + np.diag(w**2)
    f2 = dict(f)
    f2["evals"] = f["evals"] + res.runs
    return _score(
        ctx,
        f2,
        ps,
        {"ue": res.u[:k], "uc": res.u[k:], "r": res.r, "sim": res.sim, "rss": res.cost, "H": H},
    )


def _global_stage(ctx, ranked, fits, cal, data, scenario, applicable, nominals, log):
    """The leading candidates' multi-start joint fits (decoupled screening, the halves
    refitted with the effect, the coupled LM from there) and each joint point
    recalibrated without its effect.  Returns the candidates and, when such a
    recalibration beats the calibration, (candidate key, the new calibration, its
    state, the context judging against it) — else None."""
    st, u_prior, w_prior = ctx.st, ctx.u_prior, ctx.w_prior
    byk = {f["key"]: f for f in fits}
    byk_r = {c["key"]: c for c in ranked}
    lead, warm = ranked[: st.global_top], {}
    if data.decoupled is not None:
        # the effects that close most of their own half's residual, with the coupled
        # fits' best: the coupled ranking alone is blind where the calibration the
        # effects were fitted on is distorted
        screen, warm = _decoupled_screen(
            ctx.pool, data, scenario, ctx.cal_params, applicable, ctx.cat, st, ctx.n_eff
        )
        log(
            "decoupled screening (share of its half's residual each closes): "
            + ", ".join(f"{e} {x:.0%}" for e, x in sorted(screen.items(), key=lambda kv: -kv[1]))
        )
        keys = [e for e in sorted(screen, key=lambda e: -screen[e]) if screen[e] > 0.1]
        keys = keys[: st.global_top]
        best = ranked[0]["key"] if ranked and ranked[0]["significant"] else None
        if st.global_top > 1 and best and best not in keys:
            keys = keys[: st.global_top - 1] + [best]
        elif not keys and best:
            keys = [best]
        lead = [byk_r[k] for k in keys if k in byk_r]
    # and every effect a bound points at, beyond the leading ones: its fixed-calibration
    # fit starts where the calibration already stands in for it, so its rank says little
    for eid, where in _pointed_at(ctx, applicable, data).items():
        if eid in byk_r and byk_r[eid] not in lead:
            log(f"{eid} joins the multi-start joint fits: {where} bound, beyond which it acts")
            lead.append(byk_r[eid])
    log(
        f"multi-start joint fit of {', '.join(c['key'] for c in lead)} with the "
        "uncertain set, and each recalibrated without the effect ..."
    )
    ranked = list(ranked)
    better = None  # a calibration-only explanation better than the calibration
    for c in lead:
        new, off = _global_joint(ctx, byk[c["key"]], c, st, data, scenario, log, warm.get(c["key"]))
        if new["rss"] < c["rss"]:
            ranked[ranked.index(c)] = new
        if _penalised(off, u_prior, w_prior) < _penalised(cal, u_prior, w_prior) and (
            better is None
            or _penalised(off, u_prior, w_prior) < _penalised(better[1], u_prior, w_prior)
        ):
            better = (c["key"], off)
    refit = None
    if better is not None:
        key, off = better
        off.runs = cal.runs
        if off.sim is None:
            off.sim = data.nominal
        cs = _cal_state(off, data, ctx.cal_params, w_prior, nominals, st)
        log(
            f"recalibrated without {key} from its joint point: a better "
            f"calibration, rss/N {cs.rss / data.N:.3g}; candidates judged against it"
        )
        acts_on = ctx.acts_on
        ctx = _ctx_of(
            ctx.pool, cs, ctx.cal_params, u_prior, w_prior, data, ctx.floor_energy, ctx.cat, st
        )
        ctx.acts_on = acts_on
        ranked = [_score(ctx, *c["state"]) | _recheck(c) for c in ranked]
        refit = (key, off, cs, ctx)
    ranked.sort(key=lambda c: c["bic"])
    return ranked, refit


def _global_joint(ctx, f, cand, st, data, scenario, log, effect_start=None):
    """The effect and the whole uncertain set fitted from many starts: a coordinate scan
    around the candidate's joint point, a Latin hypercube over the effect's and the set's
    ranges, LM from the best.  Then the calibration-only explanation nearest to that
    point: the effect switched off and the uncertain set recalibrated from the joint
    point's values (the effect's evidence must survive this).  Returns (candidate,
    LMResult of the recalibration without the effect)."""
    from .calibrate import lm_fit as _lm

    ps, u0, u_prior, w = _joint_point(ctx, f, cand)
    k = len(ps)
    ue = u0[:k]
    dec, runs_dec = [], 0
    if st.decoupled and data.decoupled is not None:
        # the half that hosts the effect, fitted alone with it from the decoupled
        # calibration and the screening's magnitude (the other half as calibrated there)
        ud = np.concatenate([ue, data.decoupled])
        if effect_start:
            ud[:k] = [p.to_u(effect_start[v]) for v, p in ps]
        u_dec, runs_dec = _decoupled_fit(
            ctx.pool,
            data,
            scenario,
            ps + list(ctx.cal_params),
            ud,
            u_prior,
            w,
            st,
            log,
            fmus=f["fmus"],
            # the half that hosts the effect(s); both halves for a pair across the cut
            only=ps[0][0] if len({EFFECTS[e].host for e in f["effects"]}) == 1 else None,
            n_effect=k,
        )
        if u_dec is not None:
            dec.append(u_dec)
    res = _multistart_lm(
        ctx.pool.runner(ctx.cal_params, fmus=f["fmus"], extra=ps),
        u0,
        u_prior,
        w,
        st.global_iterations,
        scan=not dec,  # the decoupled start replaces the blind search
        n_starts=0 if dec else st.global_starts,
        lm_starts=1,
        start=(cand["r"], cand["sim"]),
        extra_starts=dec,
    )
    J = res.jac if res.jac is not None else np.zeros((ctx.N, len(u0)))
    f2 = dict(f)
    f2["evals"] = cand["evals"] + res.runs + runs_dec
    best = {
        "ue": res.u[:k],
        "uc": res.u[k:],
        "r": res.r,
        "sim": res.sim,
        "rss": res.cost,
        "H": J.T @ J + np.diag(w**2),
    }
    new = _score(ctx, f2, ps, best)
    run_cal = ctx.pool.runner(ctx.cal_params)
    starts = [res.u[k:]]
    folded = _absorbed_start(ctx, f["effects"], new["effect_values"], res.u[k:], data)
    if folded is not None:
        starts.append(folded)
    # the better of: the effect switched off, and (where an uncertain parameter acts
    # alike) the effect folded into that parameter
    outs = run_cal(starts)
    costs = [_penalised_r(o[0], u, ctx.u_prior, ctx.w_prior) for o, u in zip(outs, starts)]
    i = int(np.argmin(costs))
    off = _lm(run_cal, starts[i], ctx.u_prior, ctx.w_prior, st.recheck_iterations, start=outs[i])
    off.runs += len(starts)
    new["recheck_rss"] = off.cost
    new["recheck_start"] = "folded into the uncertain set" if i == 1 else "effect switched off"
    return new, off


def _operating_point(data) -> dict:
    """The measurement's typical absolute pressure of the loaded chamber [Pa] (the
    median over time of max(p_a, p_b) + 1 atm), for folding an effect into a parameter."""
    from .catalogue import P_ATM

    if "p_a" in data.meas and "p_b" in data.meas:
        return {"p_abs": float(np.median(np.maximum(data.meas["p_a"], data.meas["p_b"]))) + P_ATM}
    return {}


def _pointed_at(ctx, applicable, data) -> dict:
    """The effects a calibration bound points at: an uncertain parameter that an effect
    folds into (catalogue ``Effect.absorbed``) sits on the bound the effect moves it
    toward (``drive_delay``: ``tau_mech`` upper; ``entrained_air``: ``beta`` lower;
    ``torque_limit``: ``I_max`` lower).  The range is the rig's normal spread and the
    effect what lies beyond it, so such a bound is the effect's evidence, whatever its
    fit with the calibration fixed said.  {effect id: "FMU.var (side)"}."""
    values = ctx.calibrated
    side = {
        v: ("lower" if b < 0 else "upper")
        for (v, _), b in zip(ctx.cal_params, _bound_flags(ctx.u_cal))
        if b != 0
    }
    op = _operating_point(data)
    out = {}
    for eid in applicable:
        e = EFFECTS[eid]
        if e.absorbed is None or not e.synth_default:
            continue
        try:
            folded = e.absorbed(
                {f"{e.host}.{k}": v for k, v in e.synth_default.items()}, values, op
            )
        except KeyError:  # a parameter it folds into is not in the calibrated set
            continue
        for var, val in folded.items():
            toward = "upper" if val > values[var] else "lower" if val < values[var] else None
            if toward is not None and side.get(var) == toward:
                out[eid] = f"{var} ({toward})"
    return out


def _absorbed_start(ctx, effects, effect_values, u_cal, data):
    """The calibration (in u) with ``effects`` folded into the uncertain parameters that
    act alike (catalogue ``Effect.absorbed``), or None when none does."""
    cal = {v: p.from_u(x) for (v, p), x in zip(ctx.cal_params, u_cal)}
    folded = dict(cal)
    for eid in effects:
        fold = EFFECTS[eid].absorbed
        if fold is not None:
            folded.update(fold(effect_values, folded, _operating_point(data)))
    if folded == cal:
        return None
    return np.array([p.to_u(folded[v]) for v, p in ctx.cal_params])


def _bounded_step(A, r, w, prior_offset, ue, uc):
    """Gauss-Newton step d of [effect u; free calibration u] inside [0, 1], with the
    calibration's prior rows: min |A d + r|² + |w (d - prior_offset)|²."""
    from scipy.optimize import lsq_linear

    k = len(ue)
    off = np.concatenate([np.zeros(k), prior_offset])
    AA = np.vstack([A, np.diag(w)])
    bb = np.concatenate([-r, w * off])
    lo = -np.concatenate([ue, uc])
    hi = 1 - np.concatenate([ue, uc])
    try:
        return lsq_linear(AA, bb, bounds=(lo, hi + 1e-15)).x
    except (ValueError, np.linalg.LinAlgError):
        return np.zeros(A.shape[1])


def _score(ctx, f, ps, best):
    from scipy.stats import chi2

    st = ctx.st
    k_e = len(ps)
    b = bic(best["rss"], ctx.N, ctx.n_eff, ctx.k_cal + k_e)
    d = b - ctx.bic_cal
    total_floor = sum(ctx.floor_energy.values())
    ex = ctx.rss_cal - total_floor
    closed = float(np.clip((ctx.rss_cal - best["rss"]) / ex, 0, 1)) if ex > 0 else 0.0
    per_before = {
        c: float(np.sum(p**2)) for c, p in zip(ctx.channels, _split(ctx.r_cal, ctx.sizes))
    }
    per_after = {c: float(np.sum(p**2)) for c, p in zip(ctx.channels, _split(best["r"], ctx.sizes))}
    closed_ch = {}
    for c in ctx.gap_channels:
        exc = per_before[c] - ctx.floor_energy[c]
        closed_ch[c] = (
            float(np.clip((per_before[c] - per_after[c]) / exc, 0, 1)) if exc > 0 else 1.0
        )
    # survival: the effect's distance from "off", with the calibration free (the joint
    # normal matrix's marginal covariance), as a chi² with k_e degrees of freedom
    H = best["H"]
    s2 = max(best["rss"] / ctx.N, 1.0)
    try:
        cov = np.linalg.pinv(H)[:k_e, :k_e] * s2 * (ctx.N / ctx.n_eff)
    except np.linalg.LinAlgError:
        cov = np.full((k_e, k_e), np.inf)
    tested = [j for j, (_, p) in enumerate(ps) if p.tested]
    du = np.array([best["ue"][j] - ps[j][1].to_u(ps[j][1].off_value) for j in tested])
    try:
        sub = cov[np.ix_(tested, tested)]
        stat = float(du @ np.linalg.pinv(sub) @ du)
    except (np.linalg.LinAlgError, ValueError):
        stat = 0.0
    survives = bool(stat > chi2.ppf(st.survival, len(tested))) if tested else False
    r2 = _r2_total(best["r"], ctx.sizes)
    e_after = regime_energy(r2, ctx.masks)
    e_cal = regime_energy(_r2_total(ctx.r_cal, ctx.sizes), ctx.masks)
    by_regime = {}
    for reg, eb in e_cal.items():
        ea = e_after.get(reg, eb)
        by_regime[reg] = float((eb - ea) / max(eb - 1.0, 1e-9)) if eb > 1.0 else 0.0
    top = sorted(by_regime.items(), key=lambda kv: -kv[1])[:3]
    values = {v: p.from_u(x) for (v, p), x in zip(ps, best["ue"])}
    recal = {v: p.from_u(x) for (v, p), x in zip(ctx.cal_params, best["uc"])}
    std = {
        v: float(math.sqrt(max(cov[j, j], 0.0)) / p.du_dvalue(values[v]))
        for j, (v, p) in enumerate(ps)
        if np.isfinite(cov[j, j])
    }
    significant = bool(d < st.delta_bic)
    per_after_n = _per_channel(best["r"], ctx.channels, ctx.sizes)
    # where the effect acts on this experiment (its default-magnitude signature): a gap
    # on a channel it does not move remains beside it, and is reported
    acts_on = _acts_on(ctx.acts_on, f["effects"])
    foreign = {c for c in closed_ch if acts_on.get(c, 1.0) < st.acts_on_share}
    exempt = foreign if st.exempt_not_acted_on else set()
    # every channel with a gap: closed by half, or left within twice the gap threshold
    explains = bool(
        closed >= st.min_closed
        and all(
            x >= st.min_closed_channel or per_after_n[c] <= 2 * st.gap_ratio or c in exempt
            for c, x in closed_ch.items()
        )
    )
    remaining = [c for c in ctx.gap_channels if c in foreign and per_after_n[c] > st.gap_ratio]
    return {
        "key": f["key"],
        "effects": f["effects"],
        "values": {**recal, **values},
        "effect_values": values,
        "std": std,
        "rss": best["rss"],
        "rss_fixed": f["rss"],
        "r": best["r"],
        "r_fixed": f["r"],
        "sim": best["sim"],
        "fmus": f["fmus"],
        "n": ctx.N,
        "delta_bic": d,
        "bic": b,
        "closed": closed,
        "closed_by_channel": closed_ch,
        "signature_share_by_channel": acts_on,
        "gap_not_acted_on": remaining,
        "survival_chi2": stat,
        "survives_recalibration": survives,
        "significant": significant,
        "explains_gap": explains,
        "named": bool(significant and survives and explains and ctx.gap_channels),
        "evidence": {
            "closes_by_regime": by_regime,
            "strongest_regimes": [t for t, _ in top],
            "rss_per_sample_by_channel": _per_channel(best["r"], ctx.channels, ctx.sizes),
        },
        "recalibrated": {
            v: x for v, x in recal.items() if abs(x - ctx.calibrated[v]) > 1e-12 * max(abs(x), 1)
        },
        "evals": f["evals"],
        "seconds": f["seconds"],
        "state": (f, ps, best),  # to judge it again against a better calibration
    }


def _effect_values(c):
    return dict(c["effect_values"])


def _public(c):
    fitted = {}
    for e in c["effects"]:
        E = EFFECTS[e]
        for p in E.params:
            var = f"{E.host}.{p.name}"
            fitted[var] = {
                "value": c["effect_values"].get(var),
                "std": c["std"].get(var),
                "unit": p.unit,
            }
    return {
        "effect": c["key"],
        "score": -c["delta_bic"],
        "delta_bic": c["delta_bic"],
        "closed_share_of_gap": c["closed"],
        "closed_by_channel": c["closed_by_channel"],
        "signature_share_by_channel": c["signature_share_by_channel"],
        # gap channels the effect does not move, still above the gap threshold after it
        "gap_not_acted_on": c["gap_not_acted_on"],
        "significant": c["significant"],
        "survives_recalibration": c["survives_recalibration"],
        "survival_chi2": c["survival_chi2"],
        "explains_gap": c["explains_gap"],
        "named": c["named"],
        "rss_per_sample": c["rss"] / max(c["n"], 1),
        "rss_per_sample_calibration_fixed": c["rss_fixed"] / max(c["n"], 1),
        # the same point with the effect off and the uncertain set recalibrated
        "rss_per_sample_without_effect": (
            c["recheck_rss"] / max(c["n"], 1) if "recheck_rss" in c else None
        ),
        # where the recalibration without the effect started: switched off, or folded
        # into the uncertain parameters that act alike
        "recalibration_without_effect_start": c.get("recheck_start"),
        "fitted": fitted,
        "recalibrated": c["recalibrated"],
        "evidence": c["evidence"],
        "simulations": c["evals"],
        "fit_seconds": c["seconds"],
    }
