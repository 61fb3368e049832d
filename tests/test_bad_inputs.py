"""The bad-input corpus (tests/bad_inputs/cases.yaml) through the command line.

Every case is run as a subprocess of ``python -m eha_cosim.cli`` (what a user runs):
it must exit with the expected code, print one clear ``error:`` message holding every
required word (file, line, key/column/variable, what was expected), print no Python
traceback, and leave no result files that could pass for a run.  ``--debug`` is the
only way to get a traceback.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
CORPUS = Path(__file__).resolve().parent / "bad_inputs"
CASES = yaml.safe_load((CORPUS / "cases.yaml").read_text(encoding="utf-8"))

#: kinds of bad input the corpus must cover (issue 7): id prefix -> minimum number of cases
REQUIRED_KINDS = {"yaml_": 5, "unknown_": 5, "wrong_": 2, "missing_": 2, "negative_step": 1,
                  "stop_before_start": 1, "bad_unit": 1, "incompatible_unit": 1,
                  "fmu_": 7, "modelica_": 4, "mos_": 3, "csv_": 5}


def _argv(case, out_dir: Path) -> list[str]:
    args = shlex.split(case["args"])
    if args and args[0] == "run":
        if "--out" not in args:
            args += ["--out", str(out_dir)]
        if "-q" not in args:
            args.append("-q")
        if "--no-plots" not in args:
            args.append("--no-plots")
    return [sys.executable, "-m", "eha_cosim.cli", *args]


def _run(case, tmp_path: Path):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg")
    env.pop("PYTHONWARNINGS", None)
    return subprocess.run(_argv(case, tmp_path / "out"), cwd=CORPUS, env=env,
                          capture_output=True, text=True, timeout=120)


def _problems(case, proc, out_dir: Path) -> list[str]:
    """What makes this case's error unclear (empty: a clear error)."""
    bad = []
    text = proc.stdout + proc.stderr
    if proc.returncode != case["exit"]:
        bad.append(f"exit code {proc.returncode}, expected {case['exit']}")
    if "Traceback" in text:
        bad.append("a Python traceback was shown")
    err_lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    if not err_lines:
        bad.append("no 'error:' line on stderr")
    missing = [w for w in case["words"] if w not in text]
    if missing:
        bad.append(f"missing words {missing}")
    for name in ("summary.json", "result.csv", "result.mat"):
        if (out_dir / name).exists():
            bad.append(f"wrote {name} for bad input")
    return bad


def test_corpus_is_well_formed():
    ids = [c["id"] for c in CASES]
    assert len(ids) == len(set(ids)), [i for i, n in Counter(ids).items() if n > 1]
    for c in CASES:
        assert set(c) == {"id", "args", "exit", "words"}, c
        assert c["words"], c["id"]
    for prefix, n in REQUIRED_KINDS.items():
        assert sum(1 for i in ids if i.startswith(prefix)) >= n, prefix
    # every input file of the corpus is used by a case (directly or through a scenario)
    used = " ".join(c["args"] for c in CASES)
    used += " ".join(p.read_text(encoding="utf-8", errors="replace")
                     for p in CORPUS.rglob("*") if p.suffix in (".yaml", ".mos"))
    for p in CORPUS.rglob("*"):
        if p.is_file() and p.suffix in (".yaml", ".mos", ".mo", ".csv", ".fmu") \
                and p.name != "cases.yaml":
            assert p.name in used, f"{p.relative_to(CORPUS)} is not used by any case"


@pytest.fixture(scope="module")
def corpus_runs(fmu_dir, tmp_path_factory):
    """Every case run once, in parallel (the cases are independent): {id: (proc, tmp)}."""
    from concurrent.futures import ThreadPoolExecutor
    base = tmp_path_factory.mktemp("bad_inputs")
    dirs = {c["id"]: base / c["id"] for c in CASES}
    for d in dirs.values():
        d.mkdir()
    with ThreadPoolExecutor(max_workers=min(8, os.cpu_count() or 2)) as pool:
        procs = dict(zip(dirs, pool.map(lambda c: _run(c, dirs[c["id"]]), CASES)))
    return {i: (procs[i], dirs[i]) for i in dirs}


def test_all_errors_are_clear(corpus_runs):
    """The corpus figure: the share of cases with a clear error (must be 100 %)."""
    bad = {c["id"]: _problems(c, *corpus_runs[c["id"]][:1], corpus_runs[c["id"]][1] / "out")
           for c in CASES}
    bad = {k: v for k, v in bad.items() if v}
    clear = len(CASES) - len(bad)
    print(f"\nbad-input corpus: {clear}/{len(CASES)} clear errors "
          f"({100.0 * clear / len(CASES):.0f} %)")
    assert not bad, bad


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_bad_input_gives_a_clear_error(case, corpus_runs):
    proc, tmp_path = corpus_runs[case["id"]]
    bad = _problems(case, proc, tmp_path / "out")
    assert not bad, (f"{case['id']}: {'; '.join(bad)}\n$ eha-cosim {case['args']}\n"
                     f"--- stdout\n{proc.stdout}--- stderr\n{proc.stderr}")


def test_build_cases_write_nothing():
    """A failing build leaves no FMU (nor a half-written one) in the corpus."""
    left = [p for p in CORPUS.rglob("*.fmu") if p.parent.name != "fmu"]
    left += [p for p in CORPUS.rglob("*.tmp")]
    assert not left, left


def test_debug_shows_the_traceback(tmp_path):
    """--debug is the way to see where an error came from."""
    case = next(c for c in CASES if c["id"] == "unknown_key")
    argv = _argv(case, tmp_path / "out")
    argv.insert(argv.index("eha_cosim.cli") + 1, "--debug")
    proc = subprocess.run(argv, cwd=CORPUS, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "Traceback" in proc.stderr and "InputError" in proc.stderr
