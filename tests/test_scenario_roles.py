"""Declared roles and bounded known misses (issue 12).

Every check in scenarios/ says what it is (fitted / held-out / requirement / read-back),
the fitted ones are exactly the figures the identification fits, and every known miss
records the value it had when declared and a margin; a miss that gets worse than that
fails.  The average-over-the-peak-region metric is checked on a speed profile with a
known answer.  No FMU is run here (the scenario files are only loaded).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eha_cosim.errors import InputError
from eha_cosim.identify.core import TARGETS
from eha_cosim.results import Result
from eha_cosim.results.metrics import evaluate_check, limit_excess, peak_region_speed
from eha_cosim.runner import find_scenarios, load_scenario
from eha_cosim.scenario import ROLES, parse_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def _all_checks():
    for p in find_scenarios([str(SCENARIOS)]):
        sc = load_scenario(p)
        for c in sc.checks:
            yield sc.name, c


def test_every_check_has_a_role():
    missing = [f"{s}::{c.name}" for s, c in _all_checks() if c.role not in ROLES]
    assert not missing, f"checks without a role: {missing}"


def test_fitted_checks_are_the_identification_targets():
    fitted = {f"{s}::{c.name}" for s, c in _all_checks() if c.role == "fitted"}
    assert fitted == {f"{t.scenario}::{t.check}" for t in TARGETS}


def test_every_known_miss_records_its_value_and_margin():
    unbounded = [
        f"{s}::{c.name}"
        for s, c in _all_checks()
        if c.known_miss and (c.known_miss_value is None or c.known_miss_margin is None)
    ]
    assert not unbounded, f"known misses without value/margin: {unbounded}"
    # the declared value is itself a miss (else the declaration is wrong)
    for s, c in _all_checks():
        if c.known_miss:
            assert limit_excess(c, c.known_miss_value) > 0, f"{s}::{c.name}"


SC = """
name: s
system: closed_loop
stop_time: 1
checks:
  - {{name: a, metric: max, signal: LoadBench.x, max: 1 mm, role: {role}{extra}}}
"""


def test_bad_role_is_one_clear_error():
    with pytest.raises(InputError) as e:
        parse_scenario(SC.format(role="validated", extra=""), path="s.yaml")
    msg = str(e.value)
    assert "s.yaml:6" in msg and "checks[0].role" in msg and "'validated'" in msg
    assert all(r in msg for r in ROLES)


@pytest.mark.parametrize(
    "km, words",
    [
        ("{reason: x, value: 2 mm}", "missing required key 'margin'"),
        ("{reason: x, value: 2 mm, margin: 1 s}", "margin"),
        ("{reason: x, value: 2 mm, margin: 5 %, why: y}", "unknown key"),
        ("{reason: '', value: 2 mm, margin: 5 %}", "give the reason"),
    ],
)
def test_bad_known_miss(km, words):
    with pytest.raises(InputError) as e:
        parse_scenario(
            SC.format(role="held-out", extra=f", known_miss: {km}"),
            path="s.yaml",
            variable_units={"LoadBench.x": "m"},
        )
    assert words in str(e.value)


def _run(x_max):
    t = np.linspace(0, 1, 101)
    return Result(t, {"LoadBench.x": np.full_like(t, x_max)})


@pytest.mark.parametrize(
    "value, status, ok",
    [
        (2.0e-3, "known_miss", True),  # as declared
        (0.9e-3, "pass", True),
        (2.05e-3, "known_miss", True),  # declared 2 mm, margin 5 % of it = 0.1 mm
        (2.09e-3, "known_miss", True),
        (2.2e-3, "known_miss_worse", False),
        (1.5e-3, "known_miss", True),  # better than declared, still a miss
    ],
)
def test_known_miss_bound(value, status, ok):
    sc = parse_scenario(
        SC.format(role="held-out", extra=", known_miss: {reason: x, value: 2 mm, margin: 5 %}")
    )
    chk = sc.checks[0]
    assert chk.known_miss_value == pytest.approx(2e-3)
    assert chk.known_miss_margin == pytest.approx(1e-4)
    c = evaluate_check(chk, _run(value))
    if value <= 1e-3:
        assert c["status"] == "unexpected_pass" and not c["ok"]
        return
    assert c["status"] == status and c["ok"] is ok and c["role"] == "held-out"


def test_known_miss_bound_near_check_both_sides():
    # near 10 ± 1: declared 13 (2 outside), margin 0.5 -> worse beyond 12.5 outside, either side
    sc = parse_scenario("""
name: s
system: closed_loop
stop_time: 1
checks:
  - {name: a, metric: max, signal: LoadBench.x, near: 10 mm, tol: 1 mm, role: held-out,
     known_miss: {reason: x, value: 13 mm, margin: 0.5 mm}}
""")
    chk = sc.checks[0]
    for v, st in (
        (13.4e-3, "known_miss"),
        (13.6e-3, "known_miss_worse"),
        (6.6e-3, "known_miss"),
        (6.4e-3, "known_miss_worse"),
    ):
        assert evaluate_check(chk, _run(v))["status"] == st, v


def test_peak_region_speed_is_the_average_over_the_plateau():
    # a drive accelerates 0 -> 300 rad/s in 20 ms, holds 60 ms, decelerates in 20 ms; the
    # piston moves at 1e-3 m/rad x w.  Within 95 % of the peak: the plateau plus the last
    # 5 % of each ramp (1 ms each): the average is the plateau speed minus a little.
    t = np.linspace(0, 0.2, 20001)
    w = np.interp(t, [0, 0.02, 0.08, 0.10, 0.2], [0, 300, 300, 0, 0])
    x = np.concatenate(([0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t)))) * 1e-3
    v = peak_region_speed(t, x, w, level=0.95)
    # region 0.019..0.081 s: the plateau (0.3 m/s for 60 ms) and two 1 ms ramp ends
    # (mean 0.2925 m/s), over 62 ms
    exact = (0.3 * 0.060 + 2 * 0.001 * 0.3 * 0.975) / 0.062
    assert v == pytest.approx(exact, rel=1e-3)
    assert v < float(np.max(w)) * 1e-3  # below max |v|: not the same quantity
    # a short spike above the plateau elsewhere: the longest region (the plateau) counts
    w2 = np.where((t > 0.15) & (t < 0.151), 310.0, w)
    assert peak_region_speed(t, x, w2, level=0.95) == pytest.approx(0.3, rel=5e-3)


def test_identification_targets_use_the_checks_tolerances():
    checks = {f"{s}::{c.name}": c for s, c in _all_checks()}
    for t in TARGETS:
        c = checks[f"{t.scenario}::{t.check}"]
        assert c.near == pytest.approx(t.thesis) and c.tol_relative
        assert c.tol == pytest.approx(t.tol), f"{t.scenario}::{t.check}"


def test_generated_blocks_are_replaced_and_missing_markers_named(tmp_path):
    from eha_cosim.identify.report import replace_generated

    docs = Path(__file__).resolve().parent.parent / "docs"
    text = (docs / "modelica.md").read_text()
    new = replace_generated(text, "sanity", "| a |\n|---|", docs / "modelica.md")
    assert "| a |\n|---|" in new and new.count("BEGIN generated") == text.count("BEGIN generated")
    assert replace_generated(new, "sanity", "| b |", docs / "modelica.md").count("| a |") == 0
    with pytest.raises(InputError) as e:
        replace_generated("no markers here", "sanity", "| a |", tmp_path / "x.md")
    assert "x.md" in str(e.value) and "BEGIN generated" in str(e.value)


def test_report_without_write_leaves_docs_alone(fmu_dir, tmp_path, monkeypatch):
    # one fast scenario stands in for the whole set
    from eha_cosim.identify import report

    def one(out_root, progress=None):
        from eha_cosim.runner import run_scenario

        runs = {}
        o = run_scenario(SCENARIOS / "step_inertia.yaml", out_dir=out_root / "step_inertia")
        runs[o.scenario.name] = (o, 0.1)
        return runs

    monkeypatch.setattr(report, "run_all", one)
    docs = SCENARIOS.parent / "docs"
    before = {p: p.read_bytes() for p in (docs / "validation.md", docs / "modelica.md")}
    written = report.write_validation(tmp_path / "rep", progress=None)
    assert all(p.read_bytes() == b for p, b in before.items())
    assert {p.name for p in written} == {"validation.md", "modelica-sanity.md"}
    text = (tmp_path / "rep" / "validation.md").read_text()
    assert "**Held-out measured figures met: 1 / 2**" in text  # sse met, settling not
    # rise and peak speed both met (peak speed since the drive of 2026-12-24)
    assert "| fitted | 2 | 2 |" in text and "`step_inertia::peak_speed`" in text
    assert "| `step_inertia` |" in (tmp_path / "rep" / "modelica-sanity.md").read_text()
