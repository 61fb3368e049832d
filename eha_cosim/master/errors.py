"""Errors raised by the co-simulation master.

`MasterError` derives from `eha_cosim.errors.InputError` when that module exists, so a
CLI that turns InputError into a clean message (no traceback) handles these too.
"""
from __future__ import annotations

try:  # the project's common error base, if it exists
    from eha_cosim.errors import InputError as _Base  # type: ignore
except Exception:  # pragma: no cover - depends on what the rest of the project has
    _Base = Exception


class MasterError(_Base):
    """A request the master cannot honour: bad system description, bad name, missing capability."""


class SystemDescriptionError(MasterError):
    """A connection or name that does not match an FMU's modelDescription."""


class CapabilityError(MasterError):
    """An algorithm option needs a capability an FMU does not declare."""


__all__ = ["MasterError", "SystemDescriptionError", "CapabilityError"]
