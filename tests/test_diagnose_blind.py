"""The reduced blind matrix (issue 11 §4): four cases of the matrix fixed in
docs/diagnose.md (eha_cosim/diagnose/blind.py: REDUCED) — a catalogue effect on the
project's model with every uncertain parameter drawn from its range, a catalogue effect
on the independent numpy rig (tests/plants, no shared code), effect-free mismatched data
and an out-of-catalogue effect on the rig — diagnosed blind with the whole catalogue.

The rates are requirements (issue 11 targets), asserted as such: >= 90 % right names
for visible catalogue effects, <= 5 % wrong names, <= 10 % false alarms on effect-free
data, >= 80 % "unexplained" for out-of-catalogue effects.  With one case per kind each
rate is 0 or 100 %: every case must come out right.  The full matrix (17 cells x 3
seeds) is bench/diagnose_blind.py; its measured rates are in docs/diagnose.md.
About 6 min on 2 cores (4 diagnoses of 70-120 s)."""

from __future__ import annotations

from pathlib import Path

import pytest

from eha_cosim.diagnose import Settings, diagnose
from eha_cosim.diagnose.blind import CELLS, REDUCED, make_case, rates, score

ROOT = Path(__file__).resolve().parent.parent
BY_NAME = {c.name: c for c in CELLS}


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("blind")
    out = []
    for name, seed in REDUCED:
        cell = BY_NAME[name]
        case = tmp / name.replace("/", "_") / str(seed)
        truth = make_case(cell, seed, case)
        rep = diagnose(
            ROOT / cell.scenario,
            [truth["measured"]],
            case / "out",
            Settings(jobs=2, build=False, model_dir=tmp / "models", fmu_dir=tmp / "fmus"),
            log=None,
        )
        row = {"truth": truth, "outcome": score(truth, rep), "report": rep}
        print(
            f"\n[{name} seed {seed}] {row['outcome']}: {rep['verdict']} "
            f"({rep['wall_time_s']:.0f} s)"
        )
        out.append(row)
    return out


def test_reduced_matrix_covers_every_kind(rows):
    kinds = {r["truth"]["kind"] for r in rows}
    assert kinds == {"catalogue", "effect_free", "out_of_catalogue"}
    assert {r["truth"]["plant"] for r in rows} == {"model", "rig"}
    for r in rows:  # the machine-readable verdict other tools read
        rep = r["report"]
        assert rep["verdict_kind"] in ("effect", "nothing_missing", "unexplained")
        assert (rep["missing_effect"] is None) == (rep["verdict_kind"] != "effect")


#: measured when the drive model changed (2026-12-24: both delays on the command, the
#: back-EMF feed-forward k_emf and the pump's eta_vol uncertain, 22 parameters; the
#: outcomes are deterministic: the budget is sized from a reference cost, not from the
#: machine's load); before it (2026-12-19 to 2026-12-24, commits a1376ca..7852281) the
#: four were unexplained / right / nothing_missing / wrong:
#: - model/entrained_air: "wrong", the air and friction_asymmetric named together (was
#:   "unexplained": the coupled fit from the decoupled start with the air stopped short);
#: - rig/pump_low_speed_leakage: right;
#: - model/none: "unexplained" (was "nothing missing"): 22 parameters are harder to fit
#:   than 20 (the pump flow factor alone did the same in a trial: x rss/N 0.62 -> 8.44);
#: - rig/relief_leak: "unexplained", the right kind for an out-of-catalogue effect (was
#:   cylinder_leakage, a wrong name: on the new drive the leak no longer closes enough of
#:   the rig's residual to be named).
DECLARED_OUTCOMES = {
    ("model/entrained_air", 0): "wrong",
    ("rig/pump_low_speed_leakage", 0): "right",
    ("model/none", 0): "unexplained",
    ("rig/relief_leak", 0): "unexplained",
}


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="declared miss: right names 1/2 = 50 % (target >= 90 %), wrong names 1/4 = 25 % "
    "(<= 5 %); false alarms 0/1 and 'unexplained' out of catalogue 1/1 meet their targets; "
    "issue 11 stays open",
)
def test_reduced_matrix_rates(rows):
    rt = rates(rows)
    print("\nrates:", rt)
    assert rt["n_visible"] >= 2, "the catalogue cases must be visible (>= 3x the noise floor)"
    assert rt["right_names_visible"] >= 0.9, rt  # requirement (issue 11 §4)
    assert rt["wrong_names"] <= 0.05, rt  # requirement
    assert rt["false_alarms_effect_free"] <= 0.10, rt  # requirement
    assert rt["unexplained_out_of_catalogue"] >= 0.8, rt  # requirement


def test_reduced_matrix_as_declared(rows):
    """The miss above is pinned case by case: each case's outcome is the declared one
    (a change either way, better or worse, fails until the declaration is updated), and
    the rates that meet their targets (no false alarm, the out-of-catalogue effect
    unexplained) are asserted as requirements."""
    got = {(r["truth"]["cell"], r["truth"]["seed"]): r["outcome"] for r in rows}
    assert got == DECLARED_OUTCOMES
    rt = rates(rows)
    assert rt["n_visible"] >= 2, rt
    assert rt["false_alarms_effect_free"] <= 0.10, rt  # requirement (issue 11 §4)
    assert rt["unexplained_out_of_catalogue"] >= 0.8, rt  # requirement (issue 11 §4)
