"""Runtime faults through ``eha-cosim run`` (subprocesses, as a user runs it).

* an FMU that returns fmi2Error or fmi2Discard mid-run, or whose output turns NaN: the
  run stops cleanly, names the FMU, the variable (for a value) and the time, writes the
  results up to that point with ``"complete": false`` in summary.json (and an INCOMPLETE
  line in result.csv), and exits 1;
* a coupling that diverges (Jacobi at too large a step) is reported the same way;
* a run interrupted by SIGINT or SIGTERM leaves no file that looks complete: no
  summary.json, no result files of a previous run, no temporary files.

The faulty FMUs are a Controller with the real one's interface compiled from C by
tests/cfmu.py and given to the scenario through its ``fmus:`` mapping.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cfmu import build_fmu

from eha_cosim.results import read_csv

U_CMD = "fmin(u_max, fmax(-u_max, Kp*(x_ref - x_meas)/w_max*u_max))"
CONTROLLER = dict(
    inputs={"x_ref": (0.0, "m"), "x_meas": (0.0, "m")},
    params={
        "Kp": (45000.0, "rad/(s.m)"),
        "w_max": (314.1592653589793, "rad/s"),
        "u_max": (10.0, "V"),
        "Ts": (0.001, "s"),
        "nan_time": (1e300, "s"),
    },
)

T_FAULT = 0.0305  # the fault strikes in the Controller's step [0.030, 0.031)
STOP = 0.1


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    d = tmp_path_factory.mktemp("faulty_fmus")
    build_fmu(d / "ctl_error.fmu", "Controller", outputs={"u_cmd": (U_CMD, "V")}, **CONTROLLER)
    build_fmu(
        d / "ctl_discard.fmu",
        "Controller",
        outputs={"u_cmd": (U_CMD, "V")},
        err_status=2,
        **CONTROLLER,
    )
    build_fmu(
        d / "ctl_nan.fmu",
        "Controller",
        outputs={"u_cmd": (f"(time >= nan_time ? NAN : {U_CMD})", "V")},
        **CONTROLLER,
    )
    return d


def _scenario(
    path: Path,
    name: str,
    *,
    fmu: Path | None = None,
    params: str = "",
    master: str = "{algorithm: gauss-seidel, step: 1e-4 s}",
    stop=STOP,
) -> Path:
    lines = [f"name: {name}", "system: closed_loop"]
    if fmu:
        lines.append(f"fmus: {{Controller: {fmu}}}")
    lines += [
        f"parameters: {{LoadBench.x_start: -10 mm{params}}}",
        "inputs:",
        "  Controller.x_ref: {signal: step, time: 0.01 s, offset: -10 mm, height: 20 mm}",
        f"master: {master}",
        f"stop_time: {stop} s",
        "checks:",
        "  - {metric: rise_time, signal: x, max: 120 ms}",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def _cli(*args, **kw):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "eha_cosim.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        **kw,
    )


def _check_incomplete(out: Path, proc, *, status, fmu, variable, t_fault, words=()):
    text = proc.stdout + proc.stderr
    assert proc.returncode == 1, text
    assert "Traceback" not in text
    assert "INCOMPLETE" in proc.stdout
    assert f"'{fmu}'" in text or f"{fmu}." in text, text
    if variable:
        assert f"{fmu}.{variable}" in text, text
    for w in words:
        assert w in text, (w, text)
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] is False and s["status"] == status and not s["checks_ok"]
    f = s["failure"]
    assert f["fmu"] == fmu and f["variable"] == variable
    assert f["time"] == pytest.approx(t_fault, abs=1.5e-3)
    assert all(c["status"] == "incomplete" for c in s["checks"])
    assert s["t_end"] < s["stop_time"]
    # the results up to the fault in a plain table (summary.json alone says incomplete)
    head = (out / "result.csv").read_text().splitlines()[:3]
    assert head[0].startswith("time[s],") and not any(ln.startswith("#") for ln in head), head
    r = read_csv(out / "result.csv")
    assert r.time[-1] == pytest.approx(s["t_end"], abs=1e-9)
    assert r.time[-1] < STOP and r.time.size > 10
    for name in r.signals:
        assert np.all(np.isfinite(r[name])), name
    assert (out / "result.mat").exists()
    assert not list(out.glob(".*.tmp"))
    return s


def _as_from_a_shell():
    """The CLI as a shell starts it: SIGINT and SIGTERM delivered and not ignored. The
    pytest process may hand its children an ignored or blocked SIGINT (seen in the whole
    suite after the diagnose tests; not root-caused), which survives exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


@pytest.mark.parametrize("kind,label", [("error", "error"), ("discard", "discard")])
def test_fmu_error_or_discard_mid_run(kind, label, faulty, tmp_path, fmu_dir):
    sc = _scenario(
        tmp_path / f"{kind}.yaml",
        f"fault_{kind}",
        fmu=faulty / f"ctl_{kind}.fmu",
        params=f", Controller.err_time: {T_FAULT} s",
    )
    out = tmp_path / "out"
    proc = _cli("run", sc, "--out", out, "-q", "--no-plots")
    s = _check_incomplete(
        out,
        proc,
        status="error",
        fmu="Controller",
        variable=None,
        t_fault=0.030,
        words=[f"fmi2DoStep returned {label}", "t = 0.03 s", "err_time reached"],
    )
    assert s["failure"]["function"] == "fmi2DoStep"
    assert "err_time reached" in " ".join(s["failure"]["log"])  # the FMU's own message


def test_nan_output_mid_run(faulty, tmp_path, fmu_dir):
    """A NaN output is caught where it appears (the FMU it would feed refuses it): the
    source variable is named, not only the FMU that refused it."""
    sc = _scenario(
        tmp_path / "nan.yaml",
        "fault_nan",
        fmu=faulty / "ctl_nan.fmu",
        params=f", Controller.nan_time: {T_FAULT} s",
    )
    out = tmp_path / "out"
    proc = _cli("run", sc, "--out", out, "-q", "--no-plots")
    s = _check_incomplete(
        out,
        proc,
        status="diverged",
        fmu="Controller",
        variable="u_cmd",
        t_fault=0.031,
        words=["not finite", "t = 0.031 s"],
    )
    assert s["failure"]["value"] == "nan"


def test_jacobi_divergence(tmp_path, fmu_dir):
    """Jacobi at 0.5 ms on the stiff oil column diverges; the run says where and stops."""
    sc = _scenario(
        tmp_path / "jacobi.yaml", "jacobi_too_large", master="{algorithm: jacobi, step: 5e-4 s}"
    )
    out = tmp_path / "out"
    proc = _cli("run", sc, "--out", out, "-q", "--no-plots")
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged", proc.stdout
    f = s["failure"]
    _check_incomplete(
        out,
        proc,
        status="diverged",
        fmu=f["fmu"],
        variable=f["variable"],
        t_fault=f["time"],
        words=["diverged at t = "],
    )
    assert f["time"] < 0.05


def test_check_command_fails_on_a_fault(faulty, tmp_path, fmu_dir):
    sc = _scenario(
        tmp_path / "error.yaml",
        "fault_error",
        fmu=faulty / "ctl_error.fmu",
        params=f", Controller.err_time: {T_FAULT} s",
    )
    proc = _cli("check", "-q", sc)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "INCOMPLETE" in proc.stdout and "fmi2DoStep returned error" in proc.stdout


# ---------------------------------------------------------------------------------------
# interruption


def _looks_complete(out: Path) -> list[str]:
    """Files in ``out`` that could pass for a (complete) result."""
    found = []
    s = out / "summary.json"
    if s.exists():
        found.append("summary.json")
    for name in ("result.csv", "result.mat", "position.png", "speed.png", "pressures.png"):
        if (out / name).exists():
            found.append(name)
    found += [p.name for p in out.glob("*.tmp")] + [p.name for p in out.glob(".*.tmp")]
    return found


@pytest.mark.parametrize("plots", [False, True], ids=["no-plots", "plots"])
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_run_leaves_nothing_that_looks_complete(sig, code, plots, tmp_path, fmu_dir):
    """With plots, a child that draws them has been forked before the master steps
    (where a core is free): it must leave with the run, drawing nothing."""
    out = tmp_path / "out"
    # a previous, complete run in the same directory
    short = _scenario(tmp_path / "short.yaml", "long_run", stop=0.02)
    first = _cli("run", short, "--out", out, "-q", "--no-plots")
    assert first.returncode == 0, first.stderr
    assert json.loads((out / "summary.json").read_text())["complete"] is True
    # the same scenario, long; interrupted while it simulates
    long = _scenario(tmp_path / "long.yaml", "long_run", stop=30)
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [sys.executable, "-m", "eha_cosim.cli", "run", str(long), "--out", str(out)]
        + ([] if plots else ["--no-plots"]),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=_as_from_a_shell,
    )
    try:
        deadline = time.monotonic() + 60
        # wait until the run has started (the previous summary.json is removed first)
        while (out / "summary.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        assert proc.poll() is None, "the long run ended before it could be interrupted"
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == code, (proc.returncode, stderr)
    assert "Traceback" not in stderr
    assert ("interrupted" if sig == signal.SIGINT else "terminated") in stderr
    assert _looks_complete(out) == [], _looks_complete(out)
    assert not list(out.glob("*.png"))


def test_interrupt_while_writing_files(tmp_path, monkeypatch, fmu_dir):
    """Ctrl-C between result.csv and summary.json: no summary.json vouches for the set,
    and no temporary file is left behind."""
    import eha_cosim.results.files as files
    from eha_cosim.runner import run_scenario

    sc = _scenario(tmp_path / "s.yaml", "write_interrupted", stop=0.02)
    out = tmp_path / "out"
    run_scenario(sc, out, plots=False)
    assert (out / "summary.json").exists()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(files, "write_summary", boom)
    with pytest.raises(KeyboardInterrupt):
        run_scenario(sc, out, plots=False)
    assert not (out / "summary.json").exists()
    assert not list(out.glob(".*.tmp"))


def test_nan_in_a_recorded_output_keeps_result_csv_readable(tmp_path, fmu_dir):
    """An output that turns NaN and feeds nothing (only recorded): the run is 'diverged'
    at that time, and result.csv holds the finite rows before it (it reads back)."""
    ctl = tmp_path / "ctl_diag.fmu"
    build_fmu(
        ctl,
        "Controller",
        outputs={"u_cmd": (U_CMD, "V"), "diag": ("(time >= nan_time ? NAN : x_meas)", "m")},
        **CONTROLLER,
    )
    sc = _scenario(
        tmp_path / "diag.yaml", "fault_diag", fmu=ctl, params=f", Controller.nan_time: {T_FAULT} s"
    )
    sc.write_text(sc.read_text() + "record: [Controller.diag]\n")
    out = tmp_path / "out"
    proc = _cli("run", sc, "--out", out, "-q", "--no-plots")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "Controller.diag" in proc.stdout and "not finite" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and s["failure"]["variable"] == "diag"
    r = read_csv(out / "result.csv")  # no NaN row: it reads back
    assert r.time[-1] < s["failure"]["time"] <= r.time[-1] + 2e-3
