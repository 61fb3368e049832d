"""eha_cosim.exchange: models in and out of other FMI/SSP tool chains (docs/exchange.md).

- :mod:`.libcosim`   our component FMUs + our connection graph in DNV's libcosim
- :mod:`.fmpy_sim`   one FMU (monolithic system, container) under ``fmpy.simulate_fmu``
- :mod:`.interface`  check a foreign FMU's interface against the connection graph
- :mod:`.me`         Model Exchange FMUs (e.g. CasADi's FMI 3.0 ME export) as CS FMUs
- :mod:`.ssp`        ``export-ssp`` / SSP import (ours and other tools' SSD files)
- :mod:`.container`  ``export-fmu``: the coupled system as one container FMU
- :mod:`.sources`    the scenario's input signals as one small FMU (inside the container)
- :mod:`.cli`        the ``export-ssp`` and ``export-fmu`` commands

Submodules are imported on first use (libcosimpy, pythonfmu and lxml are optional).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "run_libcosim": ".libcosim",
    "run_libcosim_ssp": ".libcosim",
    "ToolResult": ".libcosim",
    "simulate_fmu_fmpy": ".fmpy_sim",
    "simulate_scenario_fmpy": ".fmpy_sim",
    "check_interface": ".interface",
    "require_interface": ".interface",
    "InterfaceError": ".interface",
    "InterfaceProblem": ".interface",
    "export_ssp": ".ssp",
    "read_ssp": ".ssp",
    "run_ssp": ".ssp",
    "load_ssp_scenario": ".ssp",
    "validate_ssp": ".ssp",
    "export_container_fmu": ".container",
    "wrap_model_exchange": ".me",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'eha_cosim.exchange' has no attribute {name!r}")
    return getattr(importlib.import_module(mod, __name__), name)
