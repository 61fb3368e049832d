"""Decoupled calibration: each half of the EHA driven by the *measured* signals at its
cut, so that the uncertain set splits into two smaller, better-conditioned fits.

The co-simulation keeps the components apart, so a subset of them can run on its own
with the measured interface signals as its inputs (an equation-error start for the
coupled output-error fit):

- ``drive``: Controller and Servomotor (Servomotor alone in the open loop). The
  Controller reads the measured LVDT position, the Servomotor the measured command and
  the pump torque computed from the measured chamber pressures (Eq. 3.16,
  T_pump = D (p_a - p_b) / eta_mech); compared: the motor speed ``w``.
- ``load``: Hydraulics and LoadBench, the pump driven at the measured motor speed;
  compared: ``x``, ``p_a``, ``p_b``.

In the closed loop a parameter error of the drive moves the position, the position moves
the command, the command moves the drive: the coupled cost in twenty parameters has
valleys a local fit crawls along. Each half alone has no such loop. The halves' fits are
starts for the coupled calibration, never its result: the measured interface signals
carry noise and the rig's structural differences, which the coupled fit judges."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..scenario import Table
from .sim import SIM_VARIABLE, Simulator

__all__ = ["SUBSYSTEMS", "Subsystem", "SubsystemSimulator", "subsystems_for"]


@dataclass(frozen=True)
class Subsystem:
    name: str
    hosts: tuple[str, ...]  # the FMUs that run
    connections: tuple[str, ...]  # "A.y -> B.u" among them
    injected: tuple[tuple[str, str], ...]  # (FMU input, measured channel) at the cut
    compared: tuple[str, ...]  # measured channels the fit compares
    borrowed: tuple[str, ...] = ()  # parameters of a host not run (used at the cut)
    also_compared: tuple[str, ...] = ()  # ... and these where they are measured

    def owns(self, var: str) -> bool:
        """Whether parameter ``var`` ("FMU.name") acts in this subsystem."""
        return var.split(".", 1)[0] in self.hosts or var in self.borrowed


_DRIVE_CLOSED = Subsystem(
    "drive",
    ("Controller", "Servomotor"),
    ("Controller.u_cmd -> Servomotor.u_cmd",),
    (("Controller.x_ref", "x_ref"), ("Controller.x_meas", "x"), ("Servomotor.T_load", "T_pump")),
    ("w",),
    borrowed=("Hydraulics.eta_mech",),
)
_DRIVE_OPEN = Subsystem(
    "drive",
    ("Servomotor",),
    (),
    (("Servomotor.u_cmd", "u_cmd"), ("Servomotor.T_load", "T_pump")),
    ("w",),
    borrowed=("Hydraulics.eta_mech",),
)
_LOAD = Subsystem(
    "load",
    ("Hydraulics", "LoadBench"),
    (
        "Hydraulics.F_hyd -> LoadBench.F_hyd",
        "LoadBench.x -> Hydraulics.x",
        "LoadBench.v -> Hydraulics.v",
    ),
    (("Hydraulics.w", "w"),),
    ("x", "p_a", "p_b"),
    also_compared=("p_acc",),
)
#: the halves of each EHA system
SUBSYSTEMS = {"closed_loop": (_DRIVE_CLOSED, _LOAD), "open_loop": (_DRIVE_OPEN, _LOAD)}


def subsystems_for(scenario, channels) -> tuple[list[Subsystem], str]:
    """The halves that the measured ``channels`` can drive and judge, and why not all."""
    subs = SUBSYSTEMS.get(scenario.system)
    if not subs:
        return [], f"no decoupled halves for system '{scenario.system}'"
    have = set(channels)
    out, why = [], []
    for s in subs:
        need = {ch for _, ch in s.injected if ch != "T_pump"} | set(s.compared)
        if any(inj == "Servomotor.T_load" for inj, _ in s.injected):
            need |= {"p_a", "p_b"}
        missing = sorted(need - have)
        if missing:
            why.append(f"{s.name}: no measured {', '.join(missing)}")
        else:
            out.append(s)
    return out, "; ".join(why)


class SubsystemSimulator(Simulator):
    """Runs one half of the system with the measured signals at its cut; returns the
    half's compared channels on the measurement's grid (None when the run failed)."""

    def __init__(self, scenario, measured, sub: Subsystem, base_fmus=None):
        super().__init__(scenario, measured, base_fmus)
        self.sub = sub
        self.channels = [c for c in sub.compared + sub.also_compared if c in measured.signals]
        full = self.scenario
        try:
            fmus = {h: base_fmus.get(h) if base_fmus else None for h in sub.hosts}
            fmus = {h: p or full.fmu_path(h) for h, p in fmus.items()}
        except (KeyError, ValueError) as e:
            raise InputError(f"decoupled {sub.name}: {e}") from None
        self._displacement = _hydraulics_value(full, base_fmus, "D")
        self._eta_nominal = _hydraulics_value(full, base_fmus, "eta_mech")
        params = {k: v for k, v in full.parameters.items() if k.split(".", 1)[0] in sub.hosts}
        inputs = {k: v for k, v in full.inputs.items() if k.split(".", 1)[0] in sub.hosts}
        self._base = dataclasses.replace(
            full,
            fmus=fmus,
            connections=list(sub.connections),
            parameters=params,
            inputs=inputs,
            record=[SIM_VARIABLE[c] for c in self.channels],
            master=dataclasses.replace(
                full.master,
                step_multiples={
                    k: v for k, v in full.master.step_multiples.items() if k in sub.hosts
                },
            ),
        )
        t, sig = measured.time, measured.signals
        self._cut = {}
        for var, ch in sub.injected:
            if ch == "T_pump":
                self._dp = np.asarray(sig["p_a"], float) - np.asarray(sig["p_b"], float)
                continue
            # sampled physical signals, not held commands: linear between the samples
            # (a hold would lag the pump flow by half a sample and the position drift)
            self._cut[var] = Table(t, np.asarray(sig[ch], float), source="measured", column=ch)

    def run(self, parameters=None, fmus=None, full=False):
        params = dict(parameters or {})
        eta = float(params.pop("Hydraulics.eta_mech", self._eta_nominal))
        inputs = dict(self._base.inputs)
        inputs.update(self._cut)
        if any(var == "Servomotor.T_load" for var, _ in self.sub.injected):
            # thesis Eq. 3.16: pump shaft torque [N.m] = D [m3/rad] * (p_a - p_b) [Pa] / eta_mech
            inputs["Servomotor.T_load"] = Table(
                self.measured.time,
                self._displacement * self._dp / eta,
                source="measured",
                column="p_a - p_b",
            )
        params = {k: v for k, v in params.items() if self.sub.owns(k)}
        over = {k: v for k, v in (fmus or {}).items() if k in self.sub.hosts}
        saved, self.scenario = self.scenario, dataclasses.replace(self._base, inputs=inputs)
        try:
            return super().run(params, over, full)
        finally:
            self.scenario = saved


def _hydraulics_value(scenario, base_fmus, name) -> float:
    from fmpy import read_model_description

    var = f"Hydraulics.{name}"
    if var in scenario.parameters:
        return float(scenario.parameters[var])
    path = (base_fmus or {}).get("Hydraulics") or scenario.fmu_path("Hydraulics")
    for v in read_model_description(str(path)).modelVariables:
        if v.name == name and v.start is not None:
            return float(v.start)
    raise InputError(f"the Hydraulics FMU has no start value for '{name}'", str(path))
