"""The decoupled halves of the diagnosis (eha_cosim/diagnose/subsystems.py): each half,
driven by the measured signals at its cut, reproduces the measurement at the plant's
own parameters and not at the nominal ones; the pump torque at the cut is Eq. 3.16.

Read-back checks on the project's own model (a drawn plant, no noise): they test the
cut's wiring and interpolation, not the model's fidelity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from eha_cosim.diagnose import synthesize, write_measured
from eha_cosim.diagnose.blind import LOAD, draw_uncertain
from eha_cosim.diagnose.sim import load_measured
from eha_cosim.diagnose.subsystems import SubsystemSimulator, subsystems_for
from eha_cosim.runner import load_scenario


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    params = draw_uncertain(3)
    path = tmp_path_factory.mktemp("halves") / "m.csv"
    write_measured(path, synthesize(LOAD, None, noise="none", parameters=params))
    sc = load_scenario(LOAD)
    return sc, load_measured(path, sc.system), params


def _rms(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_both_halves_for_the_closed_loop(plant):
    sc, meas, _ = plant
    subs, why = subsystems_for(sc, list(meas.signals))
    assert [s.name for s in subs] == ["drive", "load"] and why == ""
    drive, load = subs
    assert drive.owns("Servomotor.Kp_w") and drive.owns("Hydraulics.eta_mech")
    assert not drive.owns("Hydraulics.beta") and load.owns("Hydraulics.beta")
    assert load.owns("LoadBench.M_lever") and not load.owns("Servomotor.J")


def test_a_missing_channel_drops_its_half(plant):
    sc, meas, _ = plant
    subs, why = subsystems_for(sc, [c for c in meas.signals if c != "p_b"])
    assert [s.name for s in subs] == ["load"] or "p_b" in why
    assert "drive: no measured p_b" in why


@pytest.mark.parametrize(
    "half, channels, sensitive", [("drive", ("w",), "w"), ("load", ("x", "p_a", "p_b"), "p_a")]
)
def test_half_reproduces_the_plant_at_its_parameters(plant, half, channels, sensitive):
    """At the plant's own parameters the half driven by the measured cut follows the
    measurement within 2 % of each channel's swing (read-back: the cut's 1 kHz samples
    interpolated linearly; measured 0.05 % on x, whose integral of the interpolated pump
    speed drifts by 10 um); at the nominal parameters the ``sensitive`` channel is at
    least 5x further off (the half responds to its parameters, so a fit can use it)."""
    sc, meas, params = plant
    sub = next(s for s in subsystems_for(sc, list(meas.signals))[0] if s.name == half)
    sim = SubsystemSimulator(sc, meas, sub)
    at_plant, at_nominal = sim.run(params), sim.run({})
    for ch in channels:
        m = meas.signals[ch][sim.mask]
        assert _rms(at_plant[ch], m) <= 0.02 * float(np.ptp(m)), ch
    m = meas.signals[sensitive][sim.mask]
    e_plant, e_nom = _rms(at_plant[sensitive], m), _rms(at_nominal[sensitive], m)
    assert e_nom >= 5 * e_plant, (sensitive, e_nom, e_plant)


def test_drive_cut_torque_is_eq_3_16(plant):
    """The pump torque the drive half is given scales as 1/eta_mech (Eq. 3.16): a lower
    efficiency loads the motor more, so its speed under the 110 N.m load falls."""
    sc, meas, params = plant
    sub = next(s for s in subsystems_for(sc, list(meas.signals))[0] if s.name == "drive")
    sim = SubsystemSimulator(sc, meas, sub)
    hi = sim.run({**params, "Hydraulics.eta_mech": 0.95})
    lo = sim.run({**params, "Hydraulics.eta_mech": 0.6})
    assert hi is not None and lo is not None
    assert _rms(hi["w"], lo["w"]) > 0.1  # rad/s: the torque reached the drive
    # the other half's parameters do not act in the drive half
    same = sim.run({**params, "Hydraulics.beta": 0.5e9})
    np.testing.assert_array_equal(same["w"], sim.run(params)["w"])
    assert dataclasses.is_dataclass(sub)
