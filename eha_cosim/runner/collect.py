"""The marker a test module uses to turn scenario checks into pytest items
(see :mod:`eha_cosim.runner.pytest_plugin`; kept free of pytest imports)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["ScenarioChecks"]

PROJECT_ROOT = Path(__file__).resolve().parents[2]


class ScenarioChecks:
    """The scenario files/directories whose checks become items (relative paths are
    taken from the project root; default ``scenarios/``).  ``build``: build the FMUs
    (or confirm they are up to date) before the first run."""

    _eha_scenario_checks = True

    def __init__(self, *paths, build: bool = True):
        self.paths = [Path(p) if Path(p).is_absolute() else PROJECT_ROOT / p for p in paths] \
            or [PROJECT_ROOT / "scenarios"]
        self.build = build

    def files(self) -> list[Path]:
        from .cli import find_scenarios
        return find_scenarios(self.paths)
