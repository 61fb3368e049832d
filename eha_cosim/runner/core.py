"""Run one scenario: YAML -> master -> Result, checks, summary, files.

    from eha_cosim.runner import run_scenario
    out = run_scenario("scenarios/step_inertia.yaml")       # writes nothing
    out.status, out.complete, out.summary["checks"]
    sc = load_scenario("scenarios/step_inertia.yaml")
    run_scenario(sc, default_out_dir(sc))     # out/step_inertia/cosim/, as the CLI does

What happens, in order:

1. the scenario is loaded (:func:`eha_cosim.scenario.load_scenario`) unless a
   :class:`~eha_cosim.scenario.Scenario` is given;
2. its ``system`` is mapped onto the master's built-in systems: ``closed_loop`` /
   ``open_loop`` (the component FMUs, from the scenario's ``fmus``, ``fmu_overrides`` or
   the project's ``fmus/``), or with ``monolithic=True`` (or ``system:
   monolithic:<Model>``) the one system FMU (``ClosedLoop.fmu`` / ``OpenLoop.fmu``)
   addressed with the same ``FMU.var`` names through the master's name map;
3. every name the scenario uses (parameters, inputs, record, check signals and
   references) is checked against the modelDescriptions with
   :func:`~eha_cosim.scenario.validate_variables` and the master's own causality and
   connection checks; a bad name is an :class:`~eha_cosim.errors.InputError` at the
   scenario's file, line and key;
4. the master runs (:class:`~eha_cosim.master.CoSimulation`) with the scenario's
   settings or the defaults below; input signals are evaluated on the whole time grid
   at once (they are vectorised);
5. the checks are evaluated (:func:`~eha_cosim.results.metrics.evaluate_check`), a set
   of standard metrics is computed, and — only when an ``out_dir`` is given —
   ``result.csv``, ``result.mat``, the PNG plots and, last, ``summary.json`` are written
   atomically into it (a folder claimed for this scenario and mode:
   :func:`eha_cosim.paths.claim_output_dir`).

A run that stops early (the master reports ``diverged`` or ``error``) is not an
exception: the outcome holds the data up to that point, ``status`` says why, every check
is marked ``incomplete`` (not passed, not acceptable), and the files are written with
``"complete": false``.  Bad input (names, units, settings the master cannot honour) is an
exception: :class:`InputError` (``MasterError`` derives from it).

Defaults (when the scenario's ``master`` section does not say):

* algorithm Gauss–Seidel;
* macro step :data:`DEFAULT_STEP` (2e-4 s; defined in eha_cosim.master, measured in
  docs/coupling.md);
* the Controller stepped every ``round(Ts / step)`` macro steps (5 at 2e-4 s: its
  1 kHz sampling; the FMU samples internally too, so any multiple that divides Ts is
  exact) unless the algorithm varies the step;
* input extrapolation 0 (hold);
* divergence bounds :data:`eha_cosim.eha.BOUNDS` (500 bar, 1 m/s, 2000 rad/s, 1 m).
"""

from __future__ import annotations

import contextlib
import os
import signal
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from .. import eha
from ..eha import MONOLITHIC_EXTRA_INSTANCES, MONOLITHIC_MODEL, STANDARD_RECORD
from ..errors import InputError
from ..results.channels import NO_CHANNELS
from ..results.result import Result

if TYPE_CHECKING:
    import argparse

    from ..scenario import Scenario

__all__ = [
    "RunOutcome",
    "run_scenario",
    "run_options",
    "load_scenario",
    "build_system",
    "DEFAULT_STEP",
    "DEFAULT_ALGORITHM",
    "DEFAULT_BOUNDS",
    "STANDARD_RECORD",
    "default_out_dir",
    "MODES",
    "parse_assignment",
    "load_parameters_file",
]

from ..master import SystemDescription  # noqa: E402
from ..master.cosim import DEFAULT_STEP  # noqa: E402  (the one place: docs/coupling.md)

DEFAULT_ALGORITHM = "gauss-seidel"

#: the EHA's divergence bounds (one definition: eha_cosim.eha.bounds)
DEFAULT_BOUNDS = eha.BOUNDS

_PLOT_FILES = ("position.png", "speed.png", "pressures.png", "bode.png", "checks.png")


@dataclass
class RunOutcome:
    """What :func:`run_scenario` returns.

    result:  :class:`~eha_cosim.results.Result` in SI, signals keyed by the scenario's
             ``FMU.var`` names (the driven inputs included); ``result.meta`` has
             ``complete``, ``status``, ``message``, ``failure``.
    checks:  one dict per scenario check (:func:`evaluate_check`: value, limit, passed,
             status ``pass``/``fail``/``known_miss``/``unexpected_pass``/``incomplete``, ok).
    summary: what ``summary.json`` holds (also when no files are written).
    status:  ``"ok"``, ``"terminated"`` (an FMU asked to stop: complete), ``"diverged"`` or
             ``"error"`` (the master's verdict).
    out_dir: the directory written, or None.
    """

    result: Result
    checks: list[dict]
    summary: dict
    status: str
    out_dir: Path | None = None
    scenario: Any = None
    cosim: Any = field(default=None, repr=False)

    @property
    def complete(self) -> bool:
        return self.status in ("ok", "terminated")

    @property
    def ok(self) -> bool:
        """Complete and every check acceptable (passed, or failed as a declared known miss)."""
        return self.complete and all(c.get("ok") for c in self.checks)

    @property
    def failed_checks(self) -> list[dict]:
        return [c for c in self.checks if not c.get("ok")]


def load_scenario(path: str | os.PathLike[str], *, check_files: bool = True) -> Scenario:
    """A scenario file, validated against the EHA's systems and the units that the
    modelDescriptions of its project's FMUs declare."""
    from ..paths import find_project
    from ..scenario import load_scenario as load_generic

    return load_generic(
        path,
        systems=(*eha.SYSTEMS, "monolithic:*"),
        variable_units=eha.variable_units(find_project(path).fmus),
        check_files=check_files,
    )


#: the output sub-folder of each way of running a scenario: they never share files
MODES = ("cosim", "monolithic", "ssp")


def default_out_dir(scenario: Scenario, mode: str = "cosim") -> Path:
    """``<project>/out/<scenario name>/<mode>/``: the project of the scenario's file
    (:func:`eha_cosim.paths.find_project`), one folder per mode (:data:`MODES`)."""
    from ..paths import find_project

    if mode not in MODES:
        raise ValueError(f"mode {mode!r}: expected one of {', '.join(MODES)}")
    return find_project(scenario.path).out / scenario.name / mode


def output_owner(scenario, mode: str) -> str:
    """The owner an output folder of this scenario and mode is claimed for."""
    return f"run {scenario.name} {mode}"


# ---------------------------------------------------------------------------------------
# the system


def _fmu_file(scenario, name: str, fmu_overrides: Mapping | None) -> Path:
    if fmu_overrides and name in fmu_overrides:
        return Path(fmu_overrides[name])
    return Path(scenario.fmu_path(name))


def build_system(
    scenario: Scenario, *, monolithic: bool = False, fmu_overrides: Mapping | None = None
) -> SystemDescription:
    """The master's :class:`SystemDescription` for ``scenario`` (validated).

    ``closed_loop``/``open_loop``: the four/three component FMUs; ``monolithic=True`` or
    ``system: monolithic:<Model>``: the one FMU ``<Model>.fmu`` (``ClosedLoop`` /
    ``OpenLoop`` for the two loops) behind the master's name map.  A missing FMU file is
    an :class:`InputError` that says how to build it."""
    system = scenario.system
    model = None
    if scenario.generic:
        # a system of any FMUs (system: {components, connections}): nothing EHA applies
        for n, p in scenario.fmus.items():
            _need(scenario, n, Path(p))
        sysd = SystemDescription(
            {n: _fmu_file(scenario, n, fmu_overrides) for n in scenario.fmus},
            scenario.connections,
            name=scenario.name,
        )
        try:
            sysd.validate()
        except InputError as e:
            raise scenario.error(
                "system", f"system of scenario '{scenario.name}': {e.message}"
            ) from None
        return sysd
    if system.startswith("monolithic:"):
        model = system.split(":", 1)[1]
    elif monolithic:
        model = MONOLITHIC_MODEL.get(system)
        if model is None:
            raise scenario.error(
                "system",
                f"no monolithic system FMU for system '{system}'; "
                f"expected one of: {', '.join(MONOLITHIC_MODEL)}",
            )
    if model is not None:
        path = _fmu_file(scenario, model, fmu_overrides)
        _need(scenario, model, path)
        sysd = eha.monolithic(
            path, instances={**eha.INSTANCES, **MONOLITHIC_EXTRA_INSTANCES.get(model, {})}
        )
    else:
        if system == "closed_loop":
            names, conns = eha.COMPONENTS, eha.CLOSED_LOOP_CONNECTIONS
        elif system == "open_loop":
            names, conns = eha.COMPONENTS[1:], eha.OPEN_LOOP_CONNECTIONS
        else:  # pragma: no cover - load_scenario only admits the systems above
            raise scenario.error("system", f"unknown system '{system}'")
        fmus = {}
        for n in names:
            fmus[n] = _fmu_file(scenario, n, fmu_overrides)
            _need(scenario, n, fmus[n])
        extra = set(scenario.fmus) - set(names)
        if extra:
            n = sorted(extra)[0]
            raise scenario.error(
                f"fmus.{n}", f"system '{system}' has no FMU '{n}'; its FMUs: {', '.join(names)}"
            )
        sysd = SystemDescription(
            fmus,
            conns,
            name=system,
            power_ports=eha.POWER_PORTS,
            step=DEFAULT_STEP,
            bounds=eha.BOUNDS,
        )
    try:
        sysd.validate()
    except InputError as e:
        raise scenario.error("system", f"system '{system}': {e.message}") from None
    return sysd


def _need(scenario, name: str, path: Path) -> None:
    if not Path(path).is_file():
        hint = " (build the FMUs with 'eha-cosim build')" if name not in scenario.fmus else ""
        key = f"fmus.{name}" if name in scenario.fmus else "system"
        raise scenario.error(key, f"FMU '{name}': file not found: {path}{hint}")


def _component_variables(sysd):
    """({scenario FMU name: {variable names}}, {FMU: {variable: causality}}) as the scenario
    sees the system (through the name map for a monolithic FMU)."""
    if not sysd.monolithic:
        variables, causality = {}, {}
        for f in sysd.fmus:
            info = sysd.info(f)
            variables[f] = set(info.variables)
            causality[f] = {n: v.causality for n, v in info.variables.items()}
        return variables, causality
    only = next(iter(sysd.fmus))
    info = sysd.info(only)
    variables, causality = {}, {}
    for ext, target in sysd.name_map.items():
        if ext.endswith("."):
            comp = ext[:-1]
            prefix = target[len(only) + 1 :]
            names = {n[len(prefix) :] for n in info.variables if n.startswith(prefix)}
            variables.setdefault(comp, set()).update(names)
            causality.setdefault(comp, {}).update(
                {
                    n[len(prefix) :]: v.causality
                    for n, v in info.variables.items()
                    if n.startswith(prefix)
                }
            )
    for ext, target in sysd.name_map.items():
        if not ext.endswith("."):
            comp, var = ext.split(".", 1)
            mv = info.variables.get(target[len(only) + 1 :])
            if mv is not None:
                variables.setdefault(comp, set()).add(var)
                causality.setdefault(comp, {})[var] = mv.causality
    return variables, causality


def _exists(sysd, name: str) -> bool:
    try:
        f, v = sysd.resolve(name)
    except InputError:
        return False
    return v in sysd.info(f).variables


def _signal_variable(sysd, name: str) -> str | None:
    """A check's signal or reference as a recordable ``FMU.var`` (channel names map to
    the first of their variables the system has), or None."""
    if "." in name:
        return name if _exists(sysd, name) else None
    for v in eha.CHANNELS.variables_for_channel(name):
        if _exists(sysd, v):
            return v
    return None


def _validate(scenario, sysd, param_overrides: Mapping) -> list[str]:
    """Check every name against the FMUs; return the record list."""
    from ..scenario import validate_variables

    variables, causality = _component_variables(sysd)
    validate_variables(scenario, variables, causality)

    def master_check(key, name, role):
        try:
            sysd.check_name(name, role)
        except InputError as e:
            raise scenario.error(key, e.message) from None

    for n in scenario.parameters:
        master_check(f"parameters.{n}", n, "parameter")
    for n in scenario.inputs:
        master_check(f"inputs.{n}", n, "input")
    for n in scenario.record:
        master_check(f"record.{n}", n, "record")
    for n in param_overrides:
        comp, _, var = n.partition(".")
        if comp not in variables or var not in variables[comp]:
            from ..errors import suggest

            known = [f"{c}.{v}" for c in variables for v in variables[c]]
            raise InputError(f"no such parameter in system '{sysd.name}'{suggest(n, known)}", key=n)
        try:
            sysd.check_name(n, "parameter")
        except InputError as e:
            raise InputError(e.message, key=n) from None
    if scenario.generic and not scenario.record and not scenario.checks:
        return None  # the master's default: every output of a small system
    record = list(scenario.inputs)
    for n in scenario.record:
        if n not in record:
            record.append(n)
    for chk in scenario.checks:
        names = [("signal", chk.signal)]
        if isinstance(chk.options.get("reference"), str):
            names.append(("reference", chk.options["reference"]))
        for what, n in names:
            v = _signal_variable(sysd, n)
            if v is None:
                raise chk.error(
                    f"{what} '{n}': the system '{sysd.name}' has no such variable "
                    f"(expected 'FMU.var' or a channel name such as 'x', 'p_a')"
                )
            if v not in record:
                record.append(v)
    for n in () if scenario.generic else STANDARD_RECORD:
        if n == "Servomotor.u_cmd" and _exists(sysd, "Controller.u_cmd"):
            continue  # the same value as Controller.u_cmd in the closed loop
        if n not in record and _exists(sysd, n):
            record.append(n)
    return record


# ---------------------------------------------------------------------------------------
# parameters and master settings


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"LoadBench.J_load=0.32 kg.m2"`` -> ``("LoadBench.J_load", 0.32)`` (SI; the
    dimension is checked where the variable's unit is known; ``true``/``false`` are
    booleans, a plain integer stays an integer)."""
    from ..units import parse_quantity

    if "=" not in text:
        raise InputError(f"expected FMU.var=VALUE, got {text!r}", key="--set")
    name, value = (s.strip() for s in text.split("=", 1))
    if "." not in name or not value:
        raise InputError(f"expected FMU.var=VALUE, got {text!r}", key="--set")
    low = value.lower()
    if low in ("true", "false"):
        return name, low == "true"
    try:
        return name, int(value)
    except ValueError:
        pass
    unit = eha.variable_units().get(name)
    try:
        return name, parse_quantity(value, unit, key=name)
    except InputError:
        if unit is not None:
            raise
        # text, for a String variable of a foreign FMU ('"two words"' keeps its spaces)
        return name, value[1:-1] if len(value) > 1 and value[0] == value[-1] == '"' else value


def load_parameters_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A parameters file (``eha-cosim run S.yaml --parameters P.yaml``; ``eha-cosim identify``
    writes one)::

        parameters:
          Servomotor.Kp_w: 0.73          # SI, or a quantity with its unit
          Hydraulics.V_dead: 12 ml

    Returns ``{"FMU.var": value}`` for ``run_scenario(parameters=...)``."""
    import yaml

    from ..errors import read_input_file

    name, raw = read_input_file(path, "a parameters YAML file", 1 << 20)
    try:
        data = yaml.safe_load(raw)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise InputError(
            f"not valid YAML: {getattr(e, 'problem', e)}",
            name,
            None if mark is None else mark.line + 1,
        ) from None
    if (
        not isinstance(data, dict)
        or set(data) != {"parameters"}
        or not isinstance(data["parameters"], dict)
    ):
        raise InputError("expected one mapping 'parameters: {FMU.var: value, ...}'", name)
    out = {}
    for k, v in data["parameters"].items():
        if not isinstance(k, str) or "." not in k:
            raise InputError("expected a name FMU.var", name, key=str(k))
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise InputError("expected a number or a quantity such as '12 ml'", name, key=k)
        out[k] = v
    return out


def _convert_overrides(parameters: Mapping | None) -> dict:
    from ..units import parse_quantity

    out = {}
    units = eha.variable_units() if parameters else {}
    for k, v in (parameters or {}).items():
        if isinstance(v, str):
            low = v.strip().lower()
            if low in ("true", "false"):
                v = low == "true"
            else:
                try:
                    v = parse_quantity(v, units.get(k), key=k)
                except InputError:
                    if units.get(k) is not None:
                        raise  # else text: the master checks it against the variable's type
        out[str(k)] = v
    return out


def _controller_period(sysd, params: Mapping) -> float | None:
    if "Controller.Ts" in params:
        return float(params["Controller.Ts"])
    if "Controller" not in sysd.fmus:
        return None
    mv = sysd.info("Controller").variables.get("Ts")
    try:
        return float(mv.start) if mv is not None and mv.start is not None else None
    except (TypeError, ValueError):
        return None


def master_settings(scenario, sysd, params: Mapping) -> dict:
    """The settings the master gets (defaults filled in), as plain data."""
    m = scenario.master
    # a system of any FMUs: the master takes the smallest DefaultExperiment stepSize
    step = float(m.step) if m.step is not None else (None if scenario.generic else DEFAULT_STEP)
    algo = m.algorithm or DEFAULT_ALGORITHM
    notes = []
    multiples = dict(m.step_multiples)
    if sysd.monolithic:
        if multiples:
            notes.append(f"step_multiples {multiples} ignored: one monolithic FMU")
        multiples = {}
    elif (
        not multiples
        and not scenario.generic
        and "Controller" in sysd.fmus
        and step
        and algo != "adaptive-gauss-seidel"
        and not (algo == "iterative" and m.adaptive)
    ):
        ts = _controller_period(sysd, params)
        if ts and ts >= step * (1 - 1e-9):  # also at ts = step: a sampled Controller
            k = ts / step
            if abs(k - round(k)) < 1e-9 * k:
                multiples = {"Controller": int(round(k))}
    for f in multiples:
        if f not in sysd.fmus:
            raise scenario.error(
                f"master.step_multiples.{f}",
                f"system '{sysd.name}' has no FMU '{f}' (FMUs: {', '.join(sysd.fmus)})",
            )
    options = {}
    if algo == "iterative":
        options = {
            "tolerance": m.tolerance,
            "max_iterations": m.max_iterations,
            "adaptive": m.adaptive,
            "h_min": m.step_min,
            "h_max": m.step_max,
        }
    elif algo in ("jacobi", "gauss-seidel"):
        if m.order is not None or m.energy_correction:
            options = {"order": m.order, "energy_correction": m.energy_correction}
    elif algo == "adaptive-gauss-seidel":
        options = {
            "order": m.order,
            "energy_correction": m.energy_correction,
            "h_min": m.step_min,
            "h_max": m.step_max,
        }
    return {
        "algorithm": algo,
        "step": step,
        "step_multiples": multiples,
        "extrapolation": int(m.extrapolation),
        "algorithm_options": options,
        "defaults_used": [
            k
            for k in ("algorithm", "step", "step_multiples")
            if scenario.lines.get(f"master.{k}") is None
        ],
        "notes": notes,
    }


# ---------------------------------------------------------------------------------------
# metrics for the summary


def standard_metrics(scenario, result: Result) -> dict:
    """Metrics worth seeing for every run of this kind of scenario (None where they
    cannot be computed): step metrics for a position step, speeds and pressures, the
    frequency response for a chirp."""
    from ..results.metrics import MetricError, compute_metric
    from ..scenario.signals import Chirp, Step

    out: dict[str, Any] = {}

    def put(key, metric, **spec):
        try:
            out[key] = float(compute_metric(metric, result, spec))
        except (MetricError, InputError, ValueError, FloatingPointError):
            out[key] = None

    if result.time.size < 3:
        return out
    x = "x" if "x" in result else None
    ref = scenario.inputs.get("Controller.x_ref")
    if x and isinstance(ref, Step):
        put("rise_time_10_90 [s]", "rise_time", signal=x, band=(0.1, 0.9))
        put("rise_time_5_95 [s]", "rise_time", signal=x, band=(0.05, 0.95))
        put("settling_time_1pct [s]", "settling_time", signal=x, band=0.01)
        put("overshoot [1]", "overshoot", signal=x)
        put("undershoot [1]", "undershoot", signal=x)
        put("steady_state_error [m]", "steady_state_error", signal=x)
    if "v" in result:
        put("peak_speed [m/s]", "peak_speed", signal="v")
    for ch in ("p_a", "p_b"):
        if ch in result:
            put(f"max_{ch} [Pa]", "max", signal=ch)
    if "w" in result:
        put("abs_max_w [rad/s]", "abs_max", signal="w")
    for var, sig in scenario.inputs.items():
        if isinstance(sig, Chirp):
            y = _bode_output(var, result)
            if y is not None:
                put("bandwidth_3db [Hz]", "bandwidth_3db", signal=y, reference=var)
                put("phase_90_frequency [Hz]", "phase_90_frequency", signal=y, reference=var)
            break
    return out


def _bode_output(chirp_input: str, result: Result) -> str | None:
    """The response that belongs to a chirp input: position for a position reference or
    a load torque, motor speed for a speed command."""
    prefs = {
        "Controller.x_ref": ("x", "LoadBench.x"),
        "LoadBench.T_ext": ("x", "LoadBench.x"),
        "Servomotor.u_cmd": ("w", "x"),
    }.get(chirp_input, ("x", "LoadBench.x", "w"))
    for p in prefs:
        r = result.resolve(p)
        if r is not None:
            return r
    return None


# ---------------------------------------------------------------------------------------
# the run


def run_scenario(
    scenario_or_path: Scenario | str | os.PathLike[str],
    out_dir: str | os.PathLike[str] | None = None,
    *,
    parameters: Mapping | None = None,
    fmu_overrides: Mapping | None = None,
    monolithic: bool = False,
    progress: Callable[[float, float], None] | None = None,
    write_files: bool = True,
    plots: bool = True,
    bounds: Mapping | None = None,
    stop_time: float | None = None,
    step: float | None = None,
    algorithm: str | None = None,
    record: list[str] | None = None,
    overwrite: bool = False,
    mode: str | None = None,
) -> RunOutcome:
    """Run a scenario (a path or a :class:`~eha_cosim.scenario.Scenario`).

    out_dir:       where the files go; None (the default): no file is written (the
                   command line passes :func:`default_out_dir`). The folder is claimed
                   for this scenario and mode: one that holds another command's results
                   is an error unless ``overwrite``.
    write_files:   False: write nothing even with an ``out_dir``.
    mode:          the name the folder is claimed under (default ``monolithic`` or
                   ``cosim``; the SSP importer says ``ssp``).
    parameters:    overrides ``{"FMU.var": value}`` on top of the scenario's parameters
                   (SI numbers, booleans, or text with a unit: ``"0.32 kg.m2"``).
    fmu_overrides: ``{FMU name: path}`` on top of the scenario's ``fmus``
                   (``{"ClosedLoop": ...}`` for the monolithic FMU).
    monolithic:    run the scenario on the system FMU (ClosedLoop/OpenLoop) instead of
                   the co-simulation; same names.
    progress:      ``progress(t, t_end)``, called now and then during the run.
    plots:         write the PNG plots (with ``write_files``).
    bounds:        divergence bounds by unit or ``FMU.var`` (default
                   :data:`DEFAULT_BOUNDS`; ``False``: only non-finite values).

    Returns a :class:`RunOutcome`.  Raises :class:`InputError` for bad input.
    """
    from ..master import CoSimulation, make_algorithm
    from ..results.metrics import evaluate_check
    from ..scenario import Scenario
    from .provenance import provenance

    wall0 = _time.perf_counter()
    if isinstance(scenario_or_path, Scenario):
        scenario = scenario_or_path
    else:
        scenario = load_scenario(scenario_or_path)
    scenario = _with_options(scenario, stop_time, step, algorithm, record)
    overrides = _convert_overrides(parameters)
    sysd = build_system(scenario, monolithic=monolithic, fmu_overrides=fmu_overrides)
    record = _validate(scenario, sysd, overrides)
    params = dict(scenario.parameters)
    params.update(overrides)
    settings = master_settings(scenario, sysd, params)
    opts = settings["algorithm_options"]
    algorithm = make_algorithm(
        settings["algorithm"], **({k: v for k, v in opts.items() if v is not None})
    )
    try:
        sim = CoSimulation(
            sysd,
            algorithm,
            step=settings["step"],
            stop_time=scenario.stop_time,
            start_time=scenario.start_time,
            parameters=params,
            inputs=dict(scenario.inputs),
            record=record,
            step_multiples=settings["step_multiples"],
            extrapolation=settings["extrapolation"],
            progress=progress,
            bounds=bounds,
        )  # the EHA systems carry eha.BOUNDS
    except InputError as e:
        key = "master" if scenario.lines.get("master") is not None else None
        raise e.with_location(
            None if scenario.path is None else str(scenario.path),
            scenario.lines.get(key) if key else None,
            key,
        ) from None
    write_files = write_files and out_dir is not None
    if write_files:
        from ..paths import claim_output_dir

        mode = mode or ("monolithic" if sysd.monolithic else "cosim")
        claim_output_dir(out_dir, output_owner(scenario, mode), overwrite=overwrite)
        # the directory is being rewritten: if this run is interrupted (Ctrl-C, SIGTERM),
        # no file of a previous run may pass for its result (summary.json goes first: it
        # vouches for the set; every file is written again, atomically, at the end)
        for name in ("summary.json", "result.csv", "result.mat", *_PLOT_FILES):
            _unlink(Path(out_dir), name)
    # matplotlib's import (0.3 s) overlaps the master's stepping in a child that then
    # draws the plots; None where no core is free for it (then all is drawn here)
    plotter = _Plotter.start() if write_files and plots else None
    with plotter or contextlib.nullcontext():
        res = sim.run()
        if settings["step"] is None:
            settings["step"] = sim.step
        if record is None:
            record = [k for k, _f, _v in sim.record]
        # an FMU that asked to stop ended the run cleanly: its data are a result
        complete = res.status in ("ok", "terminated")
        units = {}
        for name in res.data:
            try:
                f, v = sysd.resolve(name)
                units[name] = sysd.info(f).unit(v) or ""
            except InputError:
                units[name] = ""
        meta = {"complete": complete, "status": res.status, "scenario": scenario.name}
        if not complete:
            meta["message"] = res.message
            meta["failure"] = res.failure
        r_time, r_data = res.time, dict(res.data)
        if not complete and r_time.size and r_data:
            # a divergence to NaN/Inf is recorded in the row where it appears: the files keep
            # the finite rows before it (the value itself is in summary.json's failure), so
            # that result.csv reads back as measured data
            num = [np.asarray(v, float) for v in r_data.values() if np.asarray(v).dtype != object]
            finite = (
                np.all(np.isfinite(np.vstack(num)), axis=0) if num else np.ones(r_time.size, bool)
            )
            if not finite.all():
                n_ok = int(np.argmin(finite))
                r_time = r_time[:n_ok]
                r_data = {k: np.asarray(v)[:n_ok] for k, v in r_data.items()}
        # the EHA's channels and display units for its systems only; a generic system of
        # foreign FMUs is written in its variables' own units
        channels = NO_CHANNELS if scenario.generic else eha.CHANNELS
        result = Result(r_time, r_data, units, meta, channels)

        checks = [evaluate_check(c, result) for c in scenario.checks]
        if not complete:
            for c in checks:
                c["passed"] = False
                c["ok"] = False
                c["status"] = "incomplete"
                c["message"] = f"run incomplete ({res.status}): {res.message}"
        metrics = standard_metrics(scenario, result)
        pres = {}
        for port, arr in res.power_residual.items():
            a = np.asarray(arr, float)
            pres[port] = float(np.max(np.abs(a))) if a.size and np.all(np.isfinite(a)) else None
        summary = {
            "scenario": scenario.name,
            "about": scenario.about,
            "scenario_file": None if scenario.path is None else str(scenario.path),
            "status": res.status,
            "complete": complete,
            "message": res.message or None,
            "failure": res.failure,
            "t_end": float(res.time[-1]) if res.time.size else None,
            "stop_time": scenario.stop_time,
            "metrics": metrics,
            "checks": checks,
            "checks_passed": sum(1 for c in checks if c.get("passed")),
            "checks_ok": bool(complete and all(c.get("ok") for c in checks)),
            "wall_time": None,
            "master_wall_time": res.wall_time,
            "real_time_factor": res.real_time_factor if complete else None,
            "settings": {
                "system": sysd.name,
                "monolithic": bool(sysd.monolithic),
                "fmus": {f: str(p) for f, p in sysd.fmus.items()},
                "algorithm": res.algorithm,
                "step": settings["step"],
                "step_multiples": settings["step_multiples"],
                "extrapolation": settings["extrapolation"],
                "algorithm_options": opts,
                "bounds": {**sysd.bounds, **dict(bounds or {})} if bounds is not False else False,
                "defaults_used": settings["defaults_used"],
                "notes": settings["notes"],
                "start_time": scenario.start_time,
                "stop_time": scenario.stop_time,
                "parameters": params,
                "parameter_overrides": overrides,
                "inputs": {
                    k: (s.describe() if hasattr(s, "describe") else s)
                    for k, s in scenario.inputs.items()
                },
                "record": record,
                "compiled_kernel": bool(res.stats.get("kernel")),
            },
            "power_residual_max_abs [W]": pres,
            "provenance": provenance(scenario, sysd.fmus, parameters=overrides),
            "stats": {k: v for k, v in res.stats.items() if not isinstance(v, np.ndarray)},
        }
        written = None
        if write_files:
            written = Path(out_dir)
            summary["wall_time"] = _time.perf_counter() - wall0
            summary = _write_files(written, result, scenario, checks, summary, plots, plotter)
        summary["wall_time"] = _time.perf_counter() - wall0
        return RunOutcome(
            result=result,
            checks=checks,
            summary=summary,
            status=res.status,
            out_dir=written,
            scenario=scenario,
            cosim=res,
        )


def _with_options(scenario, stop_time, step, algorithm, record):
    """The scenario with the command line's --stop-time, --step, --algorithm and --record."""
    import dataclasses

    changes = {}
    if stop_time is not None:
        if not float(stop_time) > scenario.start_time:
            raise InputError(
                f"stop time {stop_time:g} s: expected after the start time "
                f"{scenario.start_time:g} s",
                key="--stop-time",
            )
        changes["stop_time"] = float(stop_time)
    m = {}
    if step is not None:
        if not float(step) > 0:
            raise InputError(f"step {step!r}: expected a positive number of seconds", key="--step")
        m["step"] = float(step)
    if algorithm is not None:
        from ..scenario.schema import ALGORITHMS

        if algorithm not in ALGORITHMS:
            raise InputError(
                f"unknown algorithm {algorithm!r}; expected one of: {', '.join(ALGORITHMS)}",
                key="--algorithm",
            )
        m["algorithm"] = algorithm
    if m:
        changes["master"] = dataclasses.replace(scenario.master, **m)
    if record:
        changes["record"] = list(dict.fromkeys([*scenario.record, *record]))
    return dataclasses.replace(scenario, **changes) if changes else scenario


def run_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of :func:`run_scenario` (and the SSP runner) from the ``run``
    command's --stop-time, --step, --algorithm, --record, --parameters and --set (--set
    wins over the file)."""
    from ..units import parse_quantity

    out: dict[str, Any] = {}
    if getattr(args, "stop_time", None) is not None:
        out["stop_time"] = parse_quantity(args.stop_time, "s", key="--stop-time")
    if getattr(args, "step", None) is not None:
        out["step"] = parse_quantity(args.step, "s", key="--step")
    if getattr(args, "algorithm", None):
        out["algorithm"] = args.algorithm
    rec = [
        n.strip() for r in (getattr(args, "record", None) or []) for n in r.split(",") if n.strip()
    ]
    if rec:
        out["record"] = rec
    params = load_parameters_file(args.parameters) if getattr(args, "parameters", None) else {}
    params.update(parse_assignment(s) for s in (getattr(args, "set", None) or []))
    if params:
        out["parameters"] = params
    return out


def plot_checks(scenario, checks, result) -> list[dict]:
    """The evaluated checks with what the plots need to draw their bands where their
    signals are: ``unit`` (SI unit of the value), ``plot_window`` (a ``[t1, t2]`` window
    in s), ``plot_t0`` and ``plot_band_levels`` (a rise time's levels)."""
    from .formatting import value_unit

    by_name = {c.name: c for c in scenario.checks}
    out = []
    for c in checks:
        spec = by_name.get(c["name"])
        opts = dict(spec.options) if spec is not None else {}
        d = dict(c)
        d["unit"] = value_unit(c["metric"], c["signal"], opts, result.units)
        w = opts.get("window")
        if isinstance(w, (tuple, list)) and len(w) == 2:
            if w[0] == "last" and result.time.size:
                w = (float(result.time[-1]) - float(w[1]), float(result.time[-1]))
            if all(isinstance(v, (int, float)) for v in w):
                d["plot_window"] = (float(w[0]), float(w[1]))
        if isinstance(opts.get("t0"), (int, float)):
            d["plot_t0"] = float(opts["t0"])
        band = opts.get("band")
        if c["metric"] == "rise_time" and isinstance(band, (tuple, list)) and len(band) == 2:
            d["plot_band_levels"] = (float(band[0]), float(band[1]))
        out.append(d)
    return out


def _unlink(directory: Path, name: str) -> None:
    try:
        os.unlink(Path(directory) / name)
    except (FileNotFoundError, NotADirectoryError):
        pass


def _plot_names(result, out, options: dict, only) -> list[str]:
    """The plots of ``only`` drawn into ``out`` (module level: a :class:`_Plotter` is
    sent it pickled); the names of those written."""
    from ..results.files import write_plots

    return [p.name for p in write_plots(result, out, only=only, **options)]


def _write_files(
    out: Path, result: Result, scenario, checks, summary, plots: bool, plotter=None
) -> dict:
    """result.csv, result.mat, plots, then summary.json (last: its ``complete`` vouches
    for the set).  A stale summary.json is removed first, stale plots afterwards.
    ``plotter``: a :class:`_Plotter` started before the master stepped, or None."""
    import functools

    from ..results.files import write_result_files
    from ..scenario.signals import Chirp

    out.mkdir(parents=True, exist_ok=True)
    _unlink(out, "summary.json")
    pngs = []
    if plots and result.time.size >= 2:
        chirp_in = next((v for v, s in scenario.inputs.items() if isinstance(s, Chirp)), None)
        chirp_out = _bode_output(chirp_in, result) if chirp_in else None
        marks = {}
        m = summary.get("metrics", {})
        if m.get("bandwidth_3db [Hz]"):
            marks[f"-3 dB {m['bandwidth_3db [Hz]']:.2f} Hz"] = m["bandwidth_3db [Hz]"]
        if m.get("phase_90_frequency [Hz]"):
            marks[f"-90° {m['phase_90_frequency [Hz]']:.2f} Hz"] = m["phase_90_frequency [Hz]"]
        title = scenario.name + ("" if result.complete else " (INCOMPLETE)")
        pchecks = plot_checks(scenario, checks, result)

        render = functools.partial(
            _plot_names,
            result,
            out,
            {
                "title": title,
                "chirp_input": chirp_in,
                "chirp_output": chirp_out,
                "marks": marks or None,
                "checks": pchecks,
            },
        )
        # with a plotter the plots (the slowest files, about 0.1-0.3 s each) are drawn by
        # its two processes while this one writes result.csv and result.mat: two cores,
        # half the wait. One takes the Bode plot (the costliest, two log-scaled panels)
        # or else the speed plot, and the checks.
        theirs = ("bode.png" if chirp_out else "speed.png", "checks.png")
        rest = tuple(n for n in _PLOT_FILES if n not in theirs)
        try:
            wait = plotter.draw(render, theirs, rest) if plotter is not None else None
            write_result_files(out, result, summary=False)
            drawn = wait() if wait is not None else None
            if drawn is None:  # no plotter, or it failed: everything is drawn here
                drawn = render(None)
        except BaseException:  # Ctrl-C, SIGTERM, a full disk: no file of this run stays
            if plotter is not None:
                plotter.close()  # stopped, and its files settled, before they are removed
            for name in ("result.csv", "result.mat", *_PLOT_FILES):
                _unlink(out, name)
            raise
        pngs = [n for n in _PLOT_FILES if n in set(drawn)]
    else:
        try:
            write_result_files(out, result, summary=False)
        except BaseException:  # as above: no file of this run stays
            for name in ("result.csv", "result.mat"):
                _unlink(out, name)
            raise
    for name in _PLOT_FILES:
        if name not in pngs:
            _unlink(out, name)
    extra = {k: v for k, v in summary.items() if k not in ("checks",)}
    extra["files"] = ["result.csv", "result.mat", *pngs, "summary.json"]
    try:
        return write_result_files(
            out, result, scenario, checks, extra_summary=extra, plots=False, data=False
        )
    except BaseException:  # interrupted before summary.json: no file of this run stays
        for name in ("result.csv", "result.mat", *_PLOT_FILES):
            _unlink(out, name)
        raise


def _runnable_now() -> int | None:
    """The tasks runnable at this instant, this one included (Linux: /proc/loadavg's
    fourth field), or None where that is not known."""
    try:
        with open("/proc/loadavg") as fh:
            return int(fh.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        return None


def _a_core_is_free() -> bool:
    """Whether a forked child would get a core of its own. On a busy machine a child
    only shares our core: the fork costs CPU (copied pages, fonts loaded twice: 0.2 s
    for the chirp's plots) and no wall time is saved (bench/run_overhead.py: the whole
    run 0.3 s slower at a load of 3 on 2 CPUs). Where the runnable tasks of this
    instant are known: no other task runnable beyond the CPUs this process may use
    minus one, and the 1-minute load average below those CPUs (a steady load); else the
    average alone below the CPUs minus one. The average alone lags: a run right after
    another (a user's next run, a benchmark's) counts the last one's load for a minute."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return cpus > 1
    now = _runnable_now()
    if now is not None:
        return now - 1 < cpus - 1 and load < cpus
    return load < cpus - 1


class _Plotter:
    """A child forked before the master steps: it imports matplotlib meanwhile (the 0.3 s
    that otherwise follow the master), then draws the plots it is sent, in two
    processes (it forks once more, matplotlib inherited), and reports their names.
    Forked only where a core is free for it (:func:`_a_core_is_free`) and this process
    has no other thread; a child that fails makes :meth:`draw`'s waiter return None
    (the caller then draws them itself). The child leads a process group of its own:
    :meth:`close` before the waiter has answered (an interrupted or failed run) stops
    both drawing processes with SIGINT and waits for them, so that their files are
    settled (written or cleaned up) before the caller removes them."""

    def __init__(self, pid: int, jobs: int, names: int):
        self.pid, self._jobs, self._names = pid, jobs, names
        self._sent = False

    @classmethod
    def start(cls) -> _Plotter | None:
        import threading

        if (
            not hasattr(os, "fork")
            or os.environ.get("EHA_COSIM_NO_FORK")
            or threading.active_count() > 1  # forking a threaded program can deadlock
            or not _a_core_is_free()
        ):
            return None
        jobs_r, jobs_w = os.pipe()
        names_r, names_w = os.pipe()
        # an interrupt that lands inside fork's at-fork callbacks (logging's lock) is
        # raised there and printed as "Exception ignored" with a traceback: held back
        # over the fork, it arrives just after, where the run handles it
        stops = {signal.SIGINT, signal.SIGTERM}
        held = signal.pthread_sigmask(signal.SIG_BLOCK, stops)
        try:
            pid = os.fork()
        except OSError:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
            for fd in (jobs_r, jobs_w, names_r, names_w):
                os.close(fd)
            return None
        if pid == 0:  # the child: leaves without running any of the parent's exits
            code = 1
            try:
                signal.pthread_sigmask(signal.SIG_SETMASK, held)
                os.setpgid(0, 0)
                # Ctrl-C reaches it through the run (close), as KeyboardInterrupt: its
                # atomic writes clean up (a caller may have ignored SIGINT)
                signal.signal(signal.SIGINT, signal.default_int_handler)
                os.close(jobs_w)
                os.close(names_r)
                cls._serve(jobs_r, names_w)
                code = 0
            finally:
                os._exit(code)
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
        try:
            os.setpgid(pid, pid)  # on both sides: whichever runs first
        except OSError:
            pass
        os.close(jobs_r)
        os.close(names_w)
        return cls(pid, jobs_w, names_r)

    @staticmethod
    def _serve(jobs: int, names: int) -> None:
        import json
        import pickle

        from ..results.files import preload_writers

        preload_writers(plots=True)
        with os.fdopen(jobs, "rb") as fh:
            job = fh.read()
        if not job:  # closed unused (no plots, or the run failed)
            return
        render, theirs, rest = pickle.loads(job)
        theirs_r, theirs_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the second drawing process
            code = 1
            try:
                os.close(theirs_r)
                data = json.dumps(render(theirs)).encode()
                with os.fdopen(theirs_w, "wb") as fh:
                    fh.write(data)
                code = 0
            finally:
                os._exit(code)
        os.close(theirs_w)
        try:
            drawn = render(rest)
            with os.fdopen(theirs_r, "rb") as fh:
                data = fh.read()
        finally:
            _, status = os.waitpid(pid, 0)  # interrupted too: its files settled first
        if os.waitstatus_to_exitcode(status) != 0 or not data:
            raise RuntimeError("the plots' second process failed")
        drawn += json.loads(data)
        with os.fdopen(names, "wb") as fh:
            fh.write(json.dumps(drawn).encode())

    def draw(self, render, theirs, rest) -> Callable[[], list[str] | None]:
        """Send the job (``render(names)`` draws those plots); returns the waiter."""
        import pickle

        job = pickle.dumps((render, theirs, rest), protocol=pickle.HIGHEST_PROTOCOL)
        jobs, self._jobs = self._jobs, None
        self._sent = True
        try:
            with os.fdopen(jobs, "wb") as fh:
                fh.write(job)
        except OSError:  # the child is gone (BrokenPipeError)
            pass
        return self._wait

    def _wait(self) -> list[str] | None:
        import json

        names, self._names = self._names, None
        with os.fdopen(names, "rb") as fh:
            data = fh.read()
        ok = self._reap() == 0
        return json.loads(data) if ok and data else None

    def _reap(self) -> int | None:
        if self.pid is None:
            return None
        pid, self.pid = self.pid, None
        _, status = os.waitpid(pid, 0)
        return os.waitstatus_to_exitcode(status)

    def __enter__(self) -> _Plotter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End the child if it was not used, stop it if it was not waited for, and wait
        for it: idempotent. Unused, it leaves when its end of the job pipe closes."""
        if self._sent and self.pid is not None:
            try:
                os.killpg(self.pid, signal.SIGINT)
            except OSError:  # not yet its own group leader
                try:
                    os.kill(self.pid, signal.SIGINT)
                except OSError:
                    pass
        for attr in ("_jobs", "_names"):
            fd = getattr(self, attr)
            if fd is not None:
                setattr(self, attr, None)
                os.close(fd)
        self._reap()
