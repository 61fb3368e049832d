"""Run a scenario driven by the *measured* inputs and compare it with the measurement."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..eha import CHANNELS as EHA_CHANNELS
from ..errors import InputError
from ..scenario import HeldTable

__all__ = ["CHANNELS", "Simulator", "load_measured", "scenario_inputs_from"]

#: compared channels: position (LVDT), motor speed, chamber pressures, and the inner
#: circuit's pressure at the accumulator outlet (the rig's fifth, 0-10 bar transmitter)
#: where it is measured; the load pressure p_a - p_b is derived for the regime analysis
CHANNELS = ("x", "w", "p_a", "p_b", "p_acc")
SIM_VARIABLE = {
    "x": "LoadBench.x_lvdt",
    "w": "Servomotor.w",
    "p_a": "Hydraulics.p_a",
    "p_b": "Hydraulics.p_b",
    "v": "LoadBench.v",
    "x_ref": "Controller.x_ref",
    "T_ext": "LoadBench.T_ext",
    "u_cmd": "Servomotor.u_cmd",
    "p_acc": "Hydraulics.p_acc",
}
#: the measured inputs each system needs (and an optional one)
INPUTS = {
    "closed_loop": (("x_ref", "Controller.x_ref"),),
    "open_loop": (("u_cmd", "Servomotor.u_cmd"),),
}
OPTIONAL_INPUTS = (("T_ext", "LoadBench.T_ext"),)


def load_measured(path, system: str):
    """Read a measured-data CSV; the inputs the system needs and at least one compared
    channel are required (clear errors from the CSV reader otherwise)."""
    from ..results.csvio import read_csv

    need = [ch for ch, _ in INPUTS.get(system, ())]
    res = read_csv(path, required=need, channels=EHA_CHANNELS)
    if not any(ch in res.signals for ch in CHANNELS):
        raise InputError(
            f"no measured output channel to compare: expected at least one of "
            f"{', '.join(CHANNELS)} (columns: {', '.join(res.signals)})",
            str(path),
            1,
        )
    if res.time.size < 20:
        raise InputError(f"only {res.time.size} samples: too few to diagnose", str(path))
    return res


def scenario_inputs_from(scenario, measured):
    """The scenario with its inputs replaced by the measured ones (tables) and its
    time span cut to the measurement; returns (scenario, notes)."""
    system = scenario.system.split(":", 1)[-1]
    system = {"ClosedLoop": "closed_loop", "OpenLoop": "open_loop"}.get(system, system)
    inputs = dict(scenario.inputs)
    notes = []
    for ch, var in INPUTS.get(system, ()) + OPTIONAL_INPUTS:
        if ch in measured.signals:
            inputs[var] = HeldTable(
                measured.time, measured.signals[ch], source="measured", column=ch
            )
        elif var in inputs:
            notes.append(f"no measured '{ch}': the scenario's {var} signal is used")
    # an open-loop scenario has no controller reference
    t0 = max(scenario.start_time, float(measured.time[0]))
    t1 = min(scenario.stop_time, float(measured.time[-1]))
    if t1 <= t0:
        raise InputError(
            f"the measurement ({measured.time[0]:g}..{measured.time[-1]:g} s) does "
            f"not overlap the scenario ({scenario.start_time:g}..{scenario.stop_time:g} s)"
        )
    sc = dataclasses.replace(
        scenario, inputs=inputs, checks=[], start_time=scenario.start_time, stop_time=t1, record=[]
    )
    return sc, notes


class Simulator:
    """Runs the co-simulation of ``scenario`` with the measured inputs and returns the
    compared channels on the measurement's time grid."""

    def __init__(self, scenario, measured, base_fmus: dict | None = None):
        self.scenario, self.notes = scenario_inputs_from(scenario, measured)
        self.measured = measured
        t = measured.time
        self.mask = (t >= self.scenario.start_time) & (t <= self.scenario.stop_time)
        self.t = t[self.mask]
        self.base_fmus = dict(base_fmus or {})
        self.channels = [c for c in CHANNELS if c in measured.signals]
        self.runs = 0

    def measured_channels(self) -> dict[str, np.ndarray]:
        out = {c: self.measured.signals[c][self.mask] for c in self.channels}
        for c in ("x_ref", "T_ext", "u_cmd", "v"):
            if c in self.measured.signals:
                out[c] = self.measured.signals[c][self.mask]
        return out

    def run(self, parameters: dict | None = None, fmus: dict | None = None, full=False):
        """{channel: array on self.t} (plus v, p_acc), or None when the run failed."""
        from ..runner import run_scenario

        over = dict(self.base_fmus)
        over.update(fmus or {})
        self.runs += 1
        try:
            out = run_scenario(
                self.scenario,
                parameters=dict(parameters or {}),
                fmu_overrides=over,
                write_files=False,
                plots=False,
            )
        except InputError:
            raise
        except Exception:  # a solver failure at an extreme parameter: a bad point
            return None
        res = out.result
        if not out.complete or res.time.size < 2:
            return None
        sim = {}
        for ch in dict.fromkeys([*self.channels, "v", "p_acc"]):
            var = SIM_VARIABLE[ch]
            if var in res.signals:
                y = np.interp(self.t, res.time, res.signals[var])
                if not np.all(np.isfinite(y)):
                    return None
                sim[ch] = y
        if full:
            return sim, out
        return sim
