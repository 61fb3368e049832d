"""Scenario schema: YAML -> validated dataclasses (see docs/scenario-schema.md).

Every error is an :class:`~eha_cosim.errors.InputError` naming file, line and key and
saying what was expected (with the closest valid key suggested for a misspelling).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import InputError, suggest
from ..units import DIMENSIONLESS, Dim, dimension_of
from . import fields as F
from .signals import Signal, make_signal
from .yamlnodes import Y, load_yaml, load_yaml_file

__all__ = [
    "Scenario",
    "MasterSettings",
    "Check",
    "load_scenario",
    "parse_scenario",
    "DEFAULT_SYSTEMS",
    "ALGORITHMS",
    "METRICS",
    "TOP_KEYS",
    "ROLES",
    "default_fmu_dir",
    "parse_check",
    "parse_metric_options",
    "validate_variables",
]

#: the systems a scenario may name when the caller gives none: any identifier (the
#: application checks it against its own systems) or ``monolithic:<Model>``
DEFAULT_SYSTEMS = ("*", "monolithic:*")
ALGORITHMS = ("jacobi", "gauss-seidel", "adaptive-gauss-seidel", "iterative")
TOP_KEYS = (
    "name",
    "about",
    "system",
    "fmus",
    "parameters",
    "inputs",
    "master",
    "start_time",
    "stop_time",
    "record",
    "checks",
)
MASTER_KEYS = (
    "algorithm",
    "step",
    "step_multiples",
    "extrapolation",
    "tolerance",
    "max_iterations",
    "adaptive",
    "step_min",
    "step_max",
    "order",
    "energy_correction",
)

_VAR_RE = re.compile(r"^[A-Za-z_]\w*\.[A-Za-z_][\w.\[\],()]*$")
_NAME_RE = re.compile(r"^[A-Za-z_]\w*$")

# metric -> (dimension of its value: "signal", "signal/s", "s", "Hz", "1"), extra keys
METRICS: dict[str, tuple[str, tuple[str, ...]]] = {
    "rise_time": ("s", ("band", "reference", "t0", "final", "window")),
    "settling_time": ("s", ("band", "reference", "t0", "final", "window")),
    "overshoot": ("1", ("reference", "t0", "final", "window")),
    "undershoot": ("1", ("reference", "t0", "final", "window", "relative_to")),
    "steady_state_error": ("signal", ("reference", "target", "window")),
    "peak_speed": ("speed", ("window", "differentiate")),
    "mean_speed": ("speed", ("window", "differentiate")),
    "peak_region_speed": ("signal/s", ("speed", "level", "window")),
    "slope": ("signal/s", ("window",)),
    "mean": ("signal", ("window",)),
    "max": ("signal", ("window",)),
    "min": ("signal", ("window",)),
    "abs_max": ("signal", ("window",)),
    "rms": ("signal", ("window",)),
    "final_value": ("signal", ("window",)),
    "value_at": ("signal", ("time",)),
    "bandwidth_3db": ("Hz", ("reference", "window", "fmin", "fmax", "normalise")),
    "phase_90_frequency": ("Hz", ("reference", "window", "fmin", "fmax")),
    "nrmse": ("1", ("reference", "against", "column", "window")),
    "dead_band": ("rad/s", ("speed", "threshold", "direction", "window")),
    "viscous_friction": ("N.s/m", ("velocity", "v_min", "mass", "window")),
}
CHECK_KEYS = (
    "name",
    "metric",
    "signal",
    "min",
    "max",
    "near",
    "tol",
    "source",
    "known_miss",
    "role",
)
#: what a check is (docs/validation.md counts them apart): a measured figure the model's
#: unknowns were fitted to, a measured figure held out of every fit, a requirement
#: (a limit of the specification), or a read-back of an input, a parameter or an
#: arithmetic identity
ROLES = ("fitted", "held-out", "requirement", "read-back")
KNOWN_MISS_KEYS = ("reason", "value", "margin")


def default_fmu_dir(start: str | os.PathLike[str] | None = None) -> Path:
    """``<project>/fmus`` of the project ``start`` (a scenario file) belongs to."""
    from ..paths import find_project

    return find_project(start).fmus


@dataclass
class MasterSettings:
    """Co-simulation master settings (SI). ``step=None``: the master's default."""

    algorithm: str = "gauss-seidel"
    step: float | None = None
    step_multiples: dict[str, int] = field(default_factory=dict)
    extrapolation: int = 0
    tolerance: float = 1e-6
    max_iterations: int = 10
    adaptive: bool = False
    step_min: float | None = None
    step_max: float | None = None
    #: polynomial order of the coupled inputs (master/coupling.py; None: `extrapolation`)
    order: int | None = None
    #: NEPCE gain at the power ports (0: none)
    energy_correction: float = 0.0


@dataclass
class Check:
    """One check: ``metric`` of ``signal`` compared with ``min``/``max`` or ``near`` ± ``tol``.

    Limits are SI floats.  ``tol`` is relative (a fraction of ``near``) when
    ``tol_relative`` else absolute (SI).  ``options`` holds the metric's own keys, SI
    converted (``band`` as a tuple of fractions, ``window`` as ``(t1, t2)`` seconds).
    ``known_miss`` is the reason a check is expected to fail (a strict xfail);
    ``known_miss_value`` the value it had when the miss was declared (SI) and
    ``known_miss_margin`` how much further outside its limits it may go (SI, absolute)
    before the miss counts as worse than declared.  ``role``: one of :data:`ROLES`.
    """

    name: str
    metric: str
    signal: str
    min: float | None = None
    max: float | None = None
    near: float | None = None
    tol: float | None = None
    tol_relative: bool = True
    options: dict[str, Any] = field(default_factory=dict)
    source: str | None = None
    known_miss: str | None = None
    known_miss_value: float | None = None
    known_miss_margin: float | None = None
    role: str | None = None
    file: str | None = None
    line: int | None = None

    def limit_text(self) -> str:
        parts = []
        if self.min is not None:
            parts.append(f">= {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        if self.near is not None:
            tol = f"{self.tol * 100:g} %" if self.tol_relative else f"{self.tol:g}"
            parts.append(f"{self.near:g} ± {tol}")
        return " and ".join(parts)

    def error(self, message: str) -> InputError:
        return InputError(message, self.file, self.line, f"checks: {self.name}")


@dataclass
class Scenario:
    """A validated scenario; quantities are SI floats."""

    name: str
    system: str
    stop_time: float
    about: str = ""
    fmus: dict[str, Path] = field(default_factory=dict)
    parameters: dict[str, float | int | bool | str] = field(default_factory=dict)
    inputs: dict[str, Signal] = field(default_factory=dict)
    master: MasterSettings = field(default_factory=MasterSettings)
    start_time: float = 0.0
    record: list[str] = field(default_factory=list)
    checks: list[Check] = field(default_factory=list)
    path: Path | None = None
    lines: dict[str, int] = field(default_factory=dict)
    #: for ``system: {components: ..., connections: [...]}`` (a system of any FMUs): the
    #: connections ("A.y -> B.u"); the components are in ``fmus``; ``system`` is "generic"
    connections: list[str] | None = None

    @property
    def generic(self) -> bool:
        """A system of arbitrary FMUs described in the scenario itself."""
        return self.connections is not None

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path is not None else Path.cwd()

    def fmu_path(self, fmu: str, fmu_dir: str | os.PathLike | None = None) -> Path:
        """The FMU file for component ``fmu``: the scenario's ``fmus`` entry or
        ``<fmu_dir or project/fmus>/<fmu>.fmu``."""
        if fmu in self.fmus:
            return self.fmus[fmu]
        return Path(fmu_dir or default_fmu_dir(self.path)) / f"{fmu}.fmu"

    @property
    def components(self) -> list[str]:
        """FMU names the scenario mentions (fmus, parameters, inputs, record, checks)."""
        names: list[str] = list(self.fmus)
        for var in [*self.parameters, *self.inputs, *self.record, *(c.signal for c in self.checks)]:
            fmu = var.split(".", 1)[0]
            if fmu not in names:
                names.append(fmu)
        return names

    def error(self, key: str, message: str) -> InputError:
        """An :class:`InputError` at the line where ``key`` (dotted path, e.g.
        ``'parameters.LoadBench.J_load'``) was written — for checks made later (the
        master's variable checks)."""
        return InputError(
            message, None if self.path is None else str(self.path), self.lines.get(key), key
        )

    @property
    def is_chirp(self) -> bool:
        from .signals import Chirp

        return any(isinstance(s, Chirp) for s in self.inputs.values())


# ---------------------------------------------------------------------------------------


def load_scenario(
    path: str | os.PathLike[str],
    *,
    systems: Iterable[str] | None = None,
    variable_units: Mapping[str, str] | None = None,
    check_files: bool = True,
) -> Scenario:
    """Read and validate a scenario YAML file.

    ``systems``: the system names the caller supports (default :data:`DEFAULT_SYSTEMS`;
    ``"monolithic:*"`` admits any ``monolithic:<Model>``).  ``variable_units``: SI units
    of FMU variables (``{"LoadBench.x": "m"}``, as the FMUs declare them) used to check the
    dimension of parameters, signals and check limits.
    """
    y = load_yaml_file(path)
    return parse_scenario(
        y,
        path=Path(os.fspath(path)),
        systems=systems,
        variable_units=variable_units,
        check_files=check_files,
    )


def parse_scenario(
    source: str | Y | Mapping[str, Any],
    *,
    path: str | os.PathLike[str] | None = None,
    systems: Iterable[str] | None = None,
    variable_units: Mapping[str, str] | None = None,
    check_files: bool = True,
) -> Scenario:
    """Validate a scenario given as YAML text, a :class:`Y` tree, or plain data."""
    if isinstance(source, str):
        y = load_yaml(source, None if path is None else os.fspath(path))
    elif isinstance(source, Y):
        y = source
    else:
        from .yamlnodes import from_plain

        y = from_plain(source, file=None if path is None else os.fspath(path))
    return _Builder(y, path, systems, variable_units, check_files).build()


def parse_check(y: Y, *, path=None, variable_units=None, check_files: bool = True) -> Check:
    """One check (``{metric: rise_time, signal: x, max: 120 ms}``), validated like a
    scenario's (a sweep's metrics use it)."""
    return _Builder(y, path, None, variable_units, check_files).check(y)


def parse_metric_options(
    y: Y, metric: str, signal: str, *, path=None, variable_units=None, check_files: bool = True
) -> dict[str, Any]:
    """The options of a metric on ``signal`` (a check without limits: a sweep's metric)."""
    b = _Builder(y, path, None, variable_units, check_files)
    return b.options(y, metric, METRICS[metric][1], b.unit(signal))


class _Builder:
    def __init__(self, y: Y, path, systems, variable_units, check_files):
        self.y = y
        self.path = None if path is None else Path(os.fspath(path))
        self.base_dir = self.path.resolve().parent if self.path else Path.cwd()
        self.systems = tuple(DEFAULT_SYSTEMS if systems is None else systems)
        self.units = dict(variable_units or {})
        self.check_files = check_files
        self.lines: dict[str, int] = {}

    def unit(self, var: str) -> Dim | None:
        u = self.units.get(var)
        return None if u is None else dimension_of(u)

    def note(self, y: Y):
        if y.path and y.line is not None:
            self.lines[y.path] = y.key_line or y.line

    def build(self) -> Scenario:
        y = self.y
        F.expect_map(y, "a scenario")
        F.check_keys(y, TOP_KEYS, ("name", "system", "stop_time"), "a scenario")
        for _k, c in y.value.items():
            self.note(c)
        name = self.name(y.get("name"))
        about = F.text(y.get("about"), "a description") if y.get("about") is not None else ""
        connections = None
        if isinstance(y.get("system").value, dict):
            system, fmus, connections = self.generic_system(y.get("system"))
            if y.get("fmus") is not None:
                raise y.get("fmus").error(
                    "a system given by its components has its FMU files "
                    "in system.components, not in fmus"
                )
        else:
            system = self.system(y.get("system"))
            fmus = self.fmus(y.get("fmus")) if y.get("fmus") is not None else {}
        parameters = self.parameters(y.get("parameters")) if y.get("parameters") is not None else {}
        inputs = self.inputs(y.get("inputs")) if y.get("inputs") is not None else {}
        master = self.master(y.get("master")) if y.get("master") is not None else MasterSettings()
        start = (
            F.quantity(y.get("start_time"), "s", nonneg=True)
            if y.get("start_time") is not None
            else 0.0
        )
        stop = F.quantity(y.get("stop_time"), "s")
        if not stop > start:
            raise y.get("stop_time").error(
                f"expected a stop time after the start time "
                f"({start:g} s), got {y.get('stop_time').value!r}"
            )
        if master.step is not None and master.step > stop - start:
            raise (
                y.get("master")
                .get("step")
                .error(f"the step ({master.step:g} s) is longer than the run ({stop - start:g} s)")
            )
        record = self.record(y.get("record")) if y.get("record") is not None else []
        checks = self.checks(y.get("checks")) if y.get("checks") is not None else []
        return Scenario(
            name=name,
            system=system,
            stop_time=stop,
            about=about,
            fmus=fmus,
            parameters=parameters,
            inputs=inputs,
            master=master,
            start_time=start,
            record=record,
            checks=checks,
            path=self.path,
            lines=self.lines,
            connections=connections,
        )

    # -- pieces -----------------------------------------------------------------------------
    def name(self, y: Y) -> str:
        n = F.text(y, "a scenario name")
        if not re.match(r"^[A-Za-z0-9_][\w.\-]*$", n):
            raise y.error(f"expected a name of letters, digits, '_', '-', '.', got {n!r}")
        return n

    def system(self, y: Y) -> str:
        s = F.text(y, "a system name")
        if s in self.systems or ("*" in self.systems and re.match(r"^[A-Za-z_]\w*$", s)):
            return s
        if s.startswith("monolithic:"):
            model = s.split(":", 1)[1]
            if "monolithic:*" in self.systems and re.match(r"^[A-Za-z_][\w.]*$", model):
                return s
            if "monolithic:*" in self.systems:
                raise y.error(f"expected 'monolithic:<ModelName>', got {s!r}")
        shown = [x for x in self.systems if x not in ("monolithic:*", "*")]
        if "monolithic:*" in self.systems:
            shown.append("monolithic:<SystemModel>")
        raise y.error(
            f"unknown system {s!r}{suggest(s, shown)}; expected one of: {', '.join(shown)}"
        )

    def generic_system(self, y: Y) -> tuple[str, dict[str, Path], list[str]]:
        """``{components: {name: path.fmu}, connections: ["A.y -> B.u", ...]}``."""
        F.check_keys(
            y,
            ("components", "connections"),
            ("components",),
            "a system ({components: {name: file.fmu}, connections: [A.y -> B.u]})",
        )
        self.note(y)
        fmus = self.fmus(y.get("components"))
        if not fmus:
            raise y.get("components").error("expected at least one component FMU")
        conns = []
        if y.get("connections") is not None:
            F.expect_list(y.get("connections"), "connections ('A.y -> B.u')")
            for c in y.get("connections").value:
                self.note(c)
                text = F.text(c, "a connection 'A.y -> B.u'")
                a, arrow, b = text.partition("->")
                a, b = a.strip(), b.strip()
                if not arrow or not _VAR_RE.match(a) or not _VAR_RE.match(b):
                    raise c.error(f"expected a connection 'FMU.output -> FMU.input', got {text!r}")
                for side in (a, b):
                    if side.split(".", 1)[0] not in fmus:
                        raise c.error(
                            f"connection {text!r}: no component "
                            f"'{side.split('.', 1)[0]}' (components: "
                            f"{', '.join(fmus)})"
                        )
                conns.append(f"{a} -> {b}")
        return "generic", fmus, conns

    def variable(self, y: Y, key: str, where: str) -> str:
        if not _VAR_RE.match(key):
            raise InputError(
                f"expected 'FMU.variable' (e.g. 'LoadBench.J_load') in {where}, got {key!r}",
                y.file,
                y.key_line or y.line,
                y.path,
            )
        return key

    def fmus(self, y: Y) -> dict[str, Path]:
        F.expect_map(y, "FMU files by name (e.g. 'Hydraulics: fmus/Hydraulics.fmu')")
        out = {}
        for name, c in y.value.items():
            self.note(c)
            if not _NAME_RE.match(name):
                raise InputError(
                    f"expected an FMU name (an identifier), got {name!r}",
                    c.file,
                    c.key_line,
                    c.path,
                )
            p = Path(F.text(c, "a path to an .fmu file"))
            if not p.is_absolute():
                p = self.base_dir / p
            if self.check_files and not p.exists():
                raise c.error(f"FMU file not found: {p}")
            out[name] = p
        return out

    def parameters(self, y: Y) -> dict[str, Any]:
        F.expect_map(y, "parameter values ('FMU.var: quantity')")
        out = {}
        for key, c in y.value.items():
            self.note(c)
            self.variable(c, key, "parameters")
            v = c.value
            if isinstance(v, bool):
                out[key] = v
            elif isinstance(v, int) and self.unit(key) is None:
                out[key] = v
            elif isinstance(v, str) and self.unit(key) is None:
                # a number with or without a unit, else text (a String parameter)
                try:
                    out[key] = F.quantity(c, None, what="a parameter value")
                except InputError:
                    out[key] = v
            else:
                out[key] = F.quantity(c, self.unit(key), what="a parameter value")
        return out

    def inputs(self, y: Y) -> dict[str, Signal]:
        F.expect_map(y, "input signals ('FMU.var: {signal: ...}')")
        out = {}
        for key, c in y.value.items():
            self.note(c)
            self.variable(c, key, "inputs")
            if isinstance(c.value, bool):
                if self.unit(key) is not None:
                    raise c.error(
                        f"expected a signal for {key} (a quantity in "
                        f"{self.units.get(key)}), got a Boolean"
                    )
                out[key] = c.value  # a Boolean input held at this value
                continue
            try:
                out[key] = make_signal(c, self.unit(key), self.base_dir)
            except InputError:
                if not (isinstance(c.value, str) and self.unit(key) is None):
                    raise
                out[key] = c.value  # text: a String input held at this value
        return out

    def master(self, y: Y) -> MasterSettings:
        F.expect_map(y, "master settings")
        F.check_keys(y, MASTER_KEYS, (), "master")
        for c in y.value.values():
            self.note(c)
        m = MasterSettings()
        if y.get("algorithm") is not None:
            m.algorithm = F.choice(y.get("algorithm"), ALGORITHMS, "algorithm")
        if y.get("step") is not None:
            m.step = F.quantity(y.get("step"), "s", positive=True, what="a step size")
        for k in ("step_min", "step_max"):
            if y.get(k) is not None:
                setattr(m, k, F.quantity(y.get(k), "s", positive=True))
        if m.step_min is not None and m.step_max is not None and m.step_min > m.step_max:
            raise y.get("step_min").error("step_min is larger than step_max")
        sm = y.get("step_multiples")
        if sm is not None:
            F.expect_map(sm, "step multiples per FMU ('Controller: 10')")
            for name, c in sm.value.items():
                if not _NAME_RE.match(name):
                    raise InputError(
                        f"expected an FMU name, got {name!r}", c.file, c.key_line, c.path
                    )
                m.step_multiples[name] = F.integer(
                    c, minimum=1, maximum=10**6, what="a whole number of macro steps"
                )
        if y.get("extrapolation") is not None:
            m.extrapolation = F.integer(
                y.get("extrapolation"), minimum=0, maximum=1, what="an extrapolation order 0 or 1"
            )
        if y.get("tolerance") is not None:
            m.tolerance = F.quantity(y.get("tolerance"), None, positive=True, what="a tolerance")
        if y.get("max_iterations") is not None:
            m.max_iterations = F.integer(
                y.get("max_iterations"), minimum=1, maximum=10**4, what="a number of iterations"
            )
        if y.get("adaptive") is not None:
            m.adaptive = F.boolean(y.get("adaptive"))
        if y.get("order") is not None:
            m.order = F.integer(
                y.get("order"), minimum=0, maximum=2, what="an input polynomial order 0, 1 or 2"
            )
        if y.get("energy_correction") is not None:
            m.energy_correction = F.quantity(
                y.get("energy_correction"),
                None,
                nonneg=True,
                what="an energy-correction gain (0: none, 1: full)",
            )
        return m

    def record(self, y: Y) -> list[str]:
        F.expect_list(y, "variables to record ('FMU.var')")
        out = []
        for c in y.value:
            v = F.text(c, "a variable name 'FMU.var'")
            if not _VAR_RE.match(v):
                raise c.error(f"expected 'FMU.variable', got {v!r}")
            if v in out:
                raise c.error(f"{v!r} is listed twice")
            out.append(v)
            if c.line is not None:
                self.lines[f"record.{v}"] = c.line
        return out

    # -- checks -----------------------------------------------------------------------------
    def checks(self, y: Y) -> list[Check]:
        F.expect_list(y, "checks (a list of {metric: ..., signal: ..., max: ...})")
        out, names = [], set()
        for c in y.value:
            chk = self.check(c)
            base, k = chk.name, 2
            while chk.name in names:
                chk.name = f"{base}_{k}"
                k += 1
            names.add(chk.name)
            out.append(chk)
        return out

    def check(self, y: Y) -> Check:
        F.expect_map(y, "a check")
        mety = y.get("metric")
        if mety is None:
            raise F.missing(y, "metric", f"a check (one of: {', '.join(METRICS)})")
        metric = F.choice(mety, METRICS, "metric")
        kind, extra = METRICS[metric]
        F.check_keys(y, CHECK_KEYS + extra, ("signal",), f"a {metric} check")
        sig = F.text(y.get("signal"), "a signal name 'FMU.var'")
        if not (_VAR_RE.match(sig) or _NAME_RE.match(sig)):
            raise y.get("signal").error(f"expected 'FMU.variable' or a channel name, got {sig!r}")
        sdim = self.unit(sig)
        vdim = self.value_dim(kind, sdim, y)
        chk = Check(name="", metric=metric, signal=sig, file=y.file, line=y.line)
        for k in ("min", "max", "near"):
            if y.get(k) is not None:
                setattr(chk, k, self.limit(y.get(k), vdim, kind))
        if chk.min is None and chk.max is None and chk.near is None:
            raise y.error(
                "a check needs a limit: 'min', 'max' or 'near' (with 'tol')", at_key=False
            )
        if chk.min is not None and chk.max is not None and chk.min > chk.max:
            raise y.get("min").error(f"min ({chk.min:g}) is above max ({chk.max:g})")
        if y.get("tol") is not None:
            if chk.near is None:
                raise y.get("tol").error("'tol' needs 'near'")
            ty = y.get("tol")
            if isinstance(ty.value, str) and ty.value.strip().endswith("%"):
                chk.tol = F.quantity(ty, DIMENSIONLESS, nonneg=True)
                chk.tol_relative = True
            else:
                chk.tol = F.quantity(ty, vdim, nonneg=True, what="a tolerance")
                chk.tol_relative = False
        elif chk.near is not None:
            raise F.missing(y, "tol", "a 'near' check (e.g. 'tol: 10 %' or an absolute tolerance)")
        if chk.near is not None and chk.tol_relative and chk.near == 0:
            raise y.get("tol").error(
                "a relative tolerance around near: 0 is meaningless; give an absolute tolerance"
            )
        if y.get("source") is not None:
            chk.source = F.text(y.get("source"), "a source (text)")
        if y.get("known_miss") is not None:
            self.known_miss(y.get("known_miss"), chk, vdim, kind)
        if y.get("role") is not None:
            chk.role = F.choice(y.get("role"), ROLES, "role")
        chk.options = self.options(y, metric, extra, sdim)
        if y.get("name") is not None:
            n = F.text(y.get("name"), "a check name")
            if not re.match(r"^[\w.\-]+$", n):
                raise y.get("name").error(
                    f"expected a name of letters, digits, '_', '-', got {n!r}"
                )
            chk.name = n
        else:
            chk.name = f"{metric}-{sig}"
        return chk

    def known_miss(self, y: Y, chk: Check, vdim, kind) -> None:
        """``known_miss: "reason"``, or ``{reason: ..., value: Q, margin: Q}``: the value
        measured when the miss was declared and how much worse it may get (a quantity
        in the check's unit, or a percentage of ``value``)."""
        if y.is_map:
            F.check_keys(y, KNOWN_MISS_KEYS, ("reason", "value", "margin"), "a known_miss")
            reason = F.text(y.get("reason"), "the reason for the known miss (text)")
            chk.known_miss_value = self.limit(y.get("value"), vdim, kind)
            my = y.get("margin")
            if isinstance(my.value, str) and my.value.strip().endswith("%"):
                frac = F.quantity(my, DIMENSIONLESS, nonneg=True, what="a margin")
                if chk.known_miss_value == 0:
                    raise my.error(
                        "a relative margin of a declared value 0 is meaningless; "
                        "give an absolute margin"
                    )
                chk.known_miss_margin = frac * abs(chk.known_miss_value)
            else:
                chk.known_miss_margin = F.quantity(my, vdim, nonneg=True, what="a margin")
        else:
            reason = F.text(
                y, "the reason for the known miss (text, or {reason: ..., value: ..., margin: ...})"
            )
        if not reason.strip():
            raise y.error("give the reason for the known miss")
        chk.known_miss = reason

    def value_dim(self, kind, sdim, y) -> Dim | None:
        if kind == "s":
            return dimension_of("s")
        if kind == "Hz":
            return dimension_of("Hz")
        if kind == "1":
            return DIMENSIONLESS
        if kind == "signal":
            return sdim
        if kind == "signal/s":
            return None if sdim is None else sdim / Dim(s=1)
        if kind in ("rad/s", "N.s/m"):
            return dimension_of(kind)
        if kind == "speed":
            diff = y.get("differentiate")
            if diff is not None and diff.value is True:
                return None if sdim is None else sdim / Dim(s=1)
            return sdim
        return None  # pragma: no cover

    def limit(self, y: Y, vdim, kind) -> float:
        v = F.quantity(y, vdim, what="a limit")
        if kind == "1" and isinstance(y.value, (int, float)) and abs(v) > 1:
            raise y.error(
                f"a plain number {y.value!r} for a ratio means {v * 100:g} %; "
                f"write it with a unit (e.g. '{y.value} %') or as a fraction"
            )
        return v

    def options(self, y: Y, metric: str, extra, sdim) -> dict[str, Any]:
        o: dict[str, Any] = {}
        for key in extra:
            c = y.get(key)
            if c is None:
                continue
            if key == "band":
                o["band"] = self.band(c, metric)
            elif key == "window":
                o["window"] = self.window(c)
            elif key in ("t0", "time"):
                o[key] = F.quantity(c, "s")
            elif key in ("fmin", "fmax"):
                o[key] = F.quantity(c, "Hz", positive=True)
            elif key == "target":
                o[key] = F.quantity(c, sdim)
            elif key == "level":
                o[key] = F.quantity(c, DIMENSIONLESS, positive=True, what="a level (e.g. '95 %')")
                if o[key] > 1:
                    raise c.error(f"expected a level up to 100 % of the peak, got {c.value!r}")
            elif key == "threshold":
                o[key] = F.quantity(c, sdim, nonneg=True)
            elif key == "v_min":
                o[key] = F.quantity(c, "m/s", nonneg=True)
            elif key == "mass":
                o[key] = F.quantity(c, "kg", nonneg=True)
            elif key == "direction":
                o[key] = F.choice(c, ("both", "positive", "negative"), "direction of rotation")
            elif key in ("reference", "column", "speed", "velocity"):
                v = F.text(c, "a signal name")
                o[key] = v
            elif key == "against":
                p = Path(F.text(c, "a CSV file"))
                o[key] = p if p.is_absolute() else self.base_dir / p
                self.against_file(y, c, o[key])
            elif key in ("differentiate", "normalise"):
                o[key] = F.boolean(c)
            elif key == "final":
                o[key] = F.choice(c, ("signal", "reference"), "final value source")
            elif key == "relative_to":
                o[key] = F.choice(c, ("initial", "final"), "undershoot reference")
        if "fmin" in o and "fmax" in o and o["fmin"] >= o["fmax"]:
            raise y.get("fmin").error("fmin must be below fmax")
        return o

    def against_file(self, y: Y, c: Y, path: Path) -> None:
        """An ``against`` CSV is read now, so that a bad file or a missing column is an
        error at the check's line before the run, not a failed check after it."""
        from ..results.csvio import read_csv

        try:
            data = read_csv(path)
        except InputError as e:
            raise c.error(f"against file {c.value!r}: {e}") from None
        cy = y.get("column") or y.get("signal")
        col = cy.value if cy is not None and isinstance(cy.value, str) else None
        if col is not None and data.resolve(col) is None:
            raise cy.error(
                f"the against file {c.value!r} has no column '{col}'; its columns: "
                f"{', '.join(data.signals)}"
            )

    def band(self, c: Y, metric: str):
        """rise_time: ``10-90 %`` / ``[5 %, 95 %]``; settling_time: ``2 %``."""
        if metric == "settling_time":
            v = F.quantity(c, DIMENSIONLESS, positive=True, what="a band (e.g. '2 %')")
            if not v < 1:
                raise c.error(f"expected a band below 100 % (e.g. '2 %'), got {c.value!r}")
            return v
        if c.is_list:
            if len(c.value) != 2:
                raise c.error("expected two percentages, e.g. [10 %, 90 %]")
            lo, hi = (F.quantity(x, DIMENSIONLESS) for x in c.value)
        elif isinstance(c.value, str):
            m = re.match(r"^\s*([\d.]+)\s*%?\s*(?:-|–|to|\.\.)\s*([\d.]+)\s*%\s*$", c.value)
            if not m:
                raise c.error(f"expected a band like '10-90 %' or [5 %, 95 %], got {c.value!r}")
            try:
                lo, hi = float(m.group(1)) / 100, float(m.group(2)) / 100
            except ValueError:
                raise c.error(f"cannot read the band {c.value!r}") from None
        else:
            raise c.error(
                f"expected a band like '10-90 %' or [5 %, 95 %], got {F.type_name(c.value)}"
            )
        if not 0 <= lo < hi <= 1:
            raise c.error(f"expected 0 % <= low < high <= 100 %, got {c.value!r}")
        return (lo, hi)

    def window(self, c: Y):
        """``[t1, t2]`` seconds; ``t2`` may be ``end``; or ``{last: 0.1 s}``."""
        if c.is_map:
            F.check_keys(c, ("last", "from", "to"), (), "a window")
            if c.get("last") is not None:
                if len(c.value) > 1:
                    raise c.error("'last' cannot be combined with 'from'/'to'")
                return ("last", F.quantity(c.get("last"), "s", positive=True))
            t1 = F.quantity(c.get("from"), "s") if c.get("from") is not None else None
            t2 = F.quantity(c.get("to"), "s") if c.get("to") is not None else None
        elif c.is_list and len(c.value) == 2:
            a, b = c.value
            t1 = F.quantity(a, "s")
            t2 = (
                None
                if (isinstance(b.value, str) and b.value.strip() == "end")
                else F.quantity(b, "s")
            )
        else:
            raise c.error("expected a window [t1, t2] (seconds; t2 may be 'end') or {last: 0.1 s}")
        if t1 is not None and t2 is not None and not t2 > t1:
            raise c.error(f"the window's end must be after its start, got {F.type_name(c.value)}")
        return (t1, t2)


def validate_variables(
    scenario: Scenario,
    variables: Mapping[str, Iterable[str]],
    causality: Mapping[str, Mapping[str, str]] | None = None,
) -> None:
    """Check that every ``FMU.var`` the scenario names exists: ``variables`` maps FMU
    name -> its variable names (from modelDescription).  With ``causality``
    (FMU -> var -> 'parameter'|'input'|'output'|'local'...), parameters must be
    parameters (or inputs), inputs must be inputs.  Errors name the scenario line."""
    vars_ = {k: set(v) for k, v in variables.items()}
    caus = causality or {}

    def check(section: str, var: str, allowed=None):
        fmu, _, name = var.partition(".")
        key = f"{section}.{var}"
        if fmu not in vars_:
            raise scenario.error(
                key, f"unknown FMU '{fmu}'{suggest(fmu, vars_)}; known: {', '.join(sorted(vars_))}"
            )
        if name not in vars_[fmu]:
            raise scenario.error(
                key, f"FMU '{fmu}' has no variable '{name}'{suggest(name, vars_[fmu])}"
            )
        c = caus.get(fmu, {}).get(name)
        if allowed and c is not None and c not in allowed:
            raise scenario.error(
                key, f"'{var}' has causality '{c}'; {section} need {' or '.join(allowed)}"
            )

    for v in scenario.parameters:
        check("parameters", v, ("parameter", "calculatedParameter", "input"))
    for v in scenario.inputs:
        check("inputs", v, ("input",))
    for v in scenario.record:
        check("record", v)
