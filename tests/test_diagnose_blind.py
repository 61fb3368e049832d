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


#: measured when the miss was declared (2026-12-19, commit a1376ca; deterministic: the
#: budget is sized from a reference cost, not from the machine's load), and the same in
#: the full matrix at 5a425f5 (256 starts per decoupled half; seed 0 did not change):
#: - rig/pump_low_speed_leakage: right;
#: - model/none: no false alarm any more (the recalibration without drive_delay starts
#:   from the delay folded into tau_mech); "unexplained" at 5a425f5 (the calibration
#:   stopped at x rss/N 3.2 where the plant's own parameters give ~1), "nothing missing"
#:   in the full matrix at fb105d8 (calibrated rss/N x 0.62, w 0.34, p_a 0.58, p_b 0.52,
#:   p_acc 0.98): the torque limit's drive half, fitted also from the calibration with
#:   the limit's magnitude spread (6236914), reached rss/N 0.52, and recalibrated
#:   without the limit from that joint point the calibration fell to rss/N 0.607;
#: - rig/relief_leak: still cylinder_leakage (a wrong name: both drain chamber A in
#:   proportion to its pressure; the accumulator outlet's pressure, now compared, does
#:   not tell them apart in this closed circuit);
#: - model/entrained_air: "unexplained" (it was right before the accumulator outlet's
#:   pressure was compared: the extra, nearly white channel changes the residual's
#:   correlation, hence the prior's weight N/N_eff, and the coupled fit from the
#:   decoupled start with the air stops at rss/N 153 instead of 3.8; with the p_acc
#:   column removed from the same file the air is named, closing 86 %).
DECLARED_OUTCOMES = {
    ("model/entrained_air", 0): "unexplained",
    ("rig/pump_low_speed_leakage", 0): "right",
    ("model/none", 0): "nothing_missing",
    ("rig/relief_leak", 0): "wrong",
}


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="declared miss: right names 1/2 = 50 % (target >= 90 %), wrong names 1/4 = 25 % "
    "(<= 5 %), 'unexplained' out of catalogue 0/1 (>= 80 %); false alarms 0/1 meets its "
    "target; issue 11 stays open",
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
    the rate that meets its target (no false alarm) is asserted as a requirement."""
    got = {(r["truth"]["cell"], r["truth"]["seed"]): r["outcome"] for r in rows}
    assert got == DECLARED_OUTCOMES
    rt = rates(rows)
    assert rt["n_visible"] >= 2, rt
    assert rt["false_alarms_effect_free"] <= 0.10, rt  # requirement (issue 11 §4)
