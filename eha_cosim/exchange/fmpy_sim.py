"""One FMU (the monolithic ClosedLoop/OpenLoop, or a container FMU) under ``fmpy.simulate_fmu``.

    from eha_cosim.exchange.fmpy_sim import simulate_scenario_fmpy
    res = simulate_scenario_fmpy("scenarios/step_inertia.yaml")   # ClosedLoop.fmu

The scenario's signals are sampled on the communication grid ``t_k = t0 + k*h`` and
given to fmpy as an input table: fmpy sets inputs at each communication point to the
table value there (exact at the table points), which is what our master does (value at
``t_k`` held over ``[t_k, t_k+1]``). Parameters become ``start_values``; names go through
the system's name map, so the scenario's ``LoadBench.J_load`` reaches
``loadBench.J_load`` of the system FMU.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from .libcosim import ToolResult

if TYPE_CHECKING:
    from ..master import SystemDescription
    from ..scenario import Scenario

__all__ = ["simulate_fmu_fmpy", "simulate_scenario_fmpy"]


def _fmpy_version():
    import fmpy

    return f"fmpy {fmpy.__version__}"


def simulate_fmu_fmpy(
    sysd: SystemDescription,
    *,
    step: float,
    stop_time: float,
    start_time: float = 0.0,
    parameters: Mapping[str, float | int | bool | str] | None = None,
    inputs: Mapping[str, Callable[[float], float] | float] | None = None,
    record: Iterable[str] | None = None,
) -> ToolResult:
    """Run the one FMU of ``sysd`` (a ``monolithic(...)``-style system with a name map)
    with ``fmpy.simulate_fmu``; ``record`` are scenario names."""
    import fmpy

    if len(sysd.fmus) != 1:
        raise ValueError("simulate_fmu_fmpy: expected a one-FMU system")
    fmu_name, path = next(iter(sysd.fmus.items()))
    n = int(math.ceil((stop_time - start_time) / step - 1e-9))
    grid = start_time + np.arange(n + 1) * step
    start_values = {}
    for k, v in (parameters or {}).items():
        f, var, mv = sysd.check_name(k, "parameter")
        start_values[var] = v
    sig = None
    if inputs:
        cols = [("time", np.float64)]
        vals = [grid]
        for k, fn in inputs.items():
            f, var, mv = sysd.check_name(k, "input")
            y = np.array([float(fn(t)) if callable(fn) else float(fn) for t in grid])
            cols.append((var, np.float64))
            vals.append(y)
        sig = np.zeros(len(grid), dtype=cols)
        for (name, _), y in zip(cols, vals):
            sig[name] = y
    rec = []
    for k in record or []:
        f, var = sysd.resolve(k)
        rec.append((k, var))
    out = fmpy.simulate_fmu(
        str(path),
        start_time=start_time,
        stop_time=stop_time,
        output_interval=step,
        start_values=start_values,
        input=sig,
        output=[v for _, v in rec] or None,
        fmi_type="CoSimulation",
        validate=False,
    )
    names = set(out.dtype.names)
    data = {k: np.asarray(out[v], float) for k, v in rec if v in names}
    return ToolResult(np.asarray(out["time"], float), data, tool=_fmpy_version() + " simulate_fmu")


def simulate_scenario_fmpy(
    scenario: Scenario | str | os.PathLike[str],
    *,
    fmu: str | os.PathLike[str] | None = None,
    stop_time: float | None = None,
) -> ToolResult:
    """A scenario on its monolithic system FMU (``ClosedLoop.fmu`` / ``OpenLoop.fmu``, or
    ``fmu``), with the step the runner uses for it; records what the runner records."""
    from ..runner import load_scenario
    from ..runner.core import DEFAULT_STEP, STANDARD_RECORD, build_system
    from ..scenario import Scenario

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    overrides = None
    if fmu is not None:
        from ..runner.core import MONOLITHIC_MODEL

        overrides = {MONOLITHIC_MODEL.get(sc.system, sc.system.split(":")[-1]): fmu}
    sysd = build_system(sc, monolithic=True, fmu_overrides=overrides)
    step = float(sc.master.step) if sc.master.step is not None else DEFAULT_STEP
    record = []
    for k in [*sc.inputs, *STANDARD_RECORD, *sc.record]:
        if k in record:
            continue
        try:
            f, v = sysd.resolve(k)
        except Exception:
            continue
        if v in sysd.info(f).variables:
            record.append(k)
    return simulate_fmu_fmpy(
        sysd,
        step=step,
        stop_time=stop_time or sc.stop_time,
        start_time=sc.start_time,
        parameters=dict(sc.parameters),
        inputs=dict(sc.inputs),
        record=record,
    )
