"""Result files: ``result.mat``, ``summary.json``, PNG plots — each written atomically.

``write_result_files(out_dir, result, scenario=None, checks=None)`` writes the set a run
produces (``result.csv``, ``result.mat``, ``summary.json``, ``position.png``,
``speed.png``, ``pressures.png``, ``bode.png`` for a chirp input).  ``summary.json`` is
written last, so a directory whose ``summary.json`` says ``"complete": true`` holds a
complete set.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from ..units import to_unit
from .atomic import atomic_open, atomic_write_bytes
from .csvio import write_csv
from .result import Result, as_result

__all__ = [
    "write_mat",
    "write_summary",
    "json_safe",
    "plot_position",
    "plot_speed",
    "plot_pressures",
    "plot_bode",
    "plot_checks",
    "check_band",
    "write_plots",
    "write_result_files",
    "mat_name",
    "preload_writers",
    "PLOT_FILES",
]

#: the plots :func:`write_plots` can draw, in the order it draws them
PLOT_FILES = ("position.png", "speed.png", "pressures.png", "bode.png", "checks.png")


def preload_writers(plots: bool = True) -> None:
    """Import what writing the files takes (pyarrow for result.csv, matplotlib's figure
    and Agg canvas for the plots: about 0.4 s together), e.g. before forking processes
    that share the drawing, so that they do not import it each. Nothing else."""
    try:
        import pyarrow  # noqa: F401
        import pyarrow.csv  # noqa: F401
    except ImportError:  # write_csv's pure-Python path
        pass
    if plots:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401


def mat_name(name: str) -> str:
    """A MATLAB-valid variable name for a signal (``LoadBench.x`` -> ``LoadBench_x``)."""
    s = re.sub(r"\W", "_", name)
    if not s or not s[0].isalpha():
        s = "v_" + s
    return s[:63]


def write_mat(path, result, *, extra: Mapping[str, Any] | None = None) -> None:
    """``result.mat`` (MATLAB 5 format): ``time`` and one variable per signal (SI units,
    names made MATLAB-valid, column vectors), plus ``names`` (the original names, in the
    order of ``signals``) and ``units`` (cell arrays of text). Written by
    :func:`_mat5_bytes` when every signal is a vector of doubles (a run's result; no
    scipy import, 0.2 s); anything else (``extra``, text or integer signals) by
    scipy.io.savemat, uncompressed (zlib took a third of a long run's file time for a
    few hundred kB saved)."""
    result = as_result(result)
    d: dict[str, Any] = {"time": result.time}
    names, units = [], []
    for k, v in result.signals.items():
        n = mat_name(k)
        base, i = n, 2
        while n in d:
            n = f"{base[:60]}_{i}"
            i += 1
        d[n] = v
        names.append(k)
        units.append(result.units.get(k, ""))
    data = None if extra else _mat5_bytes(d, {"names": names, "units": units})
    if data is None:
        from scipy.io import savemat

        d["names"] = np.array(names, dtype=object)
        d["units"] = np.array(units, dtype=object)
        for k, v in (extra or {}).items():
            d[mat_name(k)] = v
        buf = io.BytesIO()
        savemat(buf, d, do_compression=False, oned_as="column")
        data = buf.getvalue()
    atomic_write_bytes(path, data)


# MATLAB 5 MAT-file (MathWorks, "MAT-File Format", level 5): a 128-byte header, then one
# data element per variable; an element is a tag (uint32 type, uint32 byte count) and its
# data padded to 8 bytes; a variable is a miMATRIX element holding the array flags
# (class), the dimensions, the name and the values (column-major).
_MI_INT8, _MI_INT32, _MI_UINT32, _MI_DOUBLE, _MI_MATRIX, _MI_UTF8 = 1, 5, 6, 9, 14, 16
_MX_CELL, _MX_CHAR, _MX_DOUBLE = 1, 4, 6
_MAT5_MAX = 2**31  # bytes in one element: larger results go to scipy (which says why)


def _mat5_element(kind: int, payload: bytes) -> bytes:
    return np.array([kind, len(payload)], "<u4").tobytes() + payload + b"\0" * (-len(payload) % 8)


def _mat5_matrix(cls: int, dims: tuple[int, ...], name: str, body: bytes) -> bytes:
    flags = np.array([cls, 0], "<u4").tobytes()
    return _mat5_element(
        _MI_MATRIX,
        _mat5_element(_MI_UINT32, flags)
        + _mat5_element(_MI_INT32, np.array(dims, "<i4").tobytes())
        + _mat5_element(_MI_INT8, name.encode("ascii"))
        + body,
    )


def _mat5_text(text: str, name: str = "") -> bytes:
    """A char array: 1 x len (0 x 0 when empty, as MATLAB writes ''), UTF-8."""
    raw = text.encode("utf-8")
    if len(raw) != len(text):  # dims count characters; keep MATLAB's reading exact
        raise ValueError("non-ASCII text")
    return _mat5_matrix(
        _MX_CHAR, (1, len(text)) if text else (0, 0), name, _mat5_element(_MI_UTF8, raw)
    )


def _mat5_bytes(columns: Mapping[str, Any], texts: Mapping[str, list[str]]) -> bytes | None:
    """The MAT-file of ``columns`` (name -> 1-D float64 array, a column vector each) and
    ``texts`` (name -> list of ASCII text, a column cell array each); None when a column
    is not a vector of doubles, a text is not ASCII, or the file would be too large
    (the caller then uses scipy.io.savemat)."""
    header = b"MATLAB 5.0 MAT-file, written by eha-cosim"  # no date: the same run, the same bytes
    parts = [
        header.ljust(116, b" ")[:116],
        b"\0" * 8,  # no subsystem data
        np.array([0x0100], "<u2").tobytes(),  # version
        b"IM",  # the little-endian indicator ('MI' read as a little-endian uint16)
    ]
    try:
        for name, v in columns.items():
            a = np.asarray(v)
            if a.ndim != 1 or a.dtype != np.float64 or a.nbytes >= _MAT5_MAX:
                return None
            values = _mat5_element(_MI_DOUBLE, a.astype("<f8").tobytes())
            parts.append(_mat5_matrix(_MX_DOUBLE, (a.size, 1), name, values))
        for name, items in texts.items():
            cells = b"".join(_mat5_text(t) for t in items)
            parts.append(_mat5_matrix(_MX_CELL, (len(items), 1), name, cells))
    except (ValueError, UnicodeEncodeError):
        return None
    return b"".join(parts)


def json_safe(obj):
    """Plain JSON data: numpy scalars/arrays to Python, non-finite floats to strings,
    paths to strings."""
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isfinite(v):
            return v
        return "nan" if v != v else ("inf" if v > 0 else "-inf")
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if obj is None or isinstance(obj, (str, int, bool)):
        return obj
    return str(obj)


def write_summary(path, summary: Mapping[str, Any]) -> None:
    """``summary.json``, atomically, with non-finite numbers as strings."""
    text = json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n"
    with atomic_open(path, "w") as fh:
        fh.write(text)


# ---------------------------------------------------------------------------------------
# plots


class _Figures:
    """``subplots(...)`` like pyplot's, on matplotlib's object API: no pyplot import
    (0.3 s) and no global figure registry to close."""

    @staticmethod
    def subplots(nrows=1, ncols=1, *, figsize=None, squeeze=True, **kw):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        return fig, fig.subplots(nrows, ncols, squeeze=squeeze, **kw)


def _plt():
    return _Figures


def _save(fig, path) -> None:
    buf = io.BytesIO()
    # light PNG compression, no tight bounding box (it draws the figure twice): the
    # drawing is the cost
    fig.savefig(buf, format="png", dpi=110, pil_kwargs={"compress_level": 1})
    atomic_write_bytes(path, buf.getvalue())


def _finish_time_plot(fig, ax, path, ylabel: str, title: str) -> None:
    """Labels, grid, legend and title of a one-axis plot against time; saved to path."""
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    _legend(ax)
    ax.set_title(title)
    _save(fig, path)


def _legend(ax) -> None:
    """Small and translucent, where it hides the least (the curves are decimated, so the
    search for that place is cheap)."""
    ax.legend(loc="best", fontsize=7, framealpha=0.8)


def _channel(result: Result, names: Iterable[str]):
    for n in names:
        r = result.resolve(n)
        if r is not None:
            return r
    return None


def _disp(result: Result, name: str):
    unit = result.channels.display_unit(name)
    v = result.signals[name]
    return (to_unit(v, unit), unit) if unit else (v, result.units.get(name, ""))


# ---------------------------------------------------------------------------------------
# check marks: each check's band (thesis value ± tolerance, or its limits) drawn where
# its signal is plotted, and every check in checks.png

#: SI unit of a check's value -> the unit it is drawn in
_PLOT_UNIT = {"m": "mm", "m/s": "mm/s", "rad/s": "rpm", "Pa": "bar", "s": "ms", "1": "%"}
_MAX_POINTS = 4000  # per curve: a 1100-px-wide PNG cannot show more


def check_band(check: Mapping[str, Any]) -> tuple[float | None, float | None] | None:
    """A check's acceptance band in SI: ``near ± tol`` (relative or absolute) or
    ``[min, max]`` (either may be None: one-sided), None when it has neither."""
    near, tol = check.get("near"), check.get("tol")
    if near is not None and tol is not None:
        half = abs(near) * tol if check.get("tol_relative") else abs(tol)
        return near - half, near + half
    lo, hi = check.get("min"), check.get("max")
    if lo is None and hi is None:
        return None
    return lo, hi


def _plot_unit(si: str | None) -> str | None:
    return _PLOT_UNIT.get(si or "", si or None)


def _in_unit(v, unit):
    return None if v is None else float(to_unit(v, unit)) if unit else float(v)


def _band_text(check, unit) -> str:
    lo, hi = (_in_unit(v, unit) for v in check_band(check))
    u = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        return f"{lo:.4g}–{hi:.4g}{u}"
    return f">= {lo:.4g}{u}" if lo is not None else f"<= {hi:.4g}{u}"


def _mark_label(check, unit=None) -> str:
    """``rise_time_5_95 54–66 ms (thesis §4.2.2.2, Fig. 85 ...)``."""
    src = check.get("source") or ""
    return f"{check['name']} {_band_text(check, unit)}" + (f" ({src})" if src else "")


def _figure_band(check) -> bool:
    """Drawn on the signal's own plot: a thesis figure (value ± tolerance). One-sided
    requirements are shown in checks.png only, where they do not hide the curves."""
    return check.get("near") is not None and check.get("tol") is not None


def _decimated(t, *ys):
    """Every k-th sample so that a curve has at most _MAX_POINTS (min/max kept per block,
    so peaks stay visible)."""
    n = len(t)
    if n <= _MAX_POINTS:
        return (t, *ys)
    k = int(math.ceil(n / (_MAX_POINTS / 2)))
    m = (n // k) * k
    idx = np.arange(0, m, k)
    out = [np.repeat(np.asarray(t)[idx], 2)]
    for y in ys:
        blocks = np.asarray(y, float)[:m].reshape(-1, k)
        out.append(np.column_stack([blocks.min(axis=1), blocks.max(axis=1)]).ravel())
    return tuple(out)


def _plot(ax, t, y, *args, **kw):
    tt, yy = _decimated(t, y)
    return ax.plot(tt, yy, *args, **kw)


def _checks_on(checks, result, names) -> list[dict]:
    """The checks whose signal is one of ``names`` (after channel resolution)."""
    out = []
    for c in checks or ():
        sig = c.get("signal")
        if sig is not None and (sig in names or result.resolve(sig) in names):
            out.append(c)
    return out


def _crossing_time(t, y, level, rising: bool, t_from: float) -> float | None:
    sel = t >= t_from
    tt, yy = t[sel], y[sel]
    hit = np.nonzero(yy >= level if rising else yy <= level)[0]
    return float(tt[hit[0]]) if hit.size else None


def _mark_rise_time(ax, result, x, checks):
    """A rise-time band: the upper level of the check's band must be reached within
    [t_lower + lo, t_lower + hi], t_lower being when the response passes the lower
    level; drawn as a span on the time axis at the upper level."""
    t = result.time
    y = np.asarray(result.signals[x], float)
    for c in checks:
        if c.get("metric") != "rise_time" or not _figure_band(c):
            continue
        lo, hi = check_band(c)
        a, b = c.get("plot_band_levels") or (0.1, 0.9)
        t0 = float(c.get("plot_t0") or 0.0)
        y0 = float(np.interp(t0, t, y))
        y1 = float(np.mean(y[-max(1, len(y) // 20) :]))
        rising = y1 >= y0
        ta = _crossing_time(t, y, y0 + a * (y1 - y0), rising, t0)
        if ta is None:
            continue
        unit = result.channels.display_unit(x)
        level = _in_unit(y0 + b * (y1 - y0), unit)
        left = ta + (lo if lo is not None else 0.0)
        right = ta + (hi if hi is not None else lo if lo is not None else 0.0)
        ax.axvspan(
            left,
            right,
            color="C2",
            alpha=0.2,
            label=f"{c['name']}: {int(round(b * 100))} % reached within "
            f"{_band_text(c, 'ms')} of {int(round(a * 100))} %"
            + (f" ({c['source']})" if c.get("source") else ""),
        )
        ax.axhline(level, color="C2", lw=0.6, ls=":")


def _mark_value_band(ax, check, unit, window=None, color="C2"):
    """A horizontal band (the check's limits, in ``unit``) over the whole axis or over
    its time window."""
    if not _figure_band(check):
        return
    lo, hi = (_in_unit(v, unit) for v in check_band(check))
    y0, y1 = ax.get_ylim()
    lo = y0 if lo is None else lo
    hi = y1 if hi is None else hi
    if window is not None:
        ax.fill_between(
            list(window), [lo, lo], [hi, hi], color=color, alpha=0.3, label=_mark_label(check, unit)
        )
    else:
        ax.axhspan(lo, hi, color=color, alpha=0.2, label=_mark_label(check, unit))


def plot_position(result, path, title: str = "", checks=None) -> bool:
    """Position with reference (mm) against time, the rise-time bands of the checks on
    it, and the load torque (N.m) in a second panel when one acts; False (nothing
    written) if neither position nor reference is in the result."""
    result = as_result(result)
    x = _channel(result, ("x", "LoadBench.x"))
    r = _channel(result, ("x_ref",))
    if x is None and r is None:
        return False
    torque = _channel(result, ("T_ext",))
    if torque is not None and not np.any(np.asarray(result.signals[torque]) != 0):
        torque = None  # no load acts: no panel
    plt = _plt()
    if torque is not None:
        fig, (ax, at) = plt.subplots(
            2, 1, sharex=True, figsize=(8, 6), gridspec_kw={"height_ratios": [3, 1]}
        )
    else:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        at = None
    t = result.time
    if r is not None:
        v, u = _disp(result, r)
        _plot(ax, t, v, "k--", lw=1, label=f"reference {r}")
    if x is not None:
        v, u = _disp(result, x)
        _plot(
            ax,
            t,
            v,
            color="C0",
            lw=1.4,
            label=f"LVDT {x}" if x != "LoadBench.x" else "piston LoadBench.x",
        )
    if (
        x is not None
        and x != "LoadBench.x"
        and "LoadBench.x" in result.signals
        and not np.array_equal(result.signals["LoadBench.x"], result.signals[x])
    ):
        v, u = _disp(result, "LoadBench.x")
        _plot(ax, t, v, color="C1", lw=1.0, ls="-.", label="piston LoadBench.x")
    if x is not None:
        _mark_rise_time(ax, result, x, _checks_on(checks, result, {x, "x"}))
    if at is not None:
        v, u = _disp(result, torque)
        _plot(at, t, v, color="C4", lw=1.1, label=f"load torque {torque}")
        at.set_ylabel(f"torque [{u}]")
        at.grid(True, alpha=0.3)
        _legend(at)
        at.set_xlabel("time [s]")
        ax.set_ylabel("position [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7, framealpha=0.85)
        ax.set_title(title or "position")
        _save(fig, path)
    else:
        _finish_time_plot(fig, ax, path, "position [mm]", title or "position")
    return True


def plot_speed(result, path, title: str = "", checks=None) -> bool:
    """Motor speed (rpm) and piston speed (mm/s, computed from the position if not
    recorded), one panel each for those the result has, with the checks' bands (peak
    speed)."""
    result = as_result(result)
    w = _channel(result, ("w",))
    v = _channel(result, ("v",))
    x = _channel(result, ("x",))
    panels = []
    if w is not None:
        panels.append("w")
    if v is not None or (x is not None and result.time.size > 1):
        panels.append("v")
    if not panels:
        return False
    plt = _plt()
    fig, axes = plt.subplots(
        len(panels), 1, sharex=True, figsize=(8, 3.2 * len(panels) + 0.4), squeeze=False
    )
    axes = list(axes[:, 0])
    t = result.time
    for ax, what in zip(axes, panels):
        if what == "w":
            vals, u = _disp(result, w)
            _plot(ax, t, vals, lw=1.2, label=w)
            ax.set_ylabel(f"motor speed [{u}]")
            for c in _checks_on(checks, result, {w, "w"}):
                if c.get("unit") == "rad/s":
                    _mark_value_band(ax, c, "rpm", c.get("plot_window"))
        else:
            if v is not None:
                vals, u = _disp(result, v)
                _plot(ax, t, vals, lw=1.2, label=v)
            else:
                _plot(ax, t, np.gradient(result.signals[x], t) * 1e3, lw=1.2, label=f"d{x}/dt")
            ax.set_ylabel("piston speed [mm/s]")
            for c in _checks_on(checks, result, {v, "v", "LoadBench.v"} - {None}):
                if c.get("metric") == "peak_speed" or c.get("unit") == "m/s":
                    _mark_value_band(ax, c, "mm/s", c.get("plot_window"))
        ax.grid(True, alpha=0.3)
        _legend(ax)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title or "speed")
    _save(fig, path)
    return True


def plot_pressures(result, path, title: str = "", checks=None) -> bool:
    """Chamber and accumulator pressures (bar, gauge) against time, and the pressure
    checks (holding pressure under load) as bands over their windows."""
    result = as_result(result)
    names = [n for n in (_channel(result, (c,)) for c in ("p_a", "p_b", "p_acc")) if n]
    extra = [
        c["signal"]
        for c in checks or ()
        if c.get("unit") == "Pa" and c.get("signal") in result.signals and c["signal"] not in names
    ]
    names += list(dict.fromkeys(extra))
    if not names:
        return False
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for n in names:
        vals = to_unit(np.asarray(result.signals[n], float), "bar")
        _plot(ax, result.time, vals, lw=1.2, label=n)
    for c in checks or ():
        if c.get("unit") == "Pa" and (
            c.get("signal") in names or result.resolve(c.get("signal") or "") in names
        ):
            _mark_value_band(ax, c, "bar", c.get("plot_window"), color="C3")
    _finish_time_plot(fig, ax, path, "pressure [bar]", title or "pressures")
    return True


def plot_bode(
    fr, path, title: str = "", marks: Mapping[str, float] | None = None, measured=None, checks=None
) -> None:
    """Bode plot of a :class:`~eha_cosim.results.metrics.FrequencyResponse`; ``marks``
    are vertical lines (``{"-3 dB (thesis)": 10.8}``); ``measured`` an optional second
    response drawn dashed; ``checks``: the -3 dB bandwidth checks drawn as frequency
    bands on the magnitude, the -90° ones on the phase."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5))
    a1.semilogx(fr.f, fr.mag_db, lw=1.3, label="model")
    a2.semilogx(fr.f, fr.phase_deg, lw=1.3, label="model")
    if measured is not None:
        a1.semilogx(measured.f, measured.mag_db, "--", lw=1.1, label="measured")
        a2.semilogx(measured.f, measured.phase_deg, "--", lw=1.1, label="measured")
    a1.axhline(-3, color="grey", lw=0.8, ls=":", label="-3 dB")
    a2.axhline(-90, color="grey", lw=0.8, ls=":", label="-90°")
    for label, f in (marks or {}).items():
        for a in (a1, a2):
            a.axvline(f, color="C3", lw=0.8, ls="--")
        a1.text(f, a1.get_ylim()[0], f" {label}", rotation=90, va="bottom", fontsize=8)
    for c in checks or ():
        ax = {"bandwidth_3db": a1, "phase_90_frequency": a2}.get(c.get("metric"))
        if ax is None or not _figure_band(c):
            continue
        lo, hi = check_band(c)
        ax.axvspan(lo, hi, color="C2", alpha=0.2, label=_mark_label(c, "Hz"))
    a1.set_ylabel("magnitude [dB]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(loc="lower left", fontsize=7)
    a1.set_title(title or "frequency response")
    _save(fig, path)


def plot_checks(checks, path, title: str = "") -> bool:
    """Every check of a run, one row each: its band (thesis value ± tolerance, or its
    limits) shaded, the model's value as a dot (green: acceptable, red: not), the
    source (thesis figure or table) as the row's label. False when no check has a
    numeric value and a band."""
    rows = [
        c
        for c in checks or ()
        if isinstance(c.get("value"), (int, float))
        and math.isfinite(c["value"])
        and check_band(c) is not None
    ]
    if not rows:
        return False
    plt = _plt()
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 0.62 * len(rows) + 0.9), squeeze=False)
    for ax, c in zip(axes[:, 0], rows):
        unit = _plot_unit(c.get("unit"))
        val = _in_unit(c["value"], unit)
        lo, hi = (_in_unit(v, unit) for v in check_band(c))
        known = [v for v in (lo, hi, val) if v is not None]
        span = (max(known) - min(known)) or abs(val) or 1.0
        left = min(known) - (0.15 if lo is not None else 0.6) * span
        right = max(known) + (0.15 if hi is not None else 0.6) * span
        ax.axvspan(
            lo if lo is not None else left,
            hi if hi is not None else right,
            color="C2",
            alpha=0.25,
            label="band",
        )
        ok = bool(c.get("ok", c.get("passed")))
        ax.plot([val], [0], "o", color="C2" if c.get("passed") else "C3", ms=6, label="model")
        ax.set_xlim(left, right)
        ax.set_yticks([])
        ax.tick_params(axis="x", labelsize=7)
        status = c.get("status") or ("pass" if ok else "fail")
        ax.set_ylabel(
            f"{c['name']}\n[{unit or '1'}]", rotation=0, ha="right", va="center", fontsize=7
        )
        ax.text(
            1.01,
            0.5,
            f"{status}; {c.get('source') or ''}",
            transform=ax.transAxes,
            fontsize=6.5,
            va="center",
        )
    axes[0, 0].set_title(title or "checks: model value (dot) and acceptance band")
    fig.subplots_adjust(
        left=0.24,
        right=0.62,
        top=1 - 0.45 / fig.get_figheight(),
        bottom=0.35 / fig.get_figheight(),
        hspace=0.9,
    )
    _save(fig, path)
    return True


def write_plots(
    result,
    out_dir,
    *,
    title: str = "",
    chirp_input: str | None = None,
    chirp_output: str | None = None,
    marks=None,
    checks=None,
    only: Iterable[str] | None = None,
) -> list[Path]:
    """position.png, speed.png, pressures.png (those the data allow), checks.png (with
    ``checks``) and, when ``chirp_input`` names the chirp signal, bode.png of
    ``chirp_output`` (default the position) against it.  ``checks``: the evaluated checks
    (:func:`~eha_cosim.results.metrics.evaluate_check`), each with ``unit`` (the SI unit
    of its value) and optionally ``plot_window``, ``plot_t0`` and ``plot_band_levels``;
    their bands are drawn where their signals are.  ``only``: draw just these of
    :data:`PLOT_FILES` (two processes can share the drawing).  Returns the files
    written."""
    from .metrics import MetricError, frequency_response

    result = as_result(result)
    out = Path(out_dir)
    wanted = set(PLOT_FILES if only is None else only)
    written = []
    for fn, name in (
        (plot_position, "position.png"),
        (plot_speed, "speed.png"),
        (plot_pressures, "pressures.png"),
    ):
        if name in wanted and fn(result, out / name, title, checks=checks):
            written.append(out / name)
    if "bode.png" in wanted and chirp_input is not None and chirp_input in result:
        y = chirp_output or _channel(result, ("x", "LoadBench.x"))
        if y is not None and y in result:
            try:
                fr = frequency_response(result.time, result[chirp_input], result[y])
            except MetricError:
                fr = None
            if fr is not None:
                plot_bode(
                    fr, out / "bode.png", title or f"{y} / {chirp_input}", marks, checks=checks
                )
                written.append(out / "bode.png")
    if (
        "checks.png" in wanted
        and checks
        and plot_checks(checks, out / "checks.png", title and f"{title}: checks")
    ):
        written.append(out / "checks.png")
    return written


def write_result_files(
    out_dir,
    result,
    scenario=None,
    checks: Iterable[Mapping] | None = None,
    *,
    extra_summary: Mapping[str, Any] | None = None,
    plots: bool = True,
    chirp_input: str | None = None,
    data: bool = True,
    summary: bool = True,
) -> dict[str, Any] | None:
    """Write result.csv, result.mat, the plots and (last) summary.json into ``out_dir``.

    ``checks``: the dicts from :func:`~eha_cosim.results.metrics.evaluate_check`; when
    None and a ``scenario`` is given, its checks are evaluated here.  The summary holds
    scenario name, ``complete`` (from ``result.meta``; False for a run that stopped
    early, with ``message``), the checks, and ``extra_summary``.  ``chirp_input``: the
    variable a chirp drives (a Bode plot of the result against it).  ``data=False``:
    result.csv and result.mat are not (re)written; ``summary=False``: only they are
    (returns None).  Returns the summary.
    """
    from .metrics import evaluate_check

    result = as_result(result)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    complete = result.complete
    if data:
        # a plain table: the scenario, completeness and the rest are in summary.json
        write_csv(out / "result.csv", result)
        write_mat(out / "result.mat", result)
    if not summary:
        return None
    if checks is None and scenario is not None:
        checks = [evaluate_check(c, result) for c in scenario.checks]
    checks = list(checks or [])
    files = ["result.csv", "result.mat"]
    if plots:
        files += [
            p.name
            for p in write_plots(
                result, out, title=getattr(scenario, "name", ""), chirp_input=chirp_input
            )
        ]
    summary: dict[str, Any] = {
        "scenario": getattr(scenario, "name", None),
        "scenario_file": getattr(scenario, "path", None),
        "complete": complete,
        "message": result.meta.get("message"),
        "t_end": float(result.time[-1]) if result.time.size else None,
        "stop_time": getattr(scenario, "stop_time", None),
        "checks": checks,
        "checks_passed": sum(1 for c in checks if c.get("passed")),
        "checks_ok": all(c.get("ok", c.get("passed")) for c in checks) if checks else True,
        "files": files + ["summary.json"],
    }
    summary.update(dict(extra_summary or {}))
    write_summary(out / "summary.json", summary)
    return summary
