"""The scenario runner end to end: run_scenario, eha_cosim.run, files, name validation,
incomplete runs, the CLI's run and check commands, the progress bar."""

import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

import eha_cosim
from eha_cosim.cli import main
from eha_cosim.errors import InputError
from eha_cosim.results import read_csv
from eha_cosim.runner import ProgressBar, parse_assignment, run_scenario

ROOT = Path(__file__).resolve().parent.parent
STEP_INERTIA = ROOT / "scenarios" / "step_inertia.yaml"

# a short closed-loop step of the actuator alone (fast: ~0.1 s)
SHORT_STEP = """\
name: {name}
system: closed_loop
parameters:
  LoadBench.x_start: -10 mm
inputs:
  Controller.x_ref: {{signal: step, time: 0.02 s, offset: -10 mm, height: 20 mm}}
{master}stop_time: 0.2 s
checks:
{checks}"""

RISE_OK = "  - {metric: rise_time, signal: x, max: 120 ms, source: Table 3}\n"
RISE_BAD = "  - {metric: rise_time, signal: x, max: 10 ms, source: made up}\n"
MISS_FAILS = (
    "  - {metric: rise_time, signal: x, name: fast, max: 10 ms, "
    'known_miss: "the model is slower"}\n'
)
# declared at a value the run is far worse than (the step's rise time is ~45 ms)
MISS_WORSE = (
    "  - {metric: rise_time, signal: x, name: worse, max: 10 ms, "
    'known_miss: {reason: "declared near the limit", value: 12 ms, margin: 1 ms}}\n'
)
MISS_BOUNDED = (
    "  - {metric: rise_time, signal: x, name: bounded, max: 10 ms, "
    'known_miss: {reason: "the model is slower", value: 50 ms, margin: 50 %}}\n'
)
MISS_PASSES = (
    '  - {metric: rise_time, signal: x, name: slow, max: 120 ms, known_miss: "thought to fail"}\n'
)


def write(tmp_path, name, checks=RISE_OK, master=""):
    p = tmp_path / f"{name}.yaml"
    p.write_text(SHORT_STEP.format(name=name, checks=checks, master=master))
    return p


# --- run_scenario end to end --------------------------------------------------------------


@pytest.fixture(scope="module")
def step_inertia_run(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("step_inertia")
    return run_scenario(STEP_INERTIA, out), out


def test_step_inertia_files_and_summary(step_inertia_run):
    outcome, out = step_inertia_run
    assert outcome.status == "ok" and outcome.complete
    assert outcome.out_dir == out
    for f in (
        "result.csv",
        "result.mat",
        "summary.json",
        "position.png",
        "speed.png",
        "pressures.png",
    ):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    assert not (out / "bode.png").exists()  # no chirp in this scenario
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] is True and s["status"] == "ok"
    assert s["scenario"] == "step_inertia"
    assert s["wall_time"] > 0 and s["settings"]["algorithm"] == "gauss-seidel"
    assert s["settings"]["step"] == pytest.approx(5e-4)  # the scenario's master block
    assert s["settings"]["step_multiples"] == {"Controller": 2}
    assert s["settings"]["algorithm_options"]["order"] == 2
    assert len(s["checks"]) == len(outcome.scenario.checks) >= 5
    for c in s["checks"]:
        assert {"name", "value", "limit", "passed", "status", "ok", "source"} <= set(c)
        assert isinstance(c["value"], float)
    assert s["metrics"]["rise_time_5_95 [s]"] == pytest.approx(0.06, rel=0.2)
    assert "summary.json" in s["files"] and "position.png" in s["files"]


def test_step_inertia_csv_reads_back(step_inertia_run):
    outcome, out = step_inertia_run
    r = read_csv(out / "result.csv", ["x_ref", "x", "w", "p_a", "p_b"])
    res = outcome.result
    assert np.allclose(r.time, res.time)
    assert np.allclose(r["x"], res["LoadBench.x_lvdt"], atol=1e-9)
    assert np.allclose(r["x_ref"], res["Controller.x_ref"], atol=1e-12)
    assert r.meta["header_units"]["x"] == "mm"
    # the inputs are in the result under the scenario's names, in SI
    assert res["Controller.x_ref"][0] == pytest.approx(-0.01)
    assert res["Controller.x_ref"][-1] == pytest.approx(0.01)


def test_python_api_and_overrides(fmu_dir, tmp_path):
    p = write(tmp_path, "api")
    out = eha_cosim.run(p, parameters={"Controller.Kp": "30000 rad/s/m"})
    assert out.complete and out.out_dir is None and not (tmp_path / "out").exists()
    assert out.summary["settings"]["parameters"]["Controller.Kp"] == 30000
    base = run_scenario(p, write_files=False)
    # a lower gain makes the step slower
    assert (
        out.summary["metrics"]["rise_time_10_90 [s]"]
        > base.summary["metrics"]["rise_time_10_90 [s]"]
    )


def test_monolithic_same_names(fmu_dir, tmp_path):
    p = write(tmp_path, "mono")
    co = run_scenario(p, write_files=False)
    mono = run_scenario(p, write_files=False, monolithic=True)
    assert mono.summary["settings"]["monolithic"] is True
    assert mono.summary["settings"]["step_multiples"] == {}
    for n in ("Controller.x_ref", "LoadBench.x_lvdt", "Hydraulics.p_a", "Servomotor.w"):
        assert n in mono.result.signals and n in co.result.signals
    x1, x2 = co.result["LoadBench.x_lvdt"], mono.result["LoadBench.x_lvdt"]
    assert np.sqrt(np.mean((x1 - x2) ** 2)) / 0.02 < 0.01


def test_parse_assignment():
    assert parse_assignment("LoadBench.J_load=0.32 kg.m2") == ("LoadBench.J_load", 0.32)
    assert parse_assignment("Controller.Kp = 45000") == ("Controller.Kp", 45000)
    assert parse_assignment("Servomotor.use_drive_delay=true") == (
        "Servomotor.use_drive_delay",
        True,
    )
    assert parse_assignment("LoadBench.x_start=-10 mm")[1] == pytest.approx(-0.01)
    with pytest.raises(InputError, match="expected FMU.var=VALUE"):
        parse_assignment("LoadBench.J_load")
    with pytest.raises(InputError, match="moment of inertia"):
        parse_assignment("LoadBench.J_load=3 m")


# --- bad names: InputError at the scenario's file, line and key ------------------------------

BAD = """\
name: bad
system: closed_loop
parameters:
  LoadBench.x_start: -10 mm
  {param}
inputs:
  {inp}
stop_time: 0.1 s
record: [{rec}]
checks:
  - {{metric: max, signal: {sig}, max: 1}}
"""

GOOD = dict(
    param="LoadBench.J_load: 0.32", inp="Controller.x_ref: 0", rec="LoadBench.v", sig="LoadBench.x"
)


@pytest.mark.parametrize(
    "field,value,line,key,words",
    [
        (
            "param",
            "LoadBench.J_laod: 0.32",
            5,
            "parameters.LoadBench.J_laod",
            "did you mean 'J_load'",
        ),
        (
            "param",
            "Loadbench.J_load: 0.32",
            5,
            "parameters.Loadbench.J_load",
            "unknown FMU 'Loadbench'",
        ),
        ("param", "LoadBench.x: 0.01", 5, "parameters.LoadBench.x", "causality 'output'"),
        (
            "inp",
            "Controller.x_meas: 0",
            7,
            "inputs.Controller.x_meas",
            "connected to LoadBench.x_lvdt",
        ),
        ("inp", "Controller.x_rf: 0", 7, "inputs.Controller.x_rf", "did you mean 'x_ref'"),
        ("rec", "LoadBench.vv", 9, "record.LoadBench.vv", "no variable 'vv'"),
        ("sig", "LoadBench.xx", 11, "checks: max-LoadBench.xx", "no such variable"),
    ],
)
def test_bad_names_name_file_line_key(fmu_dir, tmp_path, field, value, line, key, words):
    spec = dict(GOOD)
    spec[field] = value
    p = tmp_path / "bad.yaml"
    p.write_text(BAD.format(**spec))
    with pytest.raises(InputError) as ei:
        run_scenario(p, write_files=False)
    e = ei.value
    assert e.file == str(p) and e.line == line and e.key == key, repr(e)
    assert words in str(e)
    assert str(e).startswith(f"{p}:{line}: key '{key}': ")
    # the CLI prints it as one error line and exits 1
    assert not (tmp_path / "out").exists()


def test_bad_names_cli_one_error_line(fmu_dir, tmp_path, capsys):
    spec = dict(GOOD, param="LoadBench.J_laod: 0.32")
    p = tmp_path / "bad.yaml"
    p.write_text(BAD.format(**spec))
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "-q"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {p}:5: key 'parameters.LoadBench.J_laod'")
    assert (
        main(
            [
                "run",
                str(write(tmp_path, "ok")),
                "--set",
                "LoadBench.nope=1",
                "-q",
                "--out",
                str(tmp_path / "o2"),
            ]
        )
        == 1
    )
    assert "LoadBench.nope" in capsys.readouterr().err


def test_missing_fmu_says_how_to_build(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(
        SHORT_STEP.format(name="s", checks=RISE_OK, master="").replace(
            "system: closed_loop\n", "system: closed_loop\nfmus: {Hydraulics: H.fmu}\n"
        )
    )
    with pytest.raises(InputError, match="FMU file not found"):
        run_scenario(p, write_files=False)


# --- incomplete runs ----------------------------------------------------------------------

JACOBI_HUGE = "master: {algorithm: jacobi, step: 1 ms, step_multiples: {Controller: 1}}\n"


def test_incomplete_run_writes_what_it_has(fmu_dir, tmp_path, capsys):
    p = write(tmp_path, "diverges", master=JACOBI_HUGE)
    out_dir = tmp_path / "o"
    out = run_scenario(p, out_dir)
    assert out.status == "diverged" and not out.complete and not out.ok
    assert 0.02 < out.result.time[-1] < 0.2  # data up to the divergence
    assert all(c["status"] == "incomplete" and not c["ok"] for c in out.checks)
    s = json.loads((out_dir / "summary.json").read_text())
    assert s["complete"] is False and s["status"] == "diverged"
    assert "diverged at t =" in s["message"] and s["failure"]["fmu"]
    assert s["checks"][0]["status"] == "incomplete"
    text = (out_dir / "result.csv").read_text()
    assert text.startswith("time[s],") and "#" not in text  # summary.json says incomplete
    r = read_csv(out_dir / "result.csv")
    assert r.time[-1] == pytest.approx(out.result.time[-1])
    # the CLI: exit 1, says so
    capsys.readouterr()
    assert main(["run", str(p), "--out", str(tmp_path / "cli"), "-q", "--no-plots"]) == 1
    o = capsys.readouterr().out
    assert "INCOMPLETE" in o and "diverged at t =" in o
    assert json.loads((tmp_path / "cli" / "summary.json").read_text())["complete"] is False


def test_rerun_replaces_stale_files(fmu_dir, tmp_path):
    out_dir = tmp_path / "o"
    p = write(tmp_path, "diverges", master=JACOBI_HUGE)
    run_scenario(p, out_dir, plots=False)  # the folder is this run's now
    (out_dir / "bode.png").write_bytes(b"stale")
    (out_dir / "summary.json").write_text('{"complete": true}')
    run_scenario(p, out_dir, plots=False)
    assert not (out_dir / "bode.png").exists()
    assert json.loads((out_dir / "summary.json").read_text())["complete"] is False


# --- the CLI ------------------------------------------------------------------------------


def test_cli_run_default_out_dir_and_table(fmu_dir, tmp_path, monkeypatch, capsys):
    # a project of its own (the build script marks it; its fmus/ are the built ones), its
    # scenario run from another directory: the files go to <project>/out/<name>/cosim/
    proj = tmp_path / "proj"
    (proj / "modelica").mkdir(parents=True)
    (proj / "modelica" / "build_fmus.mos").write_text("// marks the project\n")
    (proj / "fmus").symlink_to(fmu_dir)
    (proj / "scenarios").mkdir()
    p = write(proj / "scenarios", "short", checks=RISE_OK + RISE_BAD)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(p), "-q", "--no-plots"]) == 0  # failed checks: exit 0
    o = capsys.readouterr().out
    assert (proj / "out" / "short" / "cosim" / "summary.json").is_file()
    assert not any(elsewhere.iterdir())
    assert re.search(r"rise_time-x\s+\d+\.\d ms\s+<= 120 ms\s+pass\s+Table 3", o), o
    assert re.search(r"rise_time-x_2\s+\d+\.\d ms\s+<= 10 ms\s+FAIL", o), o
    assert "1/2 checks acceptable" in o


def test_cli_check_exit_codes(fmu_dir, tmp_path, capsys):
    d = tmp_path / "sc"
    d.mkdir()
    write(d, "a_pass", RISE_OK)
    write(d, "b_known_miss", RISE_OK + MISS_FAILS)
    assert main(["check", str(d), "-q"]) == 0  # a failing known_miss is fine
    o = capsys.readouterr().out
    assert "b_known_miss::fast" in o and "known miss" in o and "all checks acceptable" in o
    bad = tmp_path / "bad"
    bad.mkdir()
    write(bad, "c_fail", RISE_OK + RISE_BAD)
    assert main(["check", str(bad / "c_fail.yaml"), "-q"]) == 1
    assert "FAIL" in capsys.readouterr().out
    write(bad, "d_unexpected", MISS_PASSES)
    assert main(["check", str(bad / "d_unexpected.yaml"), "-q"]) == 1  # strict xfail
    assert "UNEXPECTED PASS" in capsys.readouterr().out
    write(bad, "e_diverges", RISE_OK, master=JACOBI_HUGE)
    assert main(["check", str(bad / "e_diverges.yaml"), "-q"]) == 1
    assert "INCOMPLETE" in capsys.readouterr().out
    assert main(["check", str(d), str(bad), "-q"]) == 1
    capsys.readouterr()
    assert main(["check", str(tmp_path / "nowhere"), "-q"]) == 1
    assert "error:" in capsys.readouterr().err
    (bad / "f_broken.yaml").write_text("name: x\nsystem: closed_loop\nstop_time: -1 s\n")
    assert main(["check", str(bad / "f_broken.yaml"), str(d / "a_pass.yaml"), "-q"]) == 1
    cap = capsys.readouterr()
    assert "f_broken.yaml:3" in cap.err and "a_pass" in cap.out  # reports it, goes on


def test_check_jobs_starts_the_longest_first_and_reports_in_file_order(
    fmu_dir, tmp_path, capsys, monkeypatch
):
    from concurrent.futures import ProcessPoolExecutor

    from eha_cosim.runner.collect import estimated_cost
    from eha_cosim.runner.core import DEFAULT_STEP

    d = tmp_path / "sc"
    d.mkdir()
    a = write(d, "a_short", RISE_OK, master="master: {step: 0.1 ms}\n")
    b = write(d, "b_default_step", RISE_OK)
    c = write(d, "c_fine", RISE_OK + MISS_FAILS, master="master: {step: 0.05 ms}\n")
    # macro steps: (stop_time - start_time) / step, the master's default step if none
    assert estimated_cost(a) == pytest.approx(2000)
    assert estimated_cost(b) == pytest.approx(0.2 / DEFAULT_STEP)
    assert estimated_cost(c) == pytest.approx(4000)
    (d / "d_broken.yaml").write_text("name: [unclosed\n")
    assert estimated_cost(d / "d_broken.yaml") == 0.0  # the loader reports it when it runs
    (d / "d_broken.yaml").unlink()
    assert main(["check", str(d), "-q"]) == 0
    serial = capsys.readouterr().out
    started = []
    submit = ProcessPoolExecutor.submit

    def recording(self, fn, *args, **kw):
        started.append(Path(args[0]).stem)
        return submit(self, fn, *args, **kw)

    monkeypatch.setattr(ProcessPoolExecutor, "submit", recording)
    assert main(["check", str(d), "-q", "--jobs", "2"]) == 0
    parallel = capsys.readouterr().out
    assert started == ["c_fine", "a_short", "b_default_step"]  # the most macro steps first

    def order(text):
        return re.findall(r"^(\w+) \(", text, flags=re.M)

    assert order(serial) == order(parallel) == ["a_short", "b_default_step", "c_fine"]
    assert "(2 jobs)" in parallel and "c_fine::fast" in parallel
    # each scenario's line names the whole run and the master's stepping
    line = r"^c_fine \(.*\): ok, whole run \d+\.\d s wall, master stepping \d+\.\d s$"
    assert re.search(line, serial, flags=re.M), serial


# --- progress bar ------------------------------------------------------------------------


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_progress_bar_tty_and_log():
    clock, s = Clock(), io.StringIO()
    bar = ProgressBar("x", s, tty=True, clock=clock)
    bar.start()
    bar(0.1, 1.0)  # before the delay: silent
    assert s.getvalue() == ""
    clock.t = 1.5
    bar(0.5, 1.0)
    v = s.getvalue()
    assert v.startswith("\rx [") and "50.0 %" in v and "ETA 1.5 s" in v
    bar.close()
    assert s.getvalue().endswith("\r")
    # short runs stay silent; a non-terminal gets plain lines
    clock, s = Clock(), io.StringIO()
    bar = ProgressBar("", s, tty=False, clock=clock)
    bar.start()
    clock.t = 1.1
    bar(0.9, 1.0)  # expected total 1.2 s < 2 s: silent
    assert s.getvalue() == ""
    clock2, s2 = Clock(), io.StringIO()
    bar2 = ProgressBar("y", s2, tty=False, clock=clock2)
    bar2.start()
    clock2.t = 3.0
    bar2(0.25, 1.0)
    assert s2.getvalue() == "y: 25 % (3.0 s elapsed, ETA 9.0 s)\n"
    assert "\r" not in s2.getvalue()


# --- the pytest items ---------------------------------------------------------------------

pytest_plugins = ["pytester"]


def test_pytest_items_per_check(fmu_dir, tmp_path, pytester, monkeypatch):
    # pytester runs in its own directory, outside the project: name the project's FMUs
    monkeypatch.setenv("EHA_COSIM_PROJECT", str(ROOT))
    d = tmp_path / "sc"
    d.mkdir()
    write(d, "a_pass", RISE_OK + MISS_FAILS)
    write(d, "b_strict", MISS_PASSES)
    write(d, "c_diverges", RISE_OK + MISS_FAILS, master=JACOBI_HUGE)
    pytester.makepyfile(
        test_sc=f"""
        from eha_cosim.runner.collect import ScenarioChecks
        pytest_plugins = ["eha_cosim.runner.pytest_plugin"]
        checks = ScenarioChecks({str(d)!r}, build=False)
    """
    )
    r = pytester.runpytest_inprocess("-v", "-p", "no:cacheprovider")
    out = r.stdout.str()
    assert "test_sc.py::a_pass::rise_time-x PASSED" in out
    assert "test_sc.py::a_pass::fast XFAIL" in out
    assert "test_sc.py::b_strict::slow FAILED" in out  # strict: a known miss that passes
    assert "test_sc.py::c_diverges::rise_time-x FAILED" in out
    assert "test_sc.py::c_diverges::fast FAILED" in out  # an incomplete run is no xfail
    assert "diverged" in out
    r.assert_outcomes(passed=1, xfailed=1, failed=3)
    # one scenario by node id
    r = pytester.runpytest_inprocess("test_sc.py::a_pass", "-p", "no:cacheprovider")
    r.assert_outcomes(passed=1, xfailed=1)
    # a known miss worse than its declared value and margin fails (no xfail); one within
    # its bound is an xfail; eha-cosim check agrees
    write(d, "e_bounds", MISS_BOUNDED + MISS_WORSE)
    r = pytester.runpytest_inprocess("test_sc.py::e_bounds", "-v", "-p", "no:cacheprovider")
    out = r.stdout.str()
    assert "e_bounds::bounded XFAIL" in out and "e_bounds::worse FAILED" in out
    assert "known miss worse than declared" in out
    r.assert_outcomes(xfailed=1, failed=1)
    assert main(["check", str(d / "e_bounds.yaml"), "-q"]) != 0
    # a broken scenario is a collection error naming file and line
    (d / "d_broken.yaml").write_text("name: d\nsystem: closed_loop\nstop_time: -1 s\n")
    r = pytester.runpytest_inprocess("-p", "no:cacheprovider")
    assert "d_broken.yaml:3" in r.stdout.str()
    assert r.ret != 0
