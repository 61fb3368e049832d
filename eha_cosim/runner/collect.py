"""The marker a test module uses to turn scenario checks into pytest items
(see :mod:`eha_cosim.runner.pytest_plugin`; kept free of pytest imports)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import InputError

__all__ = ["ScenarioChecks", "find_scenarios", "estimated_cost"]


class ScenarioChecks:
    """The scenario files/directories whose checks become items (relative paths are
    taken from the project root; default ``scenarios/``).  ``build``: build the FMUs
    (or confirm they are up to date) before the first run."""

    _eha_scenario_checks = True

    def __init__(self, *paths, build: bool = True):
        from ..paths import current_project

        root = current_project().root
        self.paths = [Path(p) if Path(p).is_absolute() else root / p for p in paths] or [
            root / "scenarios"
        ]
        self.build = build

    def files(self) -> list[Path]:
        return find_scenarios(self.paths)


def find_scenarios(paths: Iterable[str | os.PathLike[str]] | None = None) -> list[Path]:
    """Scenario files from files and directories (``*.yaml``/``*.yml`` in a directory,
    sorted); default ``scenarios/`` of the current directory, else the project's."""
    if not paths:
        from ..paths import current_project

        d = Path("scenarios")
        paths = [d if d.is_dir() else current_project().scenarios]
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files = sorted([*p.glob("*.yaml"), *p.glob("*.yml")])
            if not files:
                raise InputError("no scenario files (*.yaml) in this directory", str(p))
            out += files
        elif p.is_file():
            out.append(p)
        else:
            raise InputError("no such file or directory", str(p))
    seen, uniq = set(), []
    for p in out:
        k = p.resolve()
        if k not in seen:
            seen.add(k)
            uniq.append(p)
    return uniq


def estimated_cost(path: str | os.PathLike[str]) -> float:
    """A rough cost of running a scenario file, for scheduling only (``check --jobs``
    starts the longest first, so that none is left to run alone at the end): its number
    of macro steps, (stop_time - start_time) / step, with the master's default step when
    the file gives none. 0 when the file does not say (the loader reports what is wrong
    with it when it runs). Cheap: plain YAML, no validation."""
    import yaml

    from ..master.cosim import DEFAULT_STEP
    from ..units import parse_quantity

    try:
        y = yaml.load(Path(path).read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        master = y.get("master") or {}
        step = master.get("step") if isinstance(master, dict) else None
        span = parse_quantity(y["stop_time"], "s") - parse_quantity(y.get("start_time", 0), "s")
        h = DEFAULT_STEP if step is None else parse_quantity(step, "s")
        return max(0.0, span / h) if h > 0 else 0.0
    except Exception:  # anything unreadable here is the loader's to report
        return 0.0
