"""Standard channel names and the known units of the FMU boundary variables (design.md)."""

from __future__ import annotations

__all__ = ["STANDARD_CHANNELS", "CHANNEL_SI_UNITS", "CHANNEL_DISPLAY_UNITS", "CHANNEL_VARIABLES",
           "VARIABLE_UNITS", "channel_for_variable", "variables_for_channel", "unit_of"]

#: the measured-data channels, in the order they are written
STANDARD_CHANNELS = ("time", "x_ref", "x", "v", "u_cmd", "w", "i", "p_a", "p_b", "p_acc",
                     "T_ext", "F_ex")

#: SI unit (dimension) of each standard channel
CHANNEL_SI_UNITS = {"time": "s", "x_ref": "m", "x": "m", "v": "m/s", "u_cmd": "V",
                    "w": "rad/s", "i": "A", "p_a": "Pa", "p_b": "Pa", "p_acc": "Pa",
                    "T_ext": "N.m", "F_ex": "N"}

#: the units results are written in (what the thesis's plots and sensors use)
CHANNEL_DISPLAY_UNITS = {"time": "s", "x_ref": "mm", "x": "mm", "v": "mm/s", "u_cmd": "V",
                         "w": "rpm", "i": "A", "p_a": "bar", "p_b": "bar", "p_acc": "bar",
                         "T_ext": "N.m", "F_ex": "N"}

#: FMU variables that a channel stands for, first = preferred ("x" is the LVDT reading)
CHANNEL_VARIABLES = {
    "x_ref": ("Controller.x_ref",),
    "x": ("LoadBench.x_lvdt", "LoadBench.x", "Controller.x_meas"),
    "v": ("LoadBench.v",),
    "u_cmd": ("Controller.u_cmd", "Servomotor.u_cmd"),
    "w": ("Servomotor.w", "Hydraulics.w"),
    "i": ("Servomotor.i",),
    "p_a": ("Hydraulics.p_a",),
    "p_b": ("Hydraulics.p_b",),
    "p_acc": ("Hydraulics.p_acc",),
    "T_ext": ("LoadBench.T_ext",),
    "F_ex": ("LoadBench.F_ex",),
}

#: SI units of the FMU boundary variables and key parameters named in design.md
VARIABLE_UNITS = {
    "Controller.x_ref": "m", "Controller.x_meas": "m", "Controller.u_cmd": "V",
    "Controller.Kp": "rad/s/m", "Controller.w_max": "rad/s", "Controller.Ts": "s",
    "Servomotor.u_cmd": "V", "Servomotor.T_load": "N.m", "Servomotor.w": "rad/s",
    "Servomotor.i": "A", "Servomotor.T_m": "N.m", "Servomotor.R": "Ohm", "Servomotor.L": "H",
    "Servomotor.J": "kg.m2", "Servomotor.V_supply": "V", "Servomotor.I_max": "A",
    "Hydraulics.w": "rad/s", "Hydraulics.x": "m", "Hydraulics.v": "m/s",
    "Hydraulics.p_a": "Pa", "Hydraulics.p_b": "Pa", "Hydraulics.p_acc": "Pa",
    "Hydraulics.F_hyd": "N", "Hydraulics.T_pump": "N.m", "Hydraulics.Q_a": "m3/s",
    "Hydraulics.Q_b": "m3/s", "Hydraulics.Q_leak_int": "m3/s", "Hydraulics.Q_leak_ext": "m3/s",
    "Hydraulics.A": "m2", "Hydraulics.D": "m3/rad", "Hydraulics.beta": "Pa",
    "Hydraulics.V_dead": "m3", "Hydraulics.K_elp": "m3/s/Pa", "Hydraulics.p_cv": "Pa",
    "Hydraulics.p_relief": "Pa",
    "LoadBench.F_hyd": "N", "LoadBench.T_ext": "N.m", "LoadBench.x": "m",
    "LoadBench.x_lvdt": "m", "LoadBench.v": "m/s", "LoadBench.F_ex": "N",
    "LoadBench.F_fric": "N", "LoadBench.M_piston": "kg", "LoadBench.J_load": "kg.m2",
    "LoadBench.r_arm": "m", "LoadBench.K_vp": "N.s/m", "LoadBench.F_bk": "N",
}

_VAR_TO_CHANNEL = {}
for _ch, _vars in CHANNEL_VARIABLES.items():
    for _v in _vars:
        _VAR_TO_CHANNEL.setdefault(_v, _ch)


def channel_for_variable(name: str) -> str | None:
    """``'LoadBench.x_lvdt'`` -> ``'x'``; None when it is no standard channel."""
    return _VAR_TO_CHANNEL.get(name)


def variables_for_channel(channel: str) -> tuple[str, ...]:
    return CHANNEL_VARIABLES.get(channel, ())


def unit_of(name: str, extra: dict | None = None) -> str | None:
    """SI unit of a channel or variable name when known (``extra`` first)."""
    if extra and name in extra:
        return extra[name]
    if name in CHANNEL_SI_UNITS:
        return CHANNEL_SI_UNITS[name]
    return VARIABLE_UNITS.get(name)
