"""Scenarios: YAML (with line numbers) -> validated :class:`Scenario` objects.

from eha_cosim.scenario import load_scenario
sc = load_scenario("scenarios/step_inertia.yaml")
sc.inputs["Controller.x_ref"](0.1)      # -> 0.02
"""

from .schema import (
    ALGORITHMS,
    DEFAULT_SYSTEMS,
    METRICS,
    ROLES,
    Check,
    MasterSettings,
    Scenario,
    default_fmu_dir,
    load_scenario,
    parse_scenario,
    validate_variables,
)
from .signals import (
    SIGNAL_TYPES,
    Chirp,
    Constant,
    HeldTable,
    Ramp,
    Signal,
    Sine,
    Square,
    Step,
    Table,
    make_signal,
)
from .yamlnodes import Y, load_yaml, load_yaml_file

__all__ = [
    "load_scenario",
    "parse_scenario",
    "validate_variables",
    "Scenario",
    "MasterSettings",
    "Check",
    "default_fmu_dir",
    "ALGORITHMS",
    "DEFAULT_SYSTEMS",
    "METRICS",
    "ROLES",
    "Signal",
    "Constant",
    "Step",
    "Ramp",
    "Square",
    "Sine",
    "Chirp",
    "Table",
    "HeldTable",
    "make_signal",
    "SIGNAL_TYPES",
    "Y",
    "load_yaml",
    "load_yaml_file",
]
