"""The discrepancy workflow on synthesised data with a hidden effect (blind: the
workflow is never told the effect), on effect-free data with a perturbed nominal
parameter, and with a held-out file.  Scenarios: scenarios/diagnose/ (which scenario
shows which effect: docs/diagnose.md).  Bounded budgets and a few candidates per test
keep the runtime at a few minutes; the CLI tries the whole catalogue.

The blind matrix (every visible effect x 3 seeds, whole catalogue; ~1 min per case on
2 cores) is an evaluation run on demand: python bench/diagnose_blind.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eha_cosim.diagnose import EFFECTS, Settings, diagnose, synthesize, write_measured
from eha_cosim.diagnose.blind import LOAD, LOAD_B, OPEN, gap_halved, random_effect
from eha_cosim.errors import InputError

ROOT = Path(__file__).resolve().parent.parent


def _settings(tmp, candidates=None):
    return Settings(
        candidates=candidates,
        effect_budget=12,
        pair_budget=14,
        jobs=2,
        model_dir=tmp / "models",
        fmu_dir=tmp / "fmus",
    )


def _synth(tmp, scenario, name, effects=None, seed=0, parameters=None):
    path = tmp / f"{name}.csv"
    write_measured(path, synthesize(scenario, effects, seed=seed, parameters=parameters))
    return path


def _summary(label, rep):
    ch = ("x", "w", "p_a", "p_b", "p_load")
    gb, ga = rep["gap_before"], rep["gap_after"]
    top = rep["candidates"][:3]
    print(
        f"\n[{label}] named {rep['missing_effect']}; rss/N nominal "
        f"{rep['rss_per_sample']['nominal']:.3g} calibrated {rep['rss_per_sample']['calibrated']:.3g}; "
        + "; ".join(
            f"{c}: {gb[c]['excess_rms']:.3g} -> {ga[c]['excess_rms']:.3g}" for c in ch if c in gb
        )
        + "; top: "
        + ", ".join(f"{c['effect']} {c['score']:.0f}" for c in top)
        + f"; {rep['wall_time_s']:.0f} s"
    )


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("diagnose")


def test_synth_hides_the_effect(tmp):
    p = _synth(
        tmp,
        OPEN,
        "hidden",
        {"friction_asymmetric": EFFECTS["friction_asymmetric"].synth_default},
        1,
    )
    text = p.read_text()
    assert not any(line.startswith("#") for line in text.splitlines())
    assert "friction" not in text and "asym" not in text
    header = text.splitlines()[0]
    assert header.startswith("time[s],") and "x[mm]" in header and "p_a[bar]" in header
    t = np.loadtxt(p, delimiter=",", skiprows=1)[:, 0]
    assert np.allclose(np.diff(t), 1e-3)


def test_synth_records_the_accumulator_outlet_with_its_transmitter_noise():
    """Requirement (thesis §3.5): the bench's fifth pressure transmitter, 0-10 bar at the
    accumulator outlet, 0.5 % FS; synth writes it as p_acc[bar] with 0.05 bar rms white
    noise (the chamber transmitters: 1.25 bar, 0.5 % of 0-250 bar).  Over 600 samples
    the rms estimate is within 10 % of its value (its standard error is 3 %)."""
    noisy = synthesize(LOAD, None, seed=4)
    clean = synthesize(LOAD, None, noise="none")
    rms = float(np.std(noisy.signals["p_acc"] - clean.signals["p_acc"]))
    assert rms == pytest.approx(0.05e5, rel=0.1)
    assert float(np.std(noisy.signals["p_a"] - clean.signals["p_a"])) > 10 * rms


def test_measured_input_errors(tmp):
    bad = tmp / "no_ref.csv"
    bad.write_text("time[s],x[mm]\n0,0\n0.001,0\n")
    with pytest.raises(InputError, match="x_ref"):
        diagnose(LOAD, [bad], tmp / "bad", _settings(tmp, ("cylinder_leakage",)), log=None)
    nan = tmp / "nan.csv"
    nan.write_text("time[s],x_ref[mm],x[mm]\n0,0,0\n0.001,0,nan\n")
    with pytest.raises(InputError, match="(?i)nan|finite"):
        diagnose(LOAD, [nan], tmp / "bad", _settings(tmp, ("cylinder_leakage",)), log=None)


def test_friction_asymmetric_named(tmp):
    vals = random_effect("friction_asymmetric", 0)
    m = _synth(tmp, OPEN, "fa", {"friction_asymmetric": vals}, seed=11)
    rep = diagnose(
        OPEN,
        [m],
        tmp / "out_fa",
        _settings(tmp, ("friction_asymmetric", "entrained_air", "cylinder_leakage", "drive_delay")),
        log=None,
    )
    _summary(f"friction_asymmetric {vals}", rep)
    assert rep["verdict_kind"] == "effect"
    assert rep["missing_effect"] == "friction_asymmetric"
    assert gap_halved(rep["gap_before"], rep["gap_after"])
    assert (
        Path(rep["model"]).exists() and "extends EHA.LoadBench(" in Path(rep["model"]).read_text()
    )
    for f in ("report.json", "report.md", "channels.png", "residual_by_regime.png"):
        assert (tmp / "out_fa" / f).exists()


def test_entrained_air_named(tmp):
    vals = random_effect("entrained_air", 0)
    m = _synth(tmp, LOAD, "ea", {"entrained_air": vals}, seed=12)
    rep = diagnose(
        LOAD,
        [m],
        tmp / "out_ea",
        _settings(
            tmp,
            ("entrained_air", "pump_low_speed_leakage", "structural_compliance", "torque_limit"),
        ),
        log=None,
    )
    _summary(f"entrained_air {vals}", rep)
    assert rep["missing_effect"] == "entrained_air"
    # the accumulator outlet, when recorded, is a compared channel with its own floor
    assert "p_acc" in rep["noise_floor"] and "p_acc" in rep["gap_before"]
    assert gap_halved(rep["gap_before"], rep["gap_after"])
    fitted = rep["candidates"][0]["fitted"]["Hydraulics.entrained_air_fraction"]
    assert (
        abs(fitted["value"] - vals["entrained_air_fraction"]) < 0.3 * vals["entrained_air_fraction"]
    )


def test_pump_low_speed_leakage_named_and_held_out(tmp):
    vals = random_effect("pump_low_speed_leakage", 0)
    m = _synth(tmp, LOAD, "pl", {"pump_low_speed_leakage": vals}, seed=13)
    h = _synth(tmp, LOAD_B, "pl_held", {"pump_low_speed_leakage": vals}, seed=14)
    rep = diagnose(
        LOAD,
        [m, h],
        tmp / "out_pl",
        _settings(
            tmp,
            ("pump_low_speed_leakage", "cylinder_leakage", "entrained_air", "friction_asymmetric"),
        ),
        log=None,
    )
    _summary(f"pump_low_speed_leakage {vals}", rep)
    assert rep["missing_effect"] == "pump_low_speed_leakage"
    assert gap_halved(rep["gap_before"], rep["gap_after"])
    assert rep["verdict_kind"] == "effect"
    [held] = rep["held_out"]
    print(
        "  held out:",
        {
            c: (
                round(held["gap_before"][c]["excess_rms"], 9),
                round(held["gap_after"][c]["excess_rms"], 9),
            )
            for c in ("x", "w")
        },
    )
    assert gap_halved(held["gap_before"], held["gap_after"], ("x", "w", "p_load"))


def test_no_effect_with_nominal_mismatch(tmp):
    m = _synth(
        tmp,
        LOAD,
        "none",
        None,
        seed=15,
        parameters={"LoadBench.K_vp": 55.0, "Hydraulics.beta": 0.95e9, "LoadBench.F_bk": 30.0},
    )
    rep = diagnose(
        LOAD,
        [m],
        tmp / "out_none",
        _settings(
            tmp,
            ("entrained_air", "pump_low_speed_leakage", "cylinder_leakage", "friction_asymmetric"),
        ),
        log=None,
    )
    _summary("no effect, K_vp/beta/F_bk perturbed", rep)
    # every perturbed parameter lies inside its plausible range: the calibration must take
    # it up and the verdict must be "nothing is missing" (not an effect, not a gap)
    assert rep["missing_effect"] is None
    assert rep["verdict_kind"] == "nothing_missing", rep["verdict"]
    assert all(v <= 1.5 for v in rep["rss_per_sample_by_channel"]["calibrated"].values())
    assert rep["model"] is None
    import json

    on_disk = json.loads((tmp / "out_none" / "report.json").read_text())
    assert on_disk["verdict_kind"] == "nothing_missing" and on_disk["missing_effect"] is None
    iso = on_disk["isolability"]
    assert len(iso["labels"]) == len(iso["cosine"]) == len(iso["isolable"])
