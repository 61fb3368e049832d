"""The scenario runner: a scenario YAML in, a :class:`RunOutcome` and result files out.

    import eha_cosim
    out = eha_cosim.run("scenarios/step_inertia.yaml")   # = runner.run_scenario(...)
    print(out.status, [(c["name"], c["value"], c["status"]) for c in out.checks])

CLI: ``eha-cosim run SCENARIO.yaml`` and ``eha-cosim check [PATHS...]``
(:mod:`eha_cosim.runner.cli`); pytest items per check:
:mod:`eha_cosim.runner.pytest_plugin`.
"""

from .core import (DEFAULT_ALGORITHM, DEFAULT_STEP, STANDARD_RECORD, RunOutcome, build_system,
                   default_out_dir, parse_assignment, run_scenario)
from .progress import ProgressBar

__all__ = ["run_scenario", "RunOutcome", "build_system", "default_out_dir", "parse_assignment",
           "ProgressBar", "DEFAULT_STEP", "DEFAULT_ALGORITHM", "STANDARD_RECORD",
           "find_scenarios"]


def find_scenarios(paths=None):
    """Scenario files from files and directories (``*.yaml``/``*.yml``, sorted; default
    ``scenarios/`` of the current directory, else of the project)."""
    from .cli import find_scenarios as _f
    return _f(paths)
