"""Where a result came from, for ``summary.json``: the package and its dependencies'
versions, the FMUs' and the scenario's hashes, the seed and the command line.

Cheap on purpose (it is part of every run): versions come from the installed
distributions' metadata (no import), FMU hashes are cached per file, size and mtime.
"""

from __future__ import annotations

import hashlib
import os
import platform
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["provenance", "file_sha256", "DEPENDENCIES"]

#: the distributions whose versions decide a result
DEPENDENCIES = (
    "numpy",
    "scipy",
    "fmpy",
    "matplotlib",
    "PyYAML",
    "lxml",
    "pymoca",
    "casadi",
    "pyarrow",
)

_HASHES: dict[tuple[str, int, int], str] = {}


def file_sha256(path: str | os.PathLike) -> str | None:
    """The SHA-256 of a file (cached while its size and mtime stay), None if unreadable."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        _HASHES[key] = h.hexdigest()
    return _HASHES[key]


def _versions() -> dict[str, str | None]:
    """The versions (read once per process: the modules a process has loaded do not
    change with a later install, and reading the metadata costs about 15 ms a run)."""
    global _VERSIONS
    if _VERSIONS is None:
        _VERSIONS = _read_versions()
    return dict(_VERSIONS)


_VERSIONS: dict[str, str | None] | None = None


def _read_versions() -> dict[str, str | None]:
    from importlib import metadata

    from ..version import __version__

    out: dict[str, str | None] = {"eha-cosim": __version__, "python": platform.python_version()}
    for d in DEPENDENCIES:
        try:
            out[d] = metadata.version(d)
        except metadata.PackageNotFoundError:
            out[d] = None
    return out


def provenance(
    scenario,
    fmus: Mapping[str, Any],
    *,
    parameters: Mapping | None = None,
    seed: int | None = None,
    argv: list[str] | None = None,
) -> dict:
    """The ``provenance`` record of a run of ``scenario`` on ``fmus`` ({name: path})."""
    text_hash = None
    if scenario.path is not None and Path(scenario.path).is_file():
        text_hash = file_sha256(scenario.path)
    return {
        "versions": _versions(),
        "fmus": {n: {"path": str(p), "sha256": file_sha256(p)} for n, p in fmus.items()},
        "scenario_file": None if scenario.path is None else str(scenario.path),
        "scenario_sha256": text_hash,
        "parameter_overrides": dict(parameters or {}),
        "seed": seed,
        "seed_note": "the scenario has no random element" if seed is None else None,
        "command_line": list(sys.argv if argv is None else argv),
        "cwd": os.getcwd(),
        "platform": platform.platform(),
    }
