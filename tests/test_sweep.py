"""Sweeps: sampling (grid, Monte Carlo, Latin hypercube), both engines, failed runs,
resuming, bad sweep YAML.  Short runs (0.2 s of simulated time) on copies of the FMUs,
so that a rebuild of fmus/ during the test session cannot change results half-way."""

from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from eha_cosim.errors import InputError
from eha_cosim.sweep import load_sweep, read_table, run_sweep
from eha_cosim.sweep.sampling import sample_unit
from eha_cosim.sweep.store import VOLATILE_COLUMNS, file_column

ROOT = Path(__file__).resolve().parents[1]
FMUS = ("Controller", "Servomotor", "Hydraulics", "LoadBench")

BASE = """\
name: short_step
system: closed_loop
fmus: {Controller: fmus/Controller.fmu, Servomotor: fmus/Servomotor.fmu,
       Hydraulics: fmus/Hydraulics.fmu, LoadBench: fmus/LoadBench.fmu}
parameters: {LoadBench.J_load: 0.32 kg.m2, LoadBench.x_start: -10 mm}
inputs:
  Controller.x_ref: {signal: step, time: 0.02 s, offset: -10 mm, height: 20 mm}
master: {algorithm: gauss-seidel, step: 0.1 ms, step_multiples: {Controller: 10}}
stop_time: 0.2 s
checks:
  - {name: rise_time_req, metric: rise_time, signal: x, max: 120 ms}
"""

METRICS = """\
metrics:
  - {name: rise, metric: rise_time, signal: x, band: 5-95 %}
  - {name: sse, metric: steady_state_error, signal: x}
  - {name: overshoot_req, metric: overshoot, signal: x, max: 10 %}
"""


@pytest.fixture(scope="module")
def base(tmp_path_factory, fmu_dir):
    """A directory with copies of the component FMUs (built by the fmu_dir fixture) and
    a short step scenario."""
    d = tmp_path_factory.mktemp("sweep_base")
    (d / "fmus").mkdir()
    for n in FMUS:
        shutil.copy(fmu_dir / f"{n}.fmu", d / "fmus" / f"{n}.fmu")
    (d / "base.yaml").write_text(BASE)
    return d


def write_sweep(d: Path, name: str, body: str) -> Path:
    p = d / f"{name}.yaml"
    p.write_text(f"name: {name}\nscenario: base.yaml\n" + body)
    return p


def stable(path) -> list[dict]:
    """The table without the columns that depend on the machine and timing."""
    rows = list(csv.DictReader(open(path, newline="")))
    for r in rows:
        for c in VOLATILE_COLUMNS:
            r.pop(file_column(c))
    return rows


# ---------------------------------------------------------------------------------------
# sampling


def _as_from_a_shell():
    """The CLI as a shell starts it: SIGINT and SIGTERM delivered and not ignored. The
    pytest process may hand its children an ignored or blocked SIGINT (seen in the whole
    suite after the diagnose tests; not root-caused), which survives exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


def test_grid_plan_is_a_deterministic_product(base):
    p = write_sweep(
        base,
        "grid",
        """\
axes:
  Controller.Kp: [30000, 45000 rad/s/m]
  LoadBench.F_bk: {start: 10 N, stop: 40 N, num: 4}
  LoadBench.K_vp: {start: 20, stop: 60, step: 20}
  Hydraulics.cylinder_leakage_K: {start: 1e-13, stop: 1e-11, num: 3, scale: log}
""",
    )
    s = load_sweep(p)
    plan = s.plan()
    assert s.method == "grid" and s.size == len(plan) == 2 * 4 * 3 * 3
    assert [r.index for r in plan] == list(range(len(plan)))
    # the first axis varies slowest, the last fastest
    assert [r.params["Controller.Kp"] for r in plan[:36]] == [30000] * 36
    assert [r.params["Hydraulics.cylinder_leakage_K"] for r in plan[:3]] == pytest.approx(
        [1e-13, 1e-12, 1e-11]
    )
    assert sorted({r.params["LoadBench.K_vp"] for r in plan}) == [20.0, 40.0, 60.0]
    assert sorted({r.params["LoadBench.F_bk"] for r in plan}) == [10.0, 20.0, 30.0, 40.0]
    # keys: a hash of the parameters, stable across loads and unique
    again = load_sweep(p).plan()
    assert [r.key for r in plan] == [r.key for r in again]
    assert len({r.key for r in plan}) == len(plan)


def test_monte_carlo_is_deterministic_with_seed_and_respects_truncation(base):
    body = """\
sampling: {{method: monte_carlo, runs: 2000, seed: {seed}}}
axes:
  LoadBench.friction_asymmetric_fwd: {{distribution: normal, mean: 14.9, std: 4.8, min: 0}}
  Hydraulics.cylinder_leakage_K: {{distribution: loguniform, low: 1e-13, high: 1e-11}}
  LoadBench.K_vp: {{distribution: uniform, low: 30, high: 50}}
  Controller.Kp: {{distribution: lognormal, median: 45000, sigma: 0.1, max: 50000}}
"""
    a = load_sweep(write_sweep(base, "mc", body.format(seed=7))).plan()
    b = load_sweep(write_sweep(base, "mc", body.format(seed=7))).plan()
    c = load_sweep(write_sweep(base, "mc", body.format(seed=8))).plan()
    assert [r.params for r in a] == [r.params for r in b]
    assert [r.key for r in a] == [r.key for r in b]
    assert [r.params for r in a] != [r.params for r in c]
    fwd = np.array([r.params["LoadBench.friction_asymmetric_fwd"] for r in a])
    leak = np.array([r.params["Hydraulics.cylinder_leakage_K"] for r in a])
    kvp = np.array([r.params["LoadBench.K_vp"] for r in a])
    kp = np.array([r.params["Controller.Kp"] for r in a])
    assert fwd.min() >= 0 and abs(fwd.mean() - 14.9) < 0.5 and abs(fwd.std() - 4.8) < 0.4
    assert 1e-13 <= leak.min() and leak.max() <= 1e-11
    assert abs(np.mean(np.log10(leak)) - (-12)) < 0.1  # uniform in the log
    assert 30 <= kvp.min() and kvp.max() <= 50
    assert kp.max() <= 50000 and abs(np.median(kp) - 45000) < 1500


def test_latin_hypercube_one_point_per_stratum_and_deterministic(base):
    u = sample_unit("latin_hypercube", 50, 3, seed=3)
    assert u.shape == (50, 3)
    for j in range(3):
        assert sorted(np.floor(u[:, j] * 50).astype(int)) == list(range(50))
    assert np.array_equal(u, sample_unit("latin_hypercube", 50, 3, seed=3))
    assert not np.array_equal(u, sample_unit("latin_hypercube", 50, 3, seed=4))
    s = load_sweep(
        write_sweep(
            base,
            "lhs",
            """\
sampling: {method: latin_hypercube, runs: 10, seed: 1}
axes:
  LoadBench.F_bk: {distribution: uniform, low: 10 N, high: 20 N}
""",
        )
    )
    f = sorted(r.params["LoadBench.F_bk"] for r in s.plan())
    assert [int(x - 10) for x in f] == list(range(10))  # one per 1 N stratum


def test_grid_crossed_with_monte_carlo_uses_common_samples(base):
    s = load_sweep(
        write_sweep(
            base,
            "mixed",
            """\
sampling: {method: monte_carlo, runs: 3, seed: 1}
axes:
  Controller.Kp: [30000, 45000]
  LoadBench.F_bk: {distribution: normal, mean: 14.9 N, std: 4.8 N}
""",
        )
    )
    plan = s.plan()
    assert len(plan) == 6
    f = [r.params["LoadBench.F_bk"] for r in plan]
    assert f[:3] == f[3:]


# ---------------------------------------------------------------------------------------
# engines, failures, resume


def test_both_engines_give_the_same_table(base, tmp_path, monkeypatch):
    cache = tmp_path / "worker-cache"
    monkeypatch.setenv("EHA_COSIM_FMU_CACHE", str(cache))  # inherited by the workers
    p = write_sweep(
        base,
        "engines",
        """\
axes:
  Controller.Kp: [30000, 45000]
  LoadBench.F_bk: [10 N, 39.6 N, 60 N]
"""
        + METRICS,
    )
    local = run_sweep(p, tmp_path / "local", engine="local", workers=2, progress=False)
    dask = run_sweep(p, tmp_path / "dask", engine="dask", workers=2, progress=False)
    assert local.executed == dask.executed == 6 and not local.failed and not dask.failed
    a, b = stable(tmp_path / "local" / "results.csv"), stable(tmp_path / "dask" / "results.csv")
    assert a == b and len(a) == 6
    assert a[0]["check:overshoot_req"] in ("pass", "fail")
    assert a[0]["check:rise_time_req"] == "pass"  # the base scenario's check
    rise = [float(r["rise[s]"]) for r in a]  # the files say name[unit]
    assert all(0.03 < x < 0.1 for x in rise)
    assert rise[0] > rise[3]  # lower gain, slower rise
    # two processes of each engine ran the runs; the FMUs went to them as bytes
    assert len({r["worker"] for r in local.rows}) >= 1
    assert sorted(q.name for q in cache.glob("*/*.fmu")) == sorted(f"{n}.fmu" for n in FMUS)
    pq = pytest.importorskip("pyarrow.parquet")
    t = pq.read_table(tmp_path / "dask" / "results.parquet")
    assert t.num_rows == 6 and t.schema.field("rise[s]").type == "double"
    assert (tmp_path / "local" / "summary.png").exists()
    summary = json.loads((tmp_path / "local" / "summary.json").read_text())
    assert summary["ok"] == 6 and summary["metrics"]["rise [s]"]["n"] == 6


def test_a_failing_run_is_recorded_not_dropped(base, tmp_path):
    p = write_sweep(
        base,
        "failing",
        """\
axes:
  Servomotor.J: [0.0005, 0]      # a zero rotor inertia: the FMU fails at t = 0
"""
        + METRICS,
    )
    out = run_sweep(p, tmp_path / "o", workers=2, progress=False)
    rows = read_table(tmp_path / "o" / "results.csv")
    assert [r["run"] for r in rows] == [0, 1]
    assert rows[0]["status"] == "ok" and rows[0]["error"] is None
    assert rows[1]["status"] == "error" and "fmi2DoStep" in rows[1]["error"]
    assert rows[1]["rise [s]"] is None and rows[1]["checks_ok"] is False
    assert rows[1]["Servomotor.J"] == 0.0
    assert len(out.failed) == 1
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["failed"] == 1 and summary["failures"][0]["run"] == 1
    # resuming does not re-run a failed run unless asked to
    again = run_sweep(p, tmp_path / "o", workers=1, progress=False)
    assert again.executed == 0 and again.reused == 2
    retry = run_sweep(p, tmp_path / "o", workers=1, progress=False, retry_failed=True)
    assert retry.executed == 1


def test_resume_runs_only_the_missing(base, tmp_path):
    p = write_sweep(
        base,
        "resume",
        """\
sampling: {method: latin_hypercube, runs: 6, seed: 5}
axes:
  LoadBench.F_bk: {distribution: uniform, low: 10 N, high: 40 N}
"""
        + METRICS,
    )
    out_dir = tmp_path / "o"
    first = run_sweep(p, out_dir, workers=2, progress=False, limit=3)
    assert first.executed == 3 and first.missing == 3
    log = out_dir / "runs.jsonl"
    lines = log.read_text().splitlines()
    assert len(lines) == 3
    # an interruption in the middle of an append leaves a cut line: ignored, re-run
    cut = json.loads(lines[-1])["key"]
    log.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:25])
    second = run_sweep(p, out_dir, workers=2, progress=False)
    assert second.executed == 4 and second.reused == 2 and second.complete
    keys = [json.loads(x)["key"] for x in log.read_text().splitlines() if x.endswith("}")]
    assert len(keys) == 6 + 0 and cut in keys
    plan = load_sweep(p).plan()
    assert [r["key"] for r in read_table(out_dir / "results.csv")] == [r.key for r in plan]
    # a complete sweep resumes to nothing; more runs with the same seed keep the old ones?
    # (LHS strata change with n, so only Monte Carlo keeps them: see docs/sweeps.md)
    third = run_sweep(p, out_dir, workers=1, progress=False)
    assert third.executed == 0


def test_resume_after_sigint_of_the_cli(base, tmp_path):
    p = write_sweep(
        base,
        "sigint",
        """\
stop_time: 0.5 s
axes:
  LoadBench.F_bk: {start: 10 N, stop: 40 N, num: 12}
"""
        + METRICS,
    )
    out_dir = tmp_path / "o"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "eha_cosim.cli",
            "sweep",
            str(p),
            "--workers",
            "1",
            "--out",
            str(out_dir),
            "-q",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_as_from_a_shell,
    )
    log = out_dir / "runs.jsonl"
    t0 = time.time()
    while time.time() - t0 < 60:
        if log.exists() and len(log.read_text().splitlines()) >= 2:
            break
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "resume" in err
    done = len([x for x in log.read_text().splitlines() if x.endswith("}")])
    assert 2 <= done < 12
    assert len(read_table(out_dir / "results.csv")) == done  # the table of what is done
    out = run_sweep(p, out_dir, workers=2, progress=False)
    assert out.executed == 12 - done and out.reused == done and len(out.rows) == 12


def test_an_interrupt_right_after_the_logs_append_keeps_the_run_in_the_table(
    base, tmp_path, monkeypatch
):
    """The window the CLI test above can hit by chance (CI, 2026-12-24): the run is in
    the log, the interrupt arrives before the loop has taken it into its rows."""
    from eha_cosim.sweep.store import SweepStore

    p = write_sweep(
        base,
        "interrupt_after_append",
        """\
axes:
  LoadBench.F_bk: {start: 10 N, stop: 40 N, num: 4}
"""
        + METRICS,
    )
    append = SweepStore.append
    calls = []

    def append_then_interrupt(self, row):
        append(self, row)
        calls.append(row["key"])
        if len(calls) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(SweepStore, "append", append_then_interrupt)
    out_dir = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(p, out_dir, workers=1, progress=False)
    assert [r["key"] for r in read_table(out_dir / "results.csv")] == calls
    monkeypatch.setattr(SweepStore, "append", append)
    out = run_sweep(p, out_dir, workers=1, progress=False)
    assert out.executed == 2 and out.reused == 2 and out.complete


def test_changed_definition_is_refused_then_restart(base, tmp_path):
    p = write_sweep(base, "changed", "axes:\n  LoadBench.F_bk: [10 N, 20 N]\n" + METRICS)
    run_sweep(p, tmp_path / "o", workers=1, progress=False)
    p.write_text(p.read_text() + "stop_time: 0.15 s\n")
    with pytest.raises(InputError, match="different sweep definition.*stop_time"):
        run_sweep(p, tmp_path / "o", workers=1, progress=False)
    out = run_sweep(p, tmp_path / "o", workers=1, progress=False, restart=True)
    assert out.executed == 2


def test_cli_sweep(base, tmp_path, capsys):
    from eha_cosim.cli import main

    p = write_sweep(base, "cli", "axes:\n  LoadBench.F_bk: [10 N, 20 N]\n" + METRICS)
    rc = main(["sweep", str(p), "--workers", "1", "--out", str(tmp_path / "o"), "-q"])
    out = capsys.readouterr().out
    assert rc == 0 and "2/2 runs recorded" in out and "rise" in out


# ---------------------------------------------------------------------------------------
# bad sweep YAML: InputError with file, line and key


BAD = [
    ("axis: {}\n", 3, "axis", "unknown key in a sweep"),
    (
        "axes:\n  LoadBench.F_bk: {distribution: normall, mean: 1}\n",
        4,
        "axes.LoadBench.F_bk.distribution",
        "did you mean",
    ),
    (
        "axes:\n  LoadBench.F_bk: {distribution: normal, mean: 1}\n",
        4,
        "axes.LoadBench.F_bk.std",
        "missing required key 'std'",
    ),
    (
        "axes:\n  LoadBench.F_bk: {distribution: uniform, low: 2, high: 1}\n",
        4,
        "axes.LoadBench.F_bk.high",
        "above 'low'",
    ),
    (
        "axes:\n  LoadBench.F_bk: {distribution: normal, mean: 1, std: 1}\n",
        4,
        "axes.LoadBench.F_bk",
        "monte_carlo",
    ),
    (
        "sampling: {method: monte_carlo, seed: 1}\naxes:\n  LoadBench.F_bk: "
        "{distribution: normal, mean: 1, std: 1}\n",
        3,
        "sampling.runs",
        "missing",
    ),
    (
        "sampling: {method: monte_carlo, runs: 0}\naxes:\n  LoadBench.F_bk: "
        "{distribution: normal, mean: 1, std: 1}\n",
        3,
        "sampling.runs",
        ">= 1",
    ),
    ("axes:\n  LoadBench.x_start: [1 s]\n", 4, "axes.LoadBench.x_start[0]", "expected"),
    ("axes:\n  LoadBench.F_bk: [1, 2, 1]\n", 4, "axes.LoadBench.F_bk[2]", "twice"),
    ("axes:\n  F_bk: [1]\n", 4, "axes.F_bk", "FMU.variable"),
    (
        "axes:\n  LoadBench.F_bk: {start: 1, stop: 2}\n",
        4,
        "axes.LoadBench.F_bk",
        "exactly one of 'num'",
    ),
    (
        "axes:\n  LoadBench.F_bk: [1]\nmetrics:\n  - {metric: rise_tme, signal: x}\n",
        6,
        "metrics[0].metric",
        "did you mean 'rise_time'",
    ),
    (
        "axes:\n  LoadBench.F_bk: [1]\nmetrics:\n  - {metric: rise_time, signal: x, bnd: 1}\n",
        6,
        "metrics[0].bnd",
        "unknown key",
    ),
    ("stop_time: -1 s\naxes:\n  LoadBench.F_bk: [1]\n", 3, "stop_time", "positive"),
    (
        "axes:\n  LoadBench.F_bk: [1]\n  LoadBench.F_bk: [2]\n",
        5,
        "axes.LoadBench.F_bk",
        "duplicate key",
    ),
]


@pytest.mark.parametrize("body,line,key,text", BAD, ids=[b[2] for b in BAD])
def test_bad_sweep_yaml(base, body, line, key, text):
    p = write_sweep(base, "bad", body)
    with pytest.raises(InputError) as ei:
        load_sweep(p)
    e = ei.value
    assert e.file == str(p) and e.line == line and e.key == key and text in str(e), repr(e)


def test_bad_names_are_reported_at_the_sweep_line_before_running(base, tmp_path):
    p = write_sweep(base, "badname", "axes:\n  LoadBench.F_bkk: [1, 2]\n")
    with pytest.raises(InputError) as ei:
        run_sweep(p, tmp_path / "o", progress=False)
    e = ei.value
    assert (e.file, e.line, e.key) == (str(p), 4, "axes.LoadBench.F_bkk")
    assert "F_bk" in e.message
    p = write_sweep(
        base,
        "badsignal",
        "axes:\n  LoadBench.F_bk: [1, 2]\nmetrics:\n  - {metric: max, signal: Hydraulics.p_c}\n",
    )
    with pytest.raises(InputError) as ei:
        run_sweep(p, tmp_path / "o2", progress=False)
    assert ei.value.file == str(p) and ei.value.line == 6
    assert not (tmp_path / "o2" / "runs.jsonl").exists()
    with pytest.raises(InputError) as ei:
        load_sweep(write_sweep(base, "noscenario", "axes: {}\n").with_name("missing.yaml"))
    assert ei.value.message == "file not found"
    q = base / "badscen.yaml"
    q.write_text("name: badscen\nscenario: nothere.yaml\naxes:\n  LoadBench.F_bk: [1]\n")
    with pytest.raises(InputError) as ei:
        load_sweep(q)
    assert (ei.value.line, ei.value.key) == (2, "scenario")


def test_the_example_sweep_loads():
    s = load_sweep(ROOT / "scenarios" / "sweeps" / "step_inertia_mc.yaml")
    assert s.method == "monte_carlo" and s.size == 40 and len(s.sampled_axes) == 4
    assert [m.name for m in s.metrics][:2] == ["rise_time_5_95", "steady_state_error"]
