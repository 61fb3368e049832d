"""The effect catalogue as the diagnosis sees it (ids and physics: docs/design.md,
hosting: docs/modelica.md), plus the uncertain nominal parameters calibrated first.

Each effect lists the magnitude parameters the fit varies (bounds, scale, start
values for the multi-start), the FMU that hosts it, and — for the three structural
effects — the ``use_<id>`` switch that needs an extended model and a rebuild.
``synth_range`` is the stated range the blind tests draw a random magnitude from.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = [
    "EFFECTS",
    "EFFECT_IDS",
    "Effect",
    "Param",
    "Uncertain",
    "calibration",
    "effect",
    "uncertain_set",
]


@dataclass(frozen=True)
class Param:
    name: str  # variable in the host FMU
    nominal: float  # the value that makes the model nominal (effect off)
    lo: float
    hi: float
    log: bool = False  # fit in log10 space (a magnitude spanning decades)
    starts: tuple = ()  # extra starting values for the multi-start fit
    unit: str = "1"
    off: float | None = None  # the value at which the effect vanishes (None: nominal)
    tested: bool = True  # part of the effect's survival test (a pure shape: no)

    @property
    def off_value(self) -> float:
        return self.nominal if self.off is None else self.off

    # the fit works in u in [0, 1]: linear or log10 between the bounds
    def to_u(self, value: float) -> float:
        import math

        value = min(max(float(value), self.lo), self.hi)
        if self.log:
            return (math.log10(value) - math.log10(self.lo)) / (
                math.log10(self.hi) - math.log10(self.lo)
            )
        return (value - self.lo) / (self.hi - self.lo)

    def from_u(self, u: float) -> float:
        import math

        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return 10.0 ** (math.log10(self.lo) + u * (math.log10(self.hi) - math.log10(self.lo)))
        return self.lo + u * (self.hi - self.lo)

    def du_dvalue(self, value: float) -> float:
        import math

        if self.log:
            return 1.0 / (value * math.log(10) * (math.log10(self.hi) - math.log10(self.lo)))
        return 1.0 / (self.hi - self.lo)


@dataclass(frozen=True)
class Effect:
    id: str
    host: str  # FMU / component class in EHA
    params: tuple[Param, ...]
    switch: str | None = None  # use_<id> for structural effects
    physics: str = ""
    synth_default: dict = field(default_factory=dict)  # --effect ID (no =MAG)
    synth_range: dict = field(default_factory=dict)  # blind tests: uniform ranges
    magnitude: str | None = None  # the parameter ID=MAG sets
    needs_load_mass: bool = False
    # where an uncertain parameter acts alike: (effect values, calibration values, the
    # operating point) -> the calibration values that reproduce the effect as nearly as
    # the parameters can (the recalibration without the effect starts there)
    absorbed: Callable[[dict, dict, dict], dict] | None = None


#: Hydraulics.mo's defaults of the entrained-air law: reference pressure [Pa] (the
#: fraction is given at atmospheric pressure) and the polytropic exponent [1]
P_ATM = 101325.0
AIR_KAPPA = 1.4


def _delay_into_tau_mech(effect: dict, cal: dict, operating: dict) -> dict:
    """Servomotor.mo: delay(delay(w_cmd, drive_delay_tau), tau_mech) is one transport
    delay of tau_mech + drive_delay_tau [s]: exactly a longer mechanical delay."""
    tau = cal["Servomotor.tau_mech"] + effect["Servomotor.drive_delay_tau"]
    return {"Servomotor.tau_mech": tau}


def _air_into_beta(effect: dict, cal: dict, operating: dict) -> dict:
    """Hydraulics.mo (Eq. 3.5/3.6 with the effect): 1/beta_eff = 1/beta + eps
    (p_ref/p)^(1/kappa)/(kappa p) [1/Pa], taken at the loaded chamber's typical absolute
    pressure ``operating["p_abs"]`` [Pa]; the effect's pressure dependence is what no
    constant beta reproduces."""
    p = max(float(operating.get("p_abs", P_ATM)), 1e4)
    eps = effect["Hydraulics.entrained_air_fraction"]
    inv = 1.0 / cal["Hydraulics.beta"] + eps * (P_ATM / p) ** (1 / AIR_KAPPA) / (AIR_KAPPA * p)
    return {"Hydraulics.beta": 1.0 / inv}


def _limit_into_i_max(effect: dict, cal: dict, operating: dict) -> dict:
    """Servomotor.mo: I_lim = I_max torque_limit_fraction [A]: a lower current limit."""
    return {
        "Servomotor.I_max": cal["Servomotor.I_max"] * effect["Servomotor.torque_limit_fraction"]
    }


def _p(*a, **k):
    return Param(*a, **k)


EFFECTS: dict[str, Effect] = {
    e.id: e
    for e in [
        Effect(
            "friction_asymmetric",
            "LoadBench",
            (
                _p("friction_asymmetric_fwd", 1.0, 0.05, 3.0, starts=(0.4, 1.5)),
                _p("friction_asymmetric_rev", 1.0, 0.05, 3.0, starts=(0.4, 1.5)),
                _p("friction_asymmetric_coulomb", 1.0, 0.2, 1.0, starts=(0.6,), tested=False),
            ),
            physics="direction-dependent Coulomb + Stribeck friction",
            synth_default={
                "friction_asymmetric_fwd": 1.5,
                "friction_asymmetric_rev": 0.4,
                "friction_asymmetric_coulomb": 0.6,
            },
            synth_range={
                "friction_asymmetric_fwd": (1.3, 1.8),
                "friction_asymmetric_rev": (0.25, 0.5),
                "friction_asymmetric_coulomb": (0.5, 0.8),
            },
            magnitude="friction_asymmetric_fwd",
        ),
        Effect(
            "entrained_air",
            "Hydraulics",
            (
                _p(
                    "entrained_air_fraction",
                    0.0,
                    1e-5,
                    0.05,
                    log=True,
                    starts=(1e-3, 1e-2),
                ),
            ),
            physics="free air: bulk modulus lowered and pressure dependent",
            synth_default={"entrained_air_fraction": 0.02},
            synth_range={"entrained_air_fraction": (0.01, 0.03)},
            magnitude="entrained_air_fraction",
            absorbed=_air_into_beta,
        ),
        Effect(
            "pump_low_speed_leakage",
            "Hydraulics",
            (
                _p(
                    "pump_low_speed_leakage_K",
                    0.0,
                    1e-14,
                    3e-11,
                    log=True,
                    starts=(1e-12, 5e-12),
                    unit="m3/(s.Pa)",
                ),
            ),
            physics="extra pump leakage at low speed and high pressure",
            synth_default={"pump_low_speed_leakage_K": 8e-12},
            synth_range={"pump_low_speed_leakage_K": (5e-12, 1.5e-11)},
            magnitude="pump_low_speed_leakage_K",
        ),
        Effect(
            "drive_delay",
            "Servomotor",
            (
                _p(
                    "drive_delay_tau",
                    1e-3,
                    1e-4,
                    2e-2,
                    log=True,
                    starts=(1e-3, 5e-3),
                    unit="s",
                    off=1e-4,
                ),
            ),
            switch="use_drive_delay",
            physics="extra transport delay of the servo drive's speed command",
            synth_default={"drive_delay_tau": 4e-3},
            synth_range={"drive_delay_tau": (3e-3, 8e-3)},
            magnitude="drive_delay_tau",
            absorbed=_delay_into_tau_mech,
        ),
        Effect(
            "structural_compliance",
            "LoadBench",
            (
                _p(
                    "structural_compliance_k",
                    1e7,
                    3e6,
                    3e8,
                    log=True,
                    starts=(1e7, 5e7),
                    unit="N/m",
                    off=3e8,
                ),
                _p(
                    "structural_compliance_d",
                    2e3,
                    2e2,
                    2e4,
                    log=True,
                    starts=(2e3,),
                    unit="N.s/m",
                    tested=False,
                ),
            ),
            switch="use_structural_compliance",
            physics="spring-damper between piston and load/LVDT",
            synth_default={"structural_compliance_k": 1e7, "structural_compliance_d": 2e3},
            synth_range={
                "structural_compliance_k": (5e6, 2e7),
                "structural_compliance_d": (1e3, 3e3),
            },
            magnitude="structural_compliance_k",
            needs_load_mass=True,
        ),
        Effect(
            "torque_limit",
            "Servomotor",
            (_p("torque_limit_fraction", 1.0, 0.05, 1.0, starts=(0.3, 0.7)),),
            physics="motor current / torque saturation below nominal",
            synth_default={"torque_limit_fraction": 0.3},
            synth_range={"torque_limit_fraction": (0.25, 0.35)},
            magnitude="torque_limit_fraction",
            absorbed=_limit_into_i_max,
        ),
        Effect(
            "accumulator_dynamics",
            "Hydraulics",
            (
                _p(
                    "accumulator_dynamics_V_g0",
                    2.2e-4,
                    1e-6,
                    1e-3,
                    log=True,
                    starts=(2.2e-4, 1e-5),
                    unit="m3",
                    off=1e-3,
                ),
            ),
            switch="use_accumulator_dynamics",
            physics="gas-charged accumulator (Eq. 3.8) instead of a constant source",
            synth_default={"accumulator_dynamics_V_g0": 1e-5},
            synth_range={"accumulator_dynamics_V_g0": (5e-6, 2e-5)},
            magnitude="accumulator_dynamics_V_g0",
        ),
        Effect(
            "cylinder_leakage",
            "Hydraulics",
            (
                _p(
                    "cylinder_leakage_K",
                    0.0,
                    1e-14,
                    3e-11,
                    log=True,
                    starts=(1e-12, 5e-12),
                    unit="m3/(s.Pa)",
                ),
            ),
            physics="cross-piston leakage K_ilc",
            synth_default={"cylinder_leakage_K": 3e-12},
            synth_range={"cylinder_leakage_K": (2e-12, 6e-12)},
            magnitude="cylinder_leakage_K",
        ),
    ]
}

EFFECT_IDS = tuple(EFFECTS)


@dataclass(frozen=True)
class Uncertain:
    """A parameter the thesis leaves unknown or gives only roughly: the plausible range of
    a real rig (absolute, SI) and why.  Where it acts like a catalogue effect (the drive's
    delays and ``drive_delay``, ``beta`` and ``entrained_air``, ``I_max`` and
    ``torque_limit``) the range is the rig's normal spread; the effect is what lies beyond."""

    var: str
    lo: float
    hi: float
    log: bool
    unit: str
    reason: str


def calibration(project=None) -> list:
    """The calibration set: the whole uncertain-parameter table declared in the Modelica
    sources (``__EHA_uncertain`` annotations, eha_cosim.eha.uncertain,
    docs/uncertain-parameters.md)."""
    from ..eha.uncertain import uncertain_parameters

    return uncertain_parameters(project)


def uncertain_set(project=None) -> tuple[Uncertain, ...]:
    """The table as the diagnosis uses it: absolute plausible ranges, log or linear."""
    return tuple(
        Uncertain(p.name, p.lower, p.upper, p.log, p.unit, p.reason) for p in calibration(project)
    )


def effect(eid: str) -> Effect:
    from ..errors import InputError, suggest

    if eid not in EFFECTS:
        raise InputError(
            f"unknown effect '{eid}'{suggest(eid, EFFECTS)}; expected one of: {', '.join(EFFECTS)}"
        )
    return EFFECTS[eid]
