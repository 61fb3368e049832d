"""The user path (issue 14): commands never clobber each other's results nor change the
repository, every file follows the umask, projects resolve from the input file."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from eha_cosim.atomic import atomic_write_text, current_umask, temporary_sibling
from eha_cosim.cli import main
from eha_cosim.paths import OWNER_FILE, claim_output_dir, find_project, output_owner

ROOT = Path(__file__).resolve().parent.parent

SHORT = """\
name: short
system: closed_loop
parameters:
  LoadBench.x_start: -10 mm
inputs:
  Controller.x_ref: {signal: step, time: 0.02 s, offset: -10 mm, height: 20 mm}
stop_time: 0.1 s
checks:
  - {metric: rise_time, signal: x, max: 10 ms, source: made up to fail}
"""


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def _project(tmp_path: Path, fmu_dir: Path) -> Path:
    """A project of its own: the build script marks it, its fmus/ are the built ones."""
    proj = tmp_path / "proj"
    (proj / "modelica").mkdir(parents=True)
    (proj / "modelica" / "build_fmus.mos").write_text("// marks the project\n")
    (proj / "fmus").symlink_to(fmu_dir)
    (proj / "scenarios").mkdir()
    (proj / "scenarios" / "short.yaml").write_text(SHORT)
    return proj


# --- umask ----------------------------------------------------------------------------------


def test_atomic_files_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        assert current_umask() == 0o027
        atomic_write_text(tmp_path / "a.txt", "x")
        assert _mode(tmp_path / "a.txt") == 0o640
        os.umask(0o022)
        atomic_write_text(tmp_path / "a.txt", "y")  # a rewrite too
        assert _mode(tmp_path / "a.txt") == 0o644
        with temporary_sibling(tmp_path / "b.zip", suffix=".part") as tmp:
            assert _mode(Path(tmp)) == 0o644
            Path(tmp).write_bytes(b"zip")
        assert _mode(tmp_path / "b.zip") == 0o644
        assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.zip"]
    finally:
        os.umask(old)


def test_fmu_writer_uses_the_shared_helper():
    # fmubuild/fmu.py may import only errors/version/atomic (tests/test_layering.py): the
    # .fmu is packed on a temporary_sibling, so it gets the umask like every other file
    src = (ROOT / "eha_cosim" / "fmubuild" / "fmu.py").read_text()
    assert "temporary_sibling(out_path" in src and "mkstemp" not in src


def test_run_files_are_0644_under_umask_022(fmu_dir, tmp_path, umask022):
    proj = _project(tmp_path, fmu_dir)
    assert main(["run", str(proj / "scenarios" / "short.yaml"), "-q"]) == 0
    out = proj / "out" / "short" / "cosim"
    files = [p for p in out.iterdir() if p.is_file()]
    assert {"result.csv", "result.mat", "summary.json", "position.png"} <= {p.name for p in files}
    assert {p.name: oct(_mode(p)) for p in files} == {p.name: oct(0o644) for p in files}


# --- output folders ---------------------------------------------------------------------------


def test_claim_output_dir(tmp_path):
    d = tmp_path / "o"
    assert claim_output_dir(d, "run a cosim") == d and output_owner(d) == "run a cosim"
    (d / "result.csv").write_text("x")
    claim_output_dir(d, "run a cosim")  # a rerun: its own folder
    with pytest.raises(FileExistsError, match="holds the results of 'run a cosim'"):
        claim_output_dir(d, "sweep s")
    assert (d / "result.csv").read_text() == "x"  # nothing touched
    claim_output_dir(d, "sweep s", overwrite=True)
    assert output_owner(d) == "sweep s"
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("the user's")
    with pytest.raises(FileExistsError, match="not empty and was not written"):
        claim_output_dir(mine, "run a cosim")
    (tmp_path / "f").write_text("")
    with pytest.raises(NotADirectoryError):
        claim_output_dir(tmp_path / "f", "run a cosim")
    assert not (mine / OWNER_FILE).exists()


def test_modes_have_their_own_folders_and_never_clobber(fmu_dir, tmp_path, monkeypatch, capsys):
    proj = _project(tmp_path, fmu_dir)
    sc = str(proj / "scenarios" / "short.yaml")
    monkeypatch.chdir(tmp_path)
    assert main(["run", sc, "-q", "--no-plots"]) == 0
    assert main(["run", sc, "-q", "--no-plots", "--monolithic"]) == 0
    assert main(["export-ssp", sc, str(tmp_path / "short.ssp")]) == 0
    capsys.readouterr()
    assert main(["run", str(tmp_path / "short.ssp"), "-q", "--no-plots"]) == 0
    capsys.readouterr()
    # the .ssp lies outside the project: its project is that of the current directory
    # (tmp_path, no build script: tmp_path itself)
    assert (tmp_path / "out" / "short" / "ssp" / "summary.json").is_file()
    for mode in ("cosim", "monolithic"):
        d = proj / "out" / "short" / mode
        assert (d / "summary.json").is_file() and output_owner(d) == f"run short {mode}"
    # a rerun replaces its own folder; another command into it needs --overwrite
    assert main(["run", sc, "-q", "--no-plots"]) == 0
    cosim = proj / "out" / "short" / "cosim"
    before = (cosim / "summary.json").read_bytes()
    assert main(["run", sc, "-q", "--no-plots", "--monolithic", "--out", str(cosim)]) == 1
    err = capsys.readouterr().err
    assert "holds the results of 'run short cosim'" in err and "--overwrite" in err
    assert (cosim / "summary.json").read_bytes() == before
    assert (
        main(["run", sc, "-q", "--no-plots", "--monolithic", "--out", str(cosim), "--overwrite"])
        == 0
    )
    assert output_owner(cosim) == "run short monolithic"


def test_strict_exit_code_and_timing_line(fmu_dir, tmp_path, capsys):
    proj = _project(tmp_path, fmu_dir)
    sc = str(proj / "scenarios" / "short.yaml")
    assert main(["run", sc, "-q", "--no-plots"]) == 0  # a failed check alone: 0
    o = capsys.readouterr().out
    assert "whole run" in o and "s wall; master stepping" in o and "x real time" in o
    assert main(["run", sc, "-q", "--no-plots", "--strict"]) == 1
    assert "--strict: 1 check(s) not acceptable" in capsys.readouterr().err


def test_python_api_writes_nothing_unless_asked(fmu_dir, tmp_path, monkeypatch):
    import inspect

    import eha_cosim

    proj = _project(tmp_path, fmu_dir)
    monkeypatch.chdir(proj)
    sig = inspect.signature(eha_cosim.run)
    assert all(p.kind is p.KEYWORD_ONLY for n, p in sig.parameters.items() if n != "scenario")
    assert sig.parameters["out_dir"].default is None
    out = eha_cosim.run("scenarios/short.yaml", plots=False)
    assert out.complete and out.out_dir is None and out.result.time.size > 10
    assert not (proj / "out").exists()
    out = eha_cosim.run("scenarios/short.yaml", out_dir=tmp_path / "mine", plots=False)
    assert (tmp_path / "mine" / "result.csv").is_file() and out.out_dir == tmp_path / "mine"


def test_project_resolves_from_the_input_file_not_the_package(fmu_dir, tmp_path, monkeypatch):
    proj = _project(tmp_path, fmu_dir)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHA_COSIM_PROJECT", raising=False)
    assert find_project(proj / "scenarios" / "short.yaml").root == proj.resolve()
    assert find_project(None).root == tmp_path.resolve()  # no marker above: cwd
    assert find_project(tmp_path / "x.yaml").root == tmp_path.resolve()
    # the CLI leaves no project fixed after a command
    from eha_cosim import paths

    assert main(["run", str(proj / "scenarios" / "short.yaml"), "-q", "--no-plots"]) == 0
    assert paths.explicit_project() is None


def test_diagnose_api_reads_the_scenarios_project_from_anywhere(fmu_dir, tmp_path, monkeypatch):
    """The Python API, like the CLI, takes the uncertain-parameter table, FMUs and
    catalogue of the scenario's project, not of the current directory (the table was
    read from the cwd's sources: run from another checkout, another set was fitted)."""
    from eha_cosim import paths
    from eha_cosim.diagnose import workflow

    proj = _project(tmp_path, fmu_dir)
    other = tmp_path / "other"
    (other / "modelica").mkdir(parents=True)
    (other / "modelica" / "build_fmus.mos").write_text("")
    monkeypatch.chdir(other)
    monkeypatch.delenv("EHA_COSIM_PROJECT", raising=False)
    seen = []
    monkeypatch.setattr(workflow, "_diagnose", lambda *a: seen.append(paths.current_project().root))
    workflow.diagnose(proj / "scenarios" / "short.yaml", ["m.csv"])
    assert seen == [proj.resolve()]
    assert paths.explicit_project() is None  # restored
    with paths.project_of(proj / "scenarios" / "short.yaml", root=other):
        assert paths.current_project().root == other.resolve()  # --project wins
        workflow.diagnose(proj / "scenarios" / "short.yaml", ["m.csv"])
    assert seen[-1] == other.resolve()


# --- a fresh copy used from another directory -------------------------------------------------


def _tracked(root: Path) -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, check=True)
    return [p for p in out.stdout.decode().split("\0") if p]


def _hashes(root: Path, names) -> dict[str, str]:
    return {
        n: hashlib.sha256((root / n).read_bytes()).hexdigest()
        for n in names
        if (root / n).is_file()
    }


@pytest.mark.slow
def test_fresh_copy_used_from_elsewhere_keeps_tracked_files(fmu_dir, tmp_path, umask022):
    """A copy of the tracked files (and the built FMUs), the package from this checkout,
    commands run from a third directory: neither the copy's nor this checkout's tracked
    files change after run, report validation and diagnose, and every file written is
    0644."""
    names = _tracked(ROOT)
    copy = tmp_path / "copy"
    for n in names:
        (copy / n).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / n, copy / n)
    for f in fmu_dir.glob("*.fmu"):
        shutil.copy2(f, copy / "fmus" / f.name)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    measured = tmp_path / "measured.csv"
    before_copy, before_here = _hashes(copy, names), _hashes(ROOT, names)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("EHA_COSIM_PROJECT", None)
    sc = copy / "scenarios"

    def cli(*argv):
        p = subprocess.run(
            [sys.executable, "-m", "eha_cosim.cli", *map(str, argv)],
            cwd=elsewhere,
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert p.returncode == 0, (argv, p.stdout[-2000:], p.stderr[-2000:])
        return p.stdout

    cli("run", sc / "step_inertia.yaml", "-q")
    cli("--project", copy, "report", "validation")  # no input file: --project names it
    cli("synth", "--scenario", sc / "diagnose" / "load110_short.yaml", "--out", measured)
    cli(
        "diagnose",
        "--scenario",
        sc / "diagnose" / "load110_short.yaml",
        "--measured",
        measured,
        "--candidates",
        "cylinder_leakage",
        "--quick",
        "--jobs",
        "1",
    )
    assert _hashes(copy, names) == before_copy
    assert _hashes(ROOT, names) == before_here
    assert not any(elsewhere.iterdir())
    out = copy / "out"
    assert (out / "step_inertia" / "cosim" / "summary.json").is_file()
    assert (out / "report" / "validation" / "validation.md").is_file()
    assert (out / "diagnose" / "diag_load110_short" / "report.md").is_file()  # name: in the YAML
    written = [p for p in out.rglob("*") if p.is_file()]
    private = [str(p.relative_to(copy)) for p in written if _mode(p) != 0o644]
    assert not private


# --- the command line -------------------------------------------------------------------------


def test_every_option_has_help_and_the_top_level_lists_the_commands(capsys):
    import argparse

    from eha_cosim.cli import make_parser
    from eha_cosim.version import __version__

    parser = make_parser()
    missing = []

    def walk(p, where):
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    walk(sub, f"{where} {name}")
            elif not a.help or a.help == argparse.SUPPRESS:
                missing.append(f"{where}: {a.option_strings or a.dest}")

    walk(parser, "eha-cosim")
    assert not missing
    text = parser.format_help()
    for cmd in (
        "build",
        "run",
        "check",
        "identify",
        "report",
        "synth",
        "diagnose",
        "export-ssp",
        "export-fmu",
        "sweep",
    ):
        assert re.search(rf"^    {re.escape(cmd)}\s+\S", text, re.M), cmd
    assert "``" not in text
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"eha-cosim {__version__}"
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    run_help = capsys.readouterr().out
    assert ".ssp" in run_help and ".yaml" in run_help and "exit codes:" in run_help
    assert "--strict" in run_help and "--overwrite" in run_help


# --- pytest collects scenario files -----------------------------------------------------------

pytest_plugins = ["pytester"]


def test_pytest_plugin_is_an_entry_point():
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    eps = meta["project"]["entry-points"]["pytest11"]
    assert eps == {"eha_cosim.runner.pytest_plugin": "eha_cosim.runner.pytest_plugin"}


def test_pytest_collects_scenario_files_and_folders(fmu_dir, tmp_path, pytester, monkeypatch):
    monkeypatch.setenv("EHA_COSIM_PROJECT", str(ROOT))  # scenarios outside any project
    d = tmp_path / "my_scenarios"
    d.mkdir()
    (d / "short.yaml").write_text(
        SHORT.replace("max: 10 ms, source: made up to fail", "max: 120 ms, source: Table 3")
    )
    (d / "notes.yaml").write_text("title: not a scenario\nitems: [1, 2]\n")
    plugin = ["-p", "eha_cosim.runner.pytest_plugin", "-p", "no:cacheprovider"]
    r = pytester.runpytest_inprocess(str(d / "short.yaml"), "-v", *plugin)
    assert "short.yaml::rise_time-x PASSED" in r.stdout.str()
    r.assert_outcomes(passed=1)
    (d / "failing.yaml").write_text(SHORT.replace("name: short", "name: failing"))
    r = pytester.runpytest_inprocess(str(d), "-v", *plugin)
    out = r.stdout.str()
    assert "failing.yaml::rise_time-x FAILED" in out and "made up to fail" in out
    r.assert_outcomes(passed=1, failed=1)  # notes.yaml is not collected
    r = pytester.runpytest_inprocess(str(d), "-o", "eha_cosim_scenarios=false", *plugin)
    assert r.ret == pytest.ExitCode.NO_TESTS_COLLECTED


_PLOTTER_CHECKS = """
import os
import sys
import time
from eha_cosim.runner import core

core._a_core_is_free = lambda: True  # fork whatever the machine's load
me = os.getpid()

# closed unused (a run without plots, or one that failed): the child leaves, is reaped
p = core._Plotter.start()
pid = p.pid
p.close()
try:
    os.waitpid(pid, os.WNOHANG)
    raise SystemExit("the unused plotter was not reaped")
except ChildProcessError:
    pass


def where(names):  # in __main__: the forked child unpickles it by name
    return [n + ("@child" if os.getpid() != me else "@here") for n in names]


with core._Plotter.start() as p:
    assert sorted(p.draw(where, ["a"], ["b", "c"])()) == ["a@child", "b@child", "c@child"]


def fails(names):
    raise RuntimeError("the plotter fails")


with core._Plotter.start() as p:
    assert p.draw(fails, ["a"], ["b"])() is None  # the caller then draws here


def slow(names):  # both drawing processes: a long plot, a file at its end
    time.sleep(60)
    open(os.path.join(sys.argv[1], names[0]), "w").close()


# closed before its answer (an interrupted run): both processes stopped, nothing drawn
p = core._Plotter.start()
p.draw(slow, ["a"], ["b"])
time.sleep(1.0)  # both are drawing
t0 = time.monotonic()
p.close()
assert time.monotonic() - t0 < 20 and os.listdir(sys.argv[1]) == [], os.listdir(sys.argv[1])
print("ok")
"""


def test_the_early_plotter_reports_its_plots_or_none(tmp_path):
    r = subprocess.run(
        [sys.executable, "-c", _PLOTTER_CHECKS, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr


_RUN_WITH_PLOTTER = """
import sys
from eha_cosim.runner import core

if sys.argv[2] == "plotter":
    core._a_core_is_free = lambda: True
    started = core._Plotter.start

    def announced(cls):
        p = started()
        print("plotter" if p is not None else "no plotter")
        return p

    core._Plotter.start = classmethod(announced)
core.run_scenario(sys.argv[1] + "/scenarios/short.yaml", sys.argv[1] + "/out/" + sys.argv[2])
"""


def test_plots_of_the_early_plotter_are_the_same_bytes(fmu_dir, tmp_path):
    """The plots drawn by the plotter forked before the master stepped, and by this
    process alone (EHA_COSIM_NO_FORK): the same files, byte for byte."""
    proj = _project(tmp_path, fmu_dir)
    for how, env in (("plotter", {}), ("here", {"EHA_COSIM_NO_FORK": "1"})):
        r = subprocess.run(
            [sys.executable, "-c", _RUN_WITH_PLOTTER, str(proj), how],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, **env},
        )
        assert r.returncode == 0, r.stderr
        assert r.stdout.split() == (["plotter"] if how == "plotter" else []), r.stdout
    a, b = proj / "out" / "plotter", proj / "out" / "here"
    pngs = sorted(p.name for p in b.glob("*.png"))
    assert pngs == sorted(p.name for p in a.glob("*.png")) and len(pngs) >= 3
    assert _hashes(a, pngs) == _hashes(b, pngs)


@pytest.mark.parametrize(
    "cpus,load,now,free",
    [
        (2, 0.2, 1, True),  # idle: only this process runs
        (2, 1.3, 1, True),  # the last minute's runs, nothing runnable now
        (2, 1.3, 2, False),  # another task runs now
        (2, 2.5, 1, False),  # a steady load, caught between its bursts
        (1, 0.0, 1, False),  # one CPU: never
        (2, 0.5, None, True),  # no /proc: the average alone
        (2, 1.3, None, False),
    ],
)
def test_a_core_is_free_for_the_plots(monkeypatch, cpus, load, now, free):
    from eha_cosim.runner import core

    monkeypatch.setattr(core.os, "sched_getaffinity", lambda pid: set(range(cpus)))
    monkeypatch.setattr(core.os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(core, "_runnable_now", lambda: now)
    assert core._a_core_is_free() is free
