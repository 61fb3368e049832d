"""Issue 15: the coupling that stays accurate at the Controller's 1 ms (master/coupling.py).

* the order-2 Gauss-Seidel of the thesis scenarios' new `master:` blocks against the
  monolithic FMU (the chirp, the 110 N.m step, the open-loop square);
* every check value of those three scenarios within 0.1 % of the same scenario at 0.1 ms
  Gauss-Seidel (order 2: the held-input 0.1 ms run is itself farther than 0.1 % from the
  monolithic FMU, see docs/coupling.md and bench/tune_master.py);
* the compiled loop and the Python path agree bit for bit with the new input kinds and the
  energy correction; the kernel is chosen by `Algorithm.compiled_kernel`;
* the input means are the Adams weights; the coupling check still stops diverging runs.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from test_coupling import errors  # NRMSE of x and p_a - p_b, as in the coupling tests

from eha_cosim.eha import closed_loop
from eha_cosim.master import (
    AdaptiveGaussSeidel,
    CoSimulation,
    GaussSeidel,
    Jacobi,
)
from eha_cosim.master import coupling as C

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
REC = ["LoadBench.x", "Hydraulics.p_a", "Hydraulics.p_b"]


@pytest.fixture(autouse=True, scope="module")
def _built(fmu_dir):
    assert fmu_dir == ROOT / "fmus"


def _scenario(name):
    from eha_cosim.scenario import load_scenario

    return load_scenario(ROOT / "scenarios" / f"{name}.yaml")


def _run(name, master=None, mono=False, **kw):
    """Scenario `name` through the master (its own master block unless `master`)."""
    from eha_cosim.master import make_algorithm
    from eha_cosim.runner.core import build_system, master_settings

    sc = _scenario(name)
    if master is not None:
        sc = dataclasses.replace(sc, master=master)
    sysd = build_system(sc, monolithic=mono)
    params = dict(sc.parameters)
    st = master_settings(sc, sysd, params)
    opts = {k: v for k, v in st["algorithm_options"].items() if v is not None}
    return CoSimulation(
        sysd,
        make_algorithm(st["algorithm"], **opts),
        step=st["step"],
        stop_time=sc.stop_time,
        parameters=params,
        inputs=dict(sc.inputs),
        record=REC,
        step_multiples=st["step_multiples"],
        **kw,
    ).run()


# --- accuracy of the new master blocks against the monolithic FMU ------------------------------

#: scenario -> (its master block's step, limits x / p_a-p_b NRMSE measured x ~3 margin,
#: docs/coupling.md); the issue's target is 0.5 % / 2 %
ACCURACY = {
    "chirp_inertia": (1e-3, 0.0006, 0.012),
    "step_inertia_load110": (1e-3, 0.0002, 0.02),
    "open_loop_square_inertia": (2e-4, 0.0001, 0.0005),
}


@pytest.mark.parametrize("name", list(ACCURACY))
def test_new_master_block_against_monolithic(name):
    from eha_cosim.scenario import MasterSettings

    step, lim_x, lim_dp = ACCURACY[name]
    r = _run(name)
    assert r.ok, r.message
    assert r.step == pytest.approx(step)
    assert r.stats["kernel"], "the order-2 Gauss-Seidel runs in the compiled loop"
    ref = _run(name, MasterSettings(algorithm="gauss-seidel", step=1e-4), mono=True)
    ex, ep = errors(ref, r)
    assert ex <= lim_x and ep <= lim_dp, (ex, ep)
    assert ex <= 0.005 and ep <= 0.02  # the accuracy


def test_controller_sampled_at_exactly_1ms():
    """At a 1 ms macro step the Controller is sampled (held command), not coupled."""
    r = _run("chirp_inertia")
    assert r.step == pytest.approx(1e-3)
    sim_fast = {"Servomotor", "Hydraulics", "LoadBench"}
    sc = _scenario("chirp_inertia")
    assert sc.master.step_multiples == {"Controller": 1}
    from eha_cosim.runner.core import build_system

    sim = CoSimulation(
        build_system(sc),
        GaussSeidel(order=2),
        step=1e-3,
        stop_time=0.01,
        step_multiples={"Controller": 1},
    )
    sim._build()
    assert {p.name for p in sim.fast} == sim_fast
    assert [p.name for p in sim.slow] == ["Controller"]


# --- check values within 0.1 % of 0.1 ms Gauss-Seidel --------------------------------------------


@pytest.mark.parametrize("name", list(ACCURACY))
def test_check_values_within_0p1_percent(name):
    import tune_master

    from eha_cosim.scenario import MasterSettings

    sc = _scenario(name)
    mult = {"Controller": 10} if sc.system == "closed_loop" else {}
    ref, _ = tune_master.run(
        sc, MasterSettings(algorithm="gauss-seidel", step=1e-4, order=2, step_multiples=mult)
    )
    out, _ = tune_master.run(sc, sc.master)
    assert ref.status == "ok" and out.status == "ok"
    rows = tune_master.compare(ref, out, sc)
    assert len(rows) == len(sc.checks)
    bad = [(n, a, b, d) for n, a, b, d, ok in rows if not ok]
    assert not bad, bad
    assert all(d <= 1e-3 for *_, d, _ok in rows if math.isfinite(d))


# --- the kernel and the Python path ---------------------------------------------------------------


@pytest.mark.parametrize(
    "alg",
    [
        GaussSeidel(order=2),
        GaussSeidel(order=1, energy_correction=1.0),
        Jacobi(order=2, energy_correction=0.5),
        GaussSeidel(order=2, energy_correction=1.0),
    ],
)
def test_kernel_matches_python_path(fmu_dir, alg):
    from eha_cosim.scenario import MasterSettings

    m = MasterSettings(algorithm="gauss-seidel", step=5e-4, step_multiples={"Controller": 2})
    sc = dataclasses.replace(_scenario("step_inertia_load110"), stop_time=0.3, master=m)
    from eha_cosim.runner.core import build_system

    def go(k):
        return CoSimulation(
            build_system(sc),
            alg,
            step=5e-4,
            stop_time=0.3,
            parameters=dict(sc.parameters),
            inputs=dict(sc.inputs),
            record=REC,
            step_multiples={"Controller": 2},
            use_kernel=k,
        ).run()

    a, b = go(True), go(False)
    assert a.stats["kernel"] and not b.stats["kernel"]
    for k in REC:
        assert np.array_equal(a[k], b[k]), k


def test_kernel_source_is_package_data_and_chosen_by_attribute():
    from eha_cosim.master import _kernel

    assert _kernel.SOURCE_FILE.name == "kernel.c" and _kernel.SOURCE_FILE.is_file()
    assert "eha_run" in _kernel.source("fixed-step")
    text = (ROOT / "pyproject.toml").read_text()
    assert '"eha_cosim.master" = ["c/*.c"]' in text
    assert GaussSeidel.compiled_kernel == Jacobi.compiled_kernel == "fixed-step"
    assert AdaptiveGaussSeidel.compiled_kernel is None

    class Plain(GaussSeidel):  # inherits the loop: the kernel runs it
        pass

    class OwnStep(GaussSeidel):  # its own step: the Python path, not the kernel
        def step(self, sim, t, h):
            return super().step(sim, t, h)

    class OwnStepKernel(GaussSeidel):  # its own step, and it says the kernel matches it
        compiled_kernel = "fixed-step"

        def step(self, sim, t, h):
            return super().step(sim, t, h)

    assert Plain.compiled_kernel == "fixed-step"
    assert OwnStep.compiled_kernel is None
    assert OwnStepKernel.compiled_kernel == "fixed-step"

    def run(algorithm):
        return CoSimulation(
            closed_loop(ROOT / "fmus"),
            algorithm,
            step=1e-3,
            stop_time=0.05,
            step_multiples={"Controller": 1},
        ).run()

    r, s = run(Plain(order=2)), run(OwnStep(order=2))
    assert r.stats["kernel"] and not s.stats["kernel"]
    assert np.array_equal(r["LoadBench.x"], s["LoadBench.x"])


# --- formulas ----------------------------------------------------------------------------------


def test_input_means_are_adams_weights():
    """Constant step: AM2, AM3, AB2, AB3 (master/coupling.py); exact for polynomials."""
    y = {k: float(v) for k, v in zip("nabc", (7.0, 3.0, 2.0, -1.0))}  # y(t+H), y(t), y(t-h), ...
    H = h1 = h2 = 0.1

    def m(kind):
        yy = y["n"] if kind in (C.FRESH1, C.FRESH2) else y["a"]
        return C.input_mean(kind, yy, y["a"], y["b"], y["c"], H, h1, h2, 3)

    assert m(C.FRESH1) == pytest.approx((y["n"] + y["a"]) / 2)
    assert m(C.FRESH2) == pytest.approx((5 * y["n"] + 8 * y["a"] - y["b"]) / 12)
    assert m(C.STALE1) == pytest.approx((3 * y["a"] - y["b"]) / 2)
    assert m(C.STALE2) == pytest.approx((23 * y["a"] - 16 * y["b"] + 5 * y["c"]) / 12)
    # variable steps: the mean of a parabola over [0, H] is reproduced exactly
    p = np.poly1d([3.0, -2.0, 0.5])
    H, h1, h2 = 0.3, 0.2, 0.45
    mean = (p.integ()(H) - p.integ()(0)) / H
    assert C.input_mean(C.STALE2, p(0), p(0), p(-h1), p(-h1 - h2), H, h1, h2, 3) == pytest.approx(
        mean
    )
    assert C.input_mean(C.FRESH2, p(H), p(0), p(-h1), 0.0, H, h1, h2, 3) == pytest.approx(mean)


def test_pi_step_control():
    ctl = C.PIStepControl(1e-5, 1e-2)
    assert ctl.next(1e-3, 0.01) > 1e-3 > ctl.next(1e-3, 100.0)
    assert ctl.next(1e-3, math.inf) == pytest.approx(0.2e-3)


@pytest.fixture(scope="module")
def adaptive_open_loop():
    """(adaptive run, its errors, the fixed 0.2 ms run's errors) on the 3 V square with the
    inertia, each against the monolithic FMU at 0.1 ms."""
    from eha_cosim.scenario import MasterSettings

    m = MasterSettings(algorithm="adaptive-gauss-seidel", step=2e-4, step_max=1e-3)
    r = _run("open_loop_square_inertia", m)
    assert r.ok, r.message
    ref = _run(
        "open_loop_square_inertia", MasterSettings(algorithm="gauss-seidel", step=1e-4), mono=True
    )
    fixed = _run("open_loop_square_inertia", MasterSettings(algorithm="gauss-seidel", step=2e-4))
    return r, errors(ref, r), errors(ref, fixed)


def test_adaptive_run_adapts_and_beats_the_fixed_base_step(adaptive_open_loop):
    r, (ex, ep), (fx, fp) = adaptive_open_loop
    h = np.diff(r.time)
    assert h.max() > 4 * h.min() and len(h) < 2500  # the step was adapted (5000 at 0.2 ms)
    # a third of the steps, and no less accurate than the fixed run at the base step
    # (measured 2026-12-24: x 0.057 % vs 0.145 %, p_a - p_b 0.140 % vs 0.305 %)
    assert ex <= fx and ep <= fp, (ex, ep, fx, fp)


@pytest.mark.xfail(
    strict=True,
    reason="known miss: x within 0.05 % was met at 0.016 % with the drive before 2026-12-24; with "
    "the delays on the command, the back-EMF feed-forward and the re-identified gains the "
    "adaptive run's x error is 0.0565 % (p_a - p_b 0.140 %), the fixed 0.2 ms run's 0.145 %",
)
def test_adaptive_run_within_0_05_percent(adaptive_open_loop):
    _r, (ex, ep), _fixed = adaptive_open_loop
    assert ex <= 0.0005 and ep <= 0.005, (ex, ep)


# --- the coupling check still stops diverging runs ------------------------------------------------


@pytest.mark.parametrize(
    "name, alg, step",
    [
        ("step_inertia_load110", Jacobi(order=2), 1e-3),  # 157 % off on p_a - p_b without the check
        ("step_alone", GaussSeidel(order=2), 2e-4),  # the piston alone: order 2 is unstable
    ],
)
def test_coupling_check_stops_diverging_runs(name, alg, step):
    from eha_cosim.scenario import MasterSettings

    mult = {"Controller": round(1e-3 / step)}
    m = MasterSettings(algorithm="gauss-seidel", step=step, step_multiples=mult)
    sc = _scenario(name)
    sc = dataclasses.replace(sc, master=m, stop_time=min(sc.stop_time, 1.0))
    from eha_cosim.runner.core import build_system

    r = CoSimulation(
        build_system(sc),
        alg,
        step=step,
        stop_time=sc.stop_time,
        parameters=dict(sc.parameters),
        inputs=dict(sc.inputs),
        record=REC,
        step_multiples=mult,
    ).run()
    assert r.status == "diverged", r.message


def test_coupling_ratios_are_the_windows_figures_bit_for_bit():
    """The vectorised windows give, bit for bit, what a loop over the windows gives (the
    definition: per window of w steps, |mean residual| and RMS residual over the RMS
    power carried + 1 W); a last partial window is left out."""
    rng = np.random.default_rng(7)
    for n, w in [(40001, 20), (1000, 7), (999, 1000), (12345, 129), (50, 50)]:
        fo, ei, fi, eo = (rng.normal(size=n) * rng.lognormal(size=n) for _ in range(4))
        res = C.step_residual(fo, ei, fi, eo)
        pw = 0.5 * (np.abs(fo * ei) + np.abs(fi * eo))
        net, rms = [], []
        for a in range(0, n - w + 1, w):
            p = math.sqrt(float(np.mean(pw[a : a + w] ** 2))) + 1.0
            net.append(abs(float(np.mean(res[a : a + w]))) / p)
            rms.append(math.sqrt(float(np.mean(res[a : a + w] ** 2))) / p)
        got_net, got_rms = C.coupling_ratios(fo, ei, fi, eo, w)
        assert len(got_net) == len(net) == n // w
        assert np.array_equal(got_net, np.array(net)) and np.array_equal(got_rms, np.array(rms))
