"""Shared fixtures: the FMUs built from modelica/ by the project's own .mos script."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# broken scenarios on purpose (tests/test_bad_inputs.py reads them): not items of the
# scenario plugin, which collects every YAML of a scenario's shape
collect_ignore_glob = ["bad_inputs/*"]
FMU_DIR = ROOT / "fmus"
COMPONENTS = ["Controller", "Servomotor", "Hydraulics", "LoadBench"]
SYSTEMS = ["ClosedLoop", "OpenLoop"]


@pytest.fixture(autouse=True)
def _working_directory_kept():
    """A test that leaves the working directory changed fails itself, and the directory
    is put back: otherwise every later test that resolves a relative path fails instead
    (fmpy changes it while it loads an FMU's library, not safely across threads)."""
    before = os.getcwd()
    yield
    after = os.getcwd()
    if after != before:
        os.chdir(before)
        pytest.fail(f"the test left the working directory changed: {before} -> {after}")


@pytest.fixture(scope="session")
def fmu_dir():
    """Build (or confirm up to date) every FMU of modelica/build_fmus.mos into fmus/."""
    from eha_cosim.fmubuild.mos import run_script

    run_script(ROOT / "modelica" / "build_fmus.mos", log=lambda *_: None)
    return FMU_DIR


@pytest.fixture(scope="session")
def eha_sources():
    from eha_cosim.fmubuild import frontend

    return frontend.load([ROOT / "modelica" / "EHA" / "package.mo"])
