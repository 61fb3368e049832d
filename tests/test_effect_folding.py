"""Folding an effect into the uncertain parameters that act alike (catalogue
``Effect.absorbed``): the start of the recalibration without the effect, so that an
effect that a parameter within its range reproduces is not named (docs/diagnose.md,
"The evidence survives recalibration").  Read-back checks of the equivalences the folds
claim, simulated on the model itself (`scenarios/diagnose/load110_short.yaml`, no noise)."""

from __future__ import annotations

import numpy as np
import pytest

from eha_cosim.diagnose import EFFECTS, synthesize
from eha_cosim.diagnose.blind import LOAD

pytestmark = pytest.mark.slow


def _x(effects=None, **parameters):
    return synthesize(LOAD, effects, noise="none", parameters=parameters).signals["x"]


def test_drive_delay_is_a_longer_mechanical_delay():
    """Read-back: Servomotor.mo delays the speed command by drive_delay_tau, then by
    tau_mech; the fold's tau_mech + drive_delay_tau gives the same piston position within
    1 % of the LVDT's 3 um noise (the two delays are sampled on the drive's grid, one
    delay line instead of two)."""
    fold = EFFECTS["drive_delay"].absorbed
    cal = {"Servomotor.tau_mech": 3e-3}
    eff = {"Servomotor.drive_delay_tau": 1.5e-3}
    folded = fold(eff, cal, {})
    assert folded == {"Servomotor.tau_mech": pytest.approx(4.5e-3)}
    with_effect = _x({"drive_delay": {"drive_delay_tau": 1.5e-3}}, **{"Servomotor.tau_mech": 3e-3})
    without = _x(**folded)
    off = _x(**cal)
    err = float(np.max(np.abs(with_effect - without)))
    assert err <= 0.03e-6, err
    assert float(np.max(np.abs(with_effect - off))) > 100 * max(err, 1e-9)


def test_torque_limit_is_a_lower_current_limit():
    """Read-back: I_lim = I_max torque_limit_fraction (Servomotor.mo), so the fold's
    I_max gives the same run bit for bit."""
    fold = EFFECTS["torque_limit"].absorbed
    cal = {"Servomotor.I_max": 100.0}
    folded = fold({"Servomotor.torque_limit_fraction": 0.4}, cal, {})
    assert folded == {"Servomotor.I_max": pytest.approx(40.0)}
    with_effect = _x({"torque_limit": {"torque_limit_fraction": 0.4}}, **cal)
    np.testing.assert_array_equal(with_effect, _x(**folded))


@pytest.fixture(scope="module")
def air_fold_errors():
    """x rms errors [m] against a run with 2 % air (load110_short, no noise) of: the fold's
    beta, the calibrated beta unfolded, and the best beta of a 0.3-1.05 GPa grid."""
    fold = EFFECTS["entrained_air"].absorbed
    cal = {"Hydraulics.beta": 1.087e9}
    air = {"entrained_air": {"entrained_air_fraction": 0.02}}
    run = synthesize(LOAD, air, noise="none", parameters=cal)
    p_abs = float(np.median(np.maximum(run.signals["p_a"], run.signals["p_b"]))) + 101325.0
    folded = fold({"Hydraulics.entrained_air_fraction": 0.02}, cal, {"p_abs": p_abs})
    assert folded["Hydraulics.beta"] < cal["Hydraulics.beta"]
    x = run.signals["x"]

    def err(beta):
        return float(np.sqrt(np.mean((_x(**{"Hydraulics.beta": beta}) - x) ** 2)))

    e_best = min(err(b) for b in np.linspace(0.3e9, 1.05e9, 8))
    return err(folded["Hydraulics.beta"]), err(cal["Hydraulics.beta"]), e_best


def test_entrained_air_folds_into_a_lower_beta_at_the_working_pressure(air_fold_errors):
    """The air's compliance taken at the loaded chamber's typical pressure (Eq. 3.5/3.6
    with 1/beta_eff = 1/beta + eps (p_ref/p)^(1/kappa)/(kappa p)) stands in for the air
    better than the unfolded beta.  Measured (2 % air, load110_short, no noise; the drive
    of 2026-12-24): x rms error 18.0 um folded, 14.3 um at the best beta of the grid; with
    the drive before it 23.8 um unfolded, 16.6 um folded, 14.6 um best.  Asserted: folded
    <= 0.8 x unfolded.  It is not exact: the unloaded chamber (4 bar) holds far softer air
    than any constant beta gives the loaded one (40 bar); what no beta reproduces is the
    effect's evidence."""
    e_fold, e_off, _best = air_fold_errors
    assert e_fold <= 0.8 * e_off, (e_fold, e_off)


@pytest.mark.xfail(
    strict=True,
    reason="known miss: the fold was within 1.2 x the grid's best beta (1.14 x) with the drive "
    "before 2026-12-24; with the delays on the command and the re-identified gains it is "
    "1.27 x (x rms 18.0 um folded vs 14.3 um best): the working-pressure fold is no longer "
    "nearly the best constant beta",
)
def test_entrained_air_fold_is_nearly_the_best_constant_beta(air_fold_errors):
    e_fold, _off, e_best = air_fold_errors
    assert e_fold <= 1.2 * e_best, (e_fold, e_best)
