"""Where a project's files are: the one resolver every command and module uses.

A *project* is a folder that holds ``modelica/build_fmus.mos`` (the build script), its
``fmus/`` (what the script builds), ``scenarios/`` and ``out/``. It is found, in order:

1. from an explicit root (``eha-cosim --project DIR``, :func:`set_project`, or the
   ``EHA_COSIM_PROJECT`` environment variable);
2. as the nearest ancestor of the input file (a scenario, a CSV) that holds the build
   script;
3. as the nearest ancestor of the current directory that holds it;
4. else the current directory itself.

It is never derived from where the package is installed: an installed package writes
nothing into its own site-packages or checkout.

Output folders are claimed by the command that writes them (:func:`claim_output_dir`): a
folder remembers its owner in a marker file, a rerun of the same command replaces its
own files, and another command refuses to write there unless told to (``--overwrite``).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "Project",
    "BUILD_SCRIPT",
    "OWNER_FILE",
    "find_project",
    "set_project",
    "current_project",
    "explicit_project",
    "project_of",
    "claim_output_dir",
    "output_owner",
]

#: the file that marks a project's root
BUILD_SCRIPT = Path("modelica") / "build_fmus.mos"
_ENV = "EHA_COSIM_PROJECT"
#: the marker file that names the command owning an output folder
OWNER_FILE = ".eha-cosim-owner"
_explicit: Path | None = None


@dataclass(frozen=True)
class Project:
    """The folders of one project (absolute paths)."""

    root: Path

    @property
    def build_script(self) -> Path:
        return self.root / BUILD_SCRIPT

    @property
    def modelica(self) -> Path:
        return self.root / "modelica"

    @property
    def fmus(self) -> Path:
        return self.root / "fmus"

    @property
    def scenarios(self) -> Path:
        return self.root / "scenarios"

    @property
    def out(self) -> Path:
        return self.root / "out"

    @property
    def docs(self) -> Path:
        return self.root / "docs"


def _marked_ancestor(start: Path) -> Path | None:
    start = start.resolve()
    if start.is_file() or not start.exists():
        start = start.parent
    for d in (start, *start.parents):
        if (d / BUILD_SCRIPT).is_file():
            return d
    return None


def set_project(root: str | os.PathLike | None) -> None:
    """Fix the project root for this process (``--project``); None forgets it."""
    global _explicit
    _explicit = None if root is None else Path(root).resolve()


def explicit_project() -> Path | None:
    """The root fixed by :func:`set_project`, or None."""
    return _explicit


@contextmanager
def project_of(
    start: str | os.PathLike | None, root: str | os.PathLike | None = None
) -> Iterator[Project]:
    """Within the block, every module's :func:`current_project` is ``root``, else the
    project of the input file ``start`` (else unchanged): one command's files all come
    from one project, whatever the current directory.  The previous root is restored."""
    previous = _explicit
    if root is not None:
        set_project(root)
    elif start is not None:
        set_project(find_project(start).root)
    try:
        yield current_project()
    finally:
        set_project(previous)


def find_project(start: str | os.PathLike | None = None) -> Project:
    """The project an input file (or the current directory) belongs to."""
    if _explicit is not None:
        return Project(_explicit)
    env = os.environ.get(_ENV)
    if env:
        return Project(Path(env).resolve())
    for origin in ([Path(start)] if start is not None else []) + [Path.cwd()]:
        found = _marked_ancestor(origin)
        if found is not None:
            return Project(found)
    return Project(Path.cwd().resolve())


def current_project() -> Project:
    """The project of the current directory (or the explicit one)."""
    return find_project(None)


def output_owner(directory: str | os.PathLike) -> str | None:
    """The command that owns an output folder (its marker), or None."""
    try:
        return (Path(directory) / OWNER_FILE).read_text(encoding="utf-8").strip() or None
    except (FileNotFoundError, NotADirectoryError):
        return None


def claim_output_dir(directory: str | os.PathLike, owner: str, *, overwrite: bool = False) -> Path:
    """Make ``directory`` the output folder of ``owner`` (e.g. ``"run step_inertia
    cosim"``) and return it.

    A new or empty folder, or one this owner wrote before, is taken. A folder that holds
    anything else (another command's results, or files no command of this project wrote)
    is an error (:class:`FileExistsError`) unless ``overwrite``: nothing is replaced
    behind the user's back. Nothing is deleted here: the owner replaces its own files.
    """
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise NotADirectoryError(20, "exists and is not a folder", str(d))
    previous = output_owner(d)
    if previous != owner and not overwrite and d.is_dir() and any(d.iterdir()):
        what = (
            f"holds the results of '{previous}'"
            if previous
            else "is not empty and was not written by this command"
        )
        raise FileExistsError(
            17,
            f"{what}; this is '{owner}': give another output folder, "
            f"or --overwrite to replace them",
            str(d),
        )
    d.mkdir(parents=True, exist_ok=True)
    if previous != owner:
        from .atomic import atomic_write_text

        atomic_write_text(d / OWNER_FILE, owner + "\n")
    return d
