"""A user's recording of the rig: column and unit mapping, resampling onto the analysis grid.

Real recordings come with their own column names, units and sampling. A *mapping* names,
for each channel of the EHA (``eha.CHANNELS``: ``x``, ``w``, ``p_a`` ...), the file's
column and, when the header does not say it, its unit::

    --columns time=t_s,x=pos_mm[mm],p_a=pA[bar],w=speed[rpm],x_ref=ref[mm]

or the same as a YAML file (``--columns map.yaml``)::

    time: t_s
    x: {column: pos_mm, unit: mm}
    p_a: pA [bar]

Without a mapping the file is read in the project's measured-data format
(``time[s],x[mm],...``, docs/design.md). Outputs are resampled onto a uniform grid (bin
means where the recording is denser than the grid, linear interpolation where it is
sparser or non-uniform); commands (``x_ref``, ``u_cmd``, ``T_ext``) drive the simulation
as recorded, held between samples as a real-time target holds them.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..eha import CHANNELS
from ..errors import InputError, suggest
from ..results.csvio import read_csv
from ..units import describe_dimension, dimension_of, parse_unit

__all__ = [
    "OUTPUTS",
    "INPUTS",
    "Recording",
    "parse_columns",
    "load_mapping",
    "read_recording",
    "resample",
    "uniform_grid",
]

#: compared outputs: channel -> the co-simulation variable
OUTPUTS = {
    "x": "LoadBench.x_lvdt",
    "w": "Servomotor.w",
    "i": "Servomotor.i",
    "p_a": "Hydraulics.p_a",
    "p_b": "Hydraulics.p_b",
    "p_acc": "Hydraulics.p_acc",
}
#: measured commands that drive the simulation: channel -> the co-simulation input
INPUTS = {"x_ref": "Controller.x_ref", "u_cmd": "Servomotor.u_cmd", "T_ext": "LoadBench.T_ext"}
#: the command each system needs
REQUIRED_INPUT = {"closed_loop": "x_ref", "open_loop": "u_cmd"}

_FIELD = re.compile(r"^\s*(?P<col>[^\[\]]+?)\s*(?:\[(?P<unit>[^\]]*)\])?\s*$")


@dataclass
class Recording:
    """One recording in SI: ``signals`` by channel name, on the file's own ``time``."""

    path: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    notes: list[str] = field(default_factory=list)

    @property
    def outputs(self) -> list[str]:
        return [c for c in OUTPUTS if c in self.signals]

    def sampling(self) -> dict:
        dt = np.diff(self.time)
        med = float(np.median(dt))
        return {
            "samples": int(self.time.size),
            "t0": float(self.time[0]),
            "t1": float(self.time[-1]),
            "median_interval": med,
            "uniform": bool(np.max(np.abs(dt - med)) <= 1e-3 * med),
        }


def _check_channel(ch: str, where, key):
    if ch not in CHANNELS:
        raise InputError(
            f"unknown channel '{ch}'{suggest(ch, CHANNELS.names)}; expected one "
            f"of: {', '.join(CHANNELS.names)}",
            where,
            key=key,
        )


def parse_columns(text: str, where="--columns") -> dict[str, tuple[str, str | None]]:
    """``"time=t_s,x=pos_mm[mm]"`` -> ``{"time": ("t_s", None), "x": ("pos_mm", "mm")}``."""
    out: dict[str, tuple[str, str | None]] = {}
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        if "=" not in item:
            raise InputError(f"'{item}': expected CHANNEL=COLUMN or CHANNEL=COLUMN[unit]", where)
        ch, spec = (s.strip() for s in item.split("=", 1))
        _check_channel(ch, where, ch)
        m = _FIELD.match(spec)
        if m is None or not m.group("col"):
            raise InputError(
                f"'{item}': expected CHANNEL=COLUMN or CHANNEL=COLUMN[unit]", where, key=ch
            )
        if ch in out:
            raise InputError(f"channel '{ch}' mapped twice", where, key=ch)
        out[ch] = (m.group("col").strip(), m.group("unit"))
    return out


def load_mapping(path) -> dict[str, tuple[str, str | None]]:
    """A YAML mapping file (see the module doc); errors name the file and the key."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        raise InputError(f"not valid YAML: {e}", path, None if line is None else line + 1) from None
    if isinstance(data, dict) and set(data) == {"columns"}:
        data = data["columns"]
    if not isinstance(data, dict) or not data:
        raise InputError("expected a mapping CHANNEL: COLUMN (or {column: ..., unit: ...})", path)
    out: dict[str, tuple[str, str | None]] = {}
    for ch, spec in data.items():
        ch = str(ch)
        _check_channel(ch, path, ch)
        if isinstance(spec, dict):
            extra = set(spec) - {"column", "unit"}
            if "column" not in spec or extra:
                raise InputError("expected {column: NAME, unit: UNIT}", path, key=ch)
            out[ch] = (str(spec["column"]), None if spec.get("unit") is None else str(spec["unit"]))
        elif isinstance(spec, str):
            out[ch] = parse_columns(f"{ch}={spec}", path)[ch]
        else:
            raise InputError("expected a column name or {column: NAME, unit: UNIT}", path, key=ch)
    return out


def mapping_from_option(value: str | None):
    """``--columns``: a YAML file when the value names one, else the inline form."""
    if value is None:
        return None
    if value.endswith((".yaml", ".yml")) or (os.path.sep in value and Path(value).is_file()):
        if not Path(value).is_file():
            raise InputError("mapping file not found", value)
        return load_mapping(value)
    return parse_columns(value)


def read_recording(path, mapping: dict[str, tuple[str, str | None]] | None = None) -> Recording:
    """Read one recording into SI channels; ``mapping`` as :func:`parse_columns` returns."""
    path = os.fspath(path)
    if not Path(path).is_file():
        raise InputError("recording not found", path)
    if mapping is None:
        res = read_csv(path, channels=CHANNELS)
        sig = {k: np.asarray(v, float) for k, v in res.signals.items() if k in CHANNELS}
        rec = Recording(path, np.asarray(res.time, float), sig)
    else:
        tcol, tunit = mapping.get("time", ("time", None))
        res = read_csv(path, time_column=tcol)
        header_units = res.meta.get("header_units", {})
        t = np.asarray(res.time, float) * _factor("time", tcol, tunit, header_units, path)
        sig = {}
        for ch, (col, unit) in mapping.items():
            if ch == "time":
                continue
            if col not in res.signals:
                raise InputError(
                    f"no column '{col}' for channel {ch}"
                    f"{suggest(col, list(res.signals))}; columns: "
                    f"{', '.join([tcol, *res.signals])}",
                    path,
                    1,
                    key=col,
                )
            f = _factor(ch, col, unit, header_units, path)
            sig[ch] = np.asarray(res.signals[col], float) * f
        rec = Recording(path, t, sig)
    if not rec.outputs:
        raise InputError(
            f"no output channel to compare: expected at least one of "
            f"{', '.join(OUTPUTS)} (channels read: {', '.join(rec.signals) or '-'})",
            path,
            1,
        )
    if rec.time.size < 20:
        raise InputError(f"only {rec.time.size} samples: too few to identify from", path)
    s = rec.sampling()
    if not s["uniform"]:
        rec.notes.append(f"non-uniform time (median interval {s['median_interval'] * 1e3:.3g} ms)")
    return rec


def _factor(ch, col, unit, header_units, path) -> float:
    """Scale to SI for a mapped column: the mapping's unit, checked against the channel."""
    if unit is None:
        # the header's unit (already applied by read_csv) or SI
        hu = header_units.get(col)
        if hu is not None and ch in CHANNELS:
            have, want = dimension_of(hu), dimension_of(CHANNELS.si_unit(ch))
            if have != want:
                raise InputError(
                    f"column '{col}' has the unit [{hu}] ({describe_dimension(have)}"
                    f"), channel {ch} is {describe_dimension(want)}",
                    path,
                    1,
                    key=col,
                )
        return 1.0
    if col in header_units:
        raise InputError(
            f"column '{col}' already has the unit [{header_units[col]}] in its "
            f"header; give no unit in the mapping",
            path,
            1,
            key=col,
        )
    factor, dim = parse_unit(unit)
    expected = dimension_of(CHANNELS.si_unit(ch))
    if dim != expected:
        raise InputError(
            f"unit [{unit}] for channel {ch} is {describe_dimension(dim)}, expected "
            f"{describe_dimension(expected)}",
            path,
            1,
            key=col,
        )
    return factor


def uniform_grid(t0: float, t1: float, rate: float) -> np.ndarray:
    n = int(np.floor((t1 - t0) * rate + 1e-9)) + 1
    return t0 + np.arange(n) / rate


def resample(t: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``y(t)`` on ``grid``. A recording denser than the grid is first averaged over each
    grid cell (no aliasing of its noise), the mean placed at the cell's mean sample time;
    the points are then interpolated linearly onto the grid (exact on a ramp, also for a
    non-uniform clock)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if grid.size < 2 or t.size < 2:
        return np.interp(grid, t, y)
    cell = float(grid[1] - grid[0])
    if float(np.median(np.diff(t))) > 0.75 * cell:
        return np.interp(grid, t, y)
    edges = np.concatenate([grid - 0.5 * cell, [grid[-1] + 0.5 * cell]])
    idx = np.searchsorted(edges, t, side="right") - 1
    keep = (idx >= 0) & (idx < grid.size)
    idx, tk, yk = idx[keep], t[keep], y[keep]
    count = np.bincount(idx, minlength=grid.size)
    full = count > 0
    t_mean = np.bincount(idx, weights=tk, minlength=grid.size)[full] / count[full]
    y_mean = np.bincount(idx, weights=yk, minlength=grid.size)[full] / count[full]
    return np.interp(grid, t_mean, y_mean)
