"""Input signals for scenarios: each a small callable ``signal(t)`` on scalars or arrays.

All parameters are SI floats (the YAML layer converts units).  Outside its active
interval a signal holds its ``offset``.  ``make_signal(spec, unit=..., base_dir=...)``
builds one from a YAML mapping (located or plain), validating every key.

=========  ================================================================  =============
signal     value                                                             keys
=========  ================================================================  =============
constant   ``value``                                                         value
step       ``offset + height`` for ``t >= time``, else ``offset``            time, height, offset
ramp       ``offset + height*clip((t-start)/duration, 0, 1)``; with only     start, duration | slope,
           ``slope`` (no height): ``offset + slope*max(t-start, 0)``          height, offset
square     ``offset ± amplitude``: ``+`` for the first ``duty`` of each       amplitude, frequency,
           period from ``start``; ``offset`` before ``start``/after ``stop``  offset, start, duty, stop
sine       ``offset + amplitude*sin(2π f (t-start) + phase)`` from start      amplitude, frequency,
                                                                             offset, start, phase, stop
chirp      ``offset + amplitude*sin(φ(t-start))`` for                        amplitude, f0, f1,
           ``0 <= t-start <= duration``, φ the integral of 2π f(τ):           duration, start, offset,
           linear ``f = f0 + (f1-f0) τ/T``, logarithmic ``f = f0 (f1/f0)^(τ/T)``  method
table      linear interpolation of a CSV column (held at the ends)           file, column, time_column
=========  ================================================================  =============
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..units import DIMENSIONLESS, Dim, describe_dimension, dimension_of
from . import fields as F
from .yamlnodes import Y, from_plain

__all__ = [
    "Signal",
    "Constant",
    "Step",
    "Ramp",
    "Square",
    "Sine",
    "Chirp",
    "Table",
    "HeldTable",
    "make_signal",
    "SIGNAL_TYPES",
]

_TIME = "s"
_FREQ = "Hz"


def _libm_expm1(x):
    """expm1 [1] of the C library, element by element: numpy's own vectorised expm1
    (AVX-512 builds) differs from it in the last bit for ~10 % of arguments, and the
    exported FMU's sources (exchange/c/sources_fmu.c) compute with the C library's."""
    if np.ndim(x) == 0:
        return math.expm1(float(x))
    return np.frompyfunc(math.expm1, 1, 1)(x).astype(float)


def _wrap(t, values):
    if np.ndim(values) == 0:
        return float(values)
    return values


class Signal:
    """Base class: ``__call__(t)`` returns a float for a scalar ``t``, an array otherwise."""

    kind = "signal"
    offset = 0.0

    def __call__(self, t):
        ta = np.asarray(t, dtype=float)
        return _wrap(t, self._eval(ta))

    def _eval(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def params(self) -> dict[str, Any]:
        """The SI parameters (for summaries)."""
        return {k: v for k, v in vars(self).items() if not k.startswith("_")}

    def describe(self) -> dict[str, Any]:
        return {"signal": self.kind, **self.params}

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"


class Constant(Signal):
    kind = "constant"

    def __init__(self, value: float):
        self.value = float(value)

    def _eval(self, t):
        return np.full(t.shape, self.value)


class Step(Signal):
    kind = "step"

    def __init__(self, height: float, time: float = 0.0, offset: float = 0.0):
        self.height, self.time, self.offset = float(height), float(time), float(offset)

    def _eval(self, t):
        return np.where(t >= self.time, self.offset + self.height, self.offset)


class Ramp(Signal):
    kind = "ramp"

    def __init__(
        self,
        height: float | None = None,
        start: float = 0.0,
        duration: float | None = None,
        slope: float | None = None,
        offset: float = 0.0,
    ):
        given = sum(x is not None for x in (height, duration, slope))
        if slope is not None and height is None and duration is None:
            pass
        elif given != 2 or height is None:
            raise InputError("a ramp needs height with duration or slope, or a slope alone")
        if duration is not None and not duration > 0:
            raise InputError(f"ramp duration must be positive, got {duration}")
        if slope is not None and slope == 0:
            raise InputError("ramp slope must not be zero")
        if height is not None and slope is not None:
            duration = height / slope
            if duration <= 0:
                raise InputError("ramp height and slope have opposite signs")
        self.start, self.offset = float(start), float(offset)
        self.height = None if height is None else float(height)
        self.duration = None if duration is None else float(duration)
        self.slope = (self.height / self.duration) if slope is None else float(slope)

    def _eval(self, t):
        dt = np.maximum(t - self.start, 0.0)
        if self.duration is None:
            return self.offset + self.slope * dt
        return self.offset + self.height * np.minimum(dt / self.duration, 1.0)


class _Periodic(Signal):
    def _init_periodic(self, amplitude, frequency, offset, start, stop) -> None:
        """The checks and fields every periodic signal shares."""
        if not frequency > 0:
            raise InputError(f"{self.kind} frequency must be positive, got {frequency}")
        if stop is not None and stop <= start:
            raise InputError("stop must be after start")
        self.amplitude, self.frequency, self.offset = (
            float(amplitude),
            float(frequency),
            float(offset),
        )
        self.start = float(start)
        self.stop = None if stop is None else float(stop)

    def _active(self, t):
        a = t >= self.start
        if self.stop is not None:
            a &= t < self.stop
        return a


class Square(_Periodic):
    kind = "square"

    def __init__(
        self,
        amplitude: float,
        frequency: float,
        offset: float = 0.0,
        start: float = 0.0,
        duty: float = 0.5,
        stop: float | None = None,
    ):
        self._init_periodic(amplitude, frequency, offset, start, stop)
        if not 0 < duty < 1:
            raise InputError(f"duty must be between 0 and 1 (0 % and 100 %), got {duty}")
        self.duty = float(duty)

    def _eval(self, t):
        frac = np.mod((t - self.start) * self.frequency, 1.0)
        v = np.where(frac < self.duty, self.amplitude, -self.amplitude) + self.offset
        return np.where(self._active(t), v, self.offset)


class Sine(_Periodic):
    kind = "sine"

    def __init__(
        self,
        amplitude: float,
        frequency: float,
        offset: float = 0.0,
        start: float = 0.0,
        phase: float = 0.0,
        stop: float | None = None,
    ):
        self._init_periodic(amplitude, frequency, offset, start, stop)
        self.phase = float(phase)

    def _eval(self, t):
        v = self.offset + self.amplitude * np.sin(
            2 * np.pi * self.frequency * (t - self.start) + self.phase
        )
        return np.where(self._active(t), v, self.offset)


class Chirp(Signal):
    """Swept sine with the exact (integrated) instantaneous phase.

    linear:       f(τ) = f0 + (f1 - f0) τ / T,    φ(τ) = 2π (f0 τ + (f1 - f0) τ² / (2T))
    logarithmic:  f(τ) = f0 k^(τ/T), k = f1/f0,    φ(τ) = 2π f0 T (k^(τ/T) - 1) / ln k
    """

    kind = "chirp"

    def __init__(
        self,
        amplitude: float,
        f0: float,
        f1: float,
        duration: float,
        start: float = 0.0,
        offset: float = 0.0,
        method: str = "linear",
    ):
        method = {"log": "logarithmic", "lin": "linear"}.get(method, method)
        if method not in ("linear", "logarithmic"):
            raise InputError(f"chirp method must be 'linear' or 'logarithmic', got {method!r}")
        if not duration > 0:
            raise InputError(f"chirp duration must be positive, got {duration}")
        if method == "logarithmic" and not (f0 > 0 and f1 > 0):
            raise InputError("a logarithmic chirp needs f0 > 0 and f1 > 0")
        if f0 < 0 or f1 < 0:
            raise InputError("chirp frequencies must not be negative")
        self.amplitude, self.f0, self.f1 = float(amplitude), float(f0), float(f1)
        self.duration, self.start, self.offset = float(duration), float(start), float(offset)
        self.method = method

    def frequency(self, t: ArrayLike) -> np.ndarray:
        """Instantaneous frequency [Hz] at time ``t`` (f0 before, f1 after the sweep)."""
        tau = np.clip(np.asarray(t, float) - self.start, 0.0, self.duration)
        if self.method == "linear":
            f = self.f0 + (self.f1 - self.f0) * tau / self.duration
        else:
            f = self.f0 * (self.f1 / self.f0) ** (tau / self.duration)
        return _wrap(t, f)

    def phase(self, t: ArrayLike) -> np.ndarray:
        """Instantaneous phase φ [rad] (the integral of 2π f)."""
        tau = np.clip(np.asarray(t, float) - self.start, 0.0, self.duration)
        T = self.duration
        if self.method == "linear":
            ph = 2 * np.pi * (self.f0 * tau + (self.f1 - self.f0) * tau**2 / (2 * T))
        else:
            lk = math.log(self.f1 / self.f0)
            if abs(lk) < 1e-12:
                ph = 2 * np.pi * self.f0 * tau
            else:
                ph = 2 * np.pi * self.f0 * T * _libm_expm1(lk * tau / T) / lk
        return _wrap(t, ph)

    def _eval(self, t):
        tau = t - self.start
        v = self.offset + self.amplitude * np.sin(np.asarray(self.phase(t)))
        return np.where((tau >= 0) & (tau <= self.duration), v, self.offset)


class Table(Signal):
    """Linear interpolation in (times, values), held constant outside the table."""

    kind = "table"

    def __init__(self, times, values, source: str | None = None, column: str | None = None):
        t = np.asarray(times, float).ravel()
        v = np.asarray(values, float).ravel()
        if t.size == 0 or t.shape != v.shape:
            raise InputError("a table needs as many values as times, at least one")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise InputError("table values must be finite")
        if np.any(np.diff(t) <= 0):
            raise InputError("table times must be strictly increasing")
        self._t, self._v = t, v
        self.source, self.column = source, column
        self.offset = float(v[0])

    @property
    def params(self):
        return {
            "source": self.source,
            "column": self.column,
            "points": int(self._t.size),
            "t0": float(self._t[0]),
            "t1": float(self._t[-1]),
        }

    @property
    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The table's points: (strictly increasing times [s], values)."""
        return self._t, self._v

    def _eval(self, t):
        return np.interp(t, self._t, self._v)


class HeldTable(Table):
    """Zero-order hold of logged samples: a value logged at t_k acts from t_k until the
    next sample, as a real-time target holds its commands between samples. Held
    constant outside the table, like :class:`Table`; not a YAML signal (recordings
    given to ``identify`` and ``diagnose`` become one)."""

    #: a time this close before a sample counts as at it [s]: the master's times (k*h)
    #: and the logged ones differ by round-off
    SAMPLE_TIME_TOLERANCE = 1e-9

    def _eval(self, t):
        idx = np.searchsorted(self._t, np.asarray(t, float) + self.SAMPLE_TIME_TOLERANCE, "right")
        return self._v[np.clip(idx - 1, 0, self._t.size - 1)]


# ---------------------------------------------------------------------------------------
# construction from YAML

_KEYS = {
    "constant": ("value",),
    "step": ("time", "height", "offset"),
    "ramp": ("start", "duration", "slope", "height", "offset"),
    "square": ("amplitude", "frequency", "offset", "start", "duty", "stop"),
    "sine": ("amplitude", "frequency", "offset", "start", "phase", "stop"),
    "chirp": ("amplitude", "f0", "f1", "duration", "start", "offset", "method"),
    "table": ("file", "column", "time_column"),
}
_REQUIRED = {
    "constant": ("value",),
    "step": ("height",),
    "ramp": (),
    "square": ("amplitude", "frequency"),
    "sine": ("amplitude", "frequency"),
    "chirp": ("amplitude", "f0", "f1", "duration"),
    "table": ("file",),
}
SIGNAL_TYPES = tuple(_KEYS)


def make_signal(
    spec: Any,
    unit: Dim | str | None = None,
    base_dir: str | os.PathLike[str] | None = None,
    *,
    file: str | None = None,
) -> Signal:
    """Build a :class:`Signal` from a YAML spec (a located :class:`Y` or plain data).

    ``unit``: the SI unit (or :class:`~eha_cosim.units.Dim`) of the driven variable when
    known: heights, amplitudes, offsets and values must have that dimension.  ``base_dir``:
    where a table's ``file`` is looked up when relative.  A bare quantity (``5 mm``) is a
    constant.  Raises :class:`InputError` naming file, line and key.
    """
    y = spec if isinstance(spec, Y) else from_plain(spec, file=file)
    dim = None if unit is None else dimension_of(unit)
    if not y.is_map:
        if isinstance(y.value, (int, float, str)) and not isinstance(y.value, bool):
            return Constant(F.quantity(y, dim, what="a constant value or a signal mapping"))
        raise y.error(
            f"expected a signal (a mapping with 'signal: step|ramp|...') or a "
            f"constant quantity, got {F.type_name(y.value)}"
        )
    kind_y = y.get("signal")
    if kind_y is None:
        raise F.missing(y, "signal", f"the signal spec (one of: {', '.join(SIGNAL_TYPES)})")
    kind = F.choice(kind_y, SIGNAL_TYPES, "signal type")
    keys = _KEYS[kind]
    F.check_keys(y, ("signal",) + keys, _REQUIRED[kind], f"a {kind} signal")
    rate = None if dim is None else dim / Dim(s=1)

    def q(key, expect, default=F.REQUIRED, **kw):
        return F.opt_quantity(y, key, expect, default, **kw)

    try:
        if kind == "constant":
            return Constant(q("value", dim))
        if kind == "step":
            return Step(q("height", dim), q("time", _TIME, 0.0), q("offset", dim, 0.0))
        if kind == "ramp":
            dur = q("duration", _TIME, None, positive=True)
            slope = q("slope", rate, None)
            height = q("height", dim, None)
            if slope is None and (height is None or dur is None):
                raise y.error("a ramp needs 'height' with 'duration' or 'slope', or 'slope' alone")
            if slope is not None and dur is not None:
                if height is not None:
                    raise y.error("give two of 'height', 'duration', 'slope', not all three")
                height, slope = slope * dur, None
            if slope is not None and slope == 0:
                raise y.get("slope").error("ramp slope must not be zero")
            if height is not None and slope is not None and height / slope <= 0:
                raise y.get("slope").error("'height' and 'slope' have opposite signs")
            return Ramp(height, q("start", _TIME, 0.0), dur, slope, q("offset", dim, 0.0))
        if kind in ("square", "sine"):
            amp = q("amplitude", dim)
            freq = q("frequency", _FREQ, positive=True)
            off, start = q("offset", dim, 0.0), q("start", _TIME, 0.0)
            stop = q("stop", _TIME, None)
            if stop is not None and stop <= start:
                raise y.get("stop").error(f"must be after start ({start:g} s)")
            if kind == "square":
                duty = q("duty", DIMENSIONLESS, 0.5)
                if not 0 < duty < 1:
                    raise y.get("duty").error(
                        "expected a duty cycle between 0 and 100 % (e.g. '50 %' or 0.5)"
                    )
                return Square(amp, freq, off, start, duty, stop)
            return Sine(amp, freq, off, start, q("phase", "rad", 0.0), stop)
        if kind == "chirp":
            f0 = q("f0", _FREQ, nonneg=True)
            f1 = q("f1", _FREQ, nonneg=True)
            method = "linear"
            if y.get("method") is not None:
                method = F.choice(y.get("method"), ("linear", "logarithmic", "log"), "chirp method")
            if method in ("logarithmic", "log") and (f0 <= 0 or f1 <= 0):
                raise (y.get("f0") if f0 <= 0 else y.get("f1")).error(
                    "a logarithmic chirp needs positive frequencies"
                )
            if max(f0, f1) > 1e9:
                raise y.error("chirp frequencies above 1 GHz are not meaningful")
            return Chirp(
                q("amplitude", dim),
                f0,
                f1,
                q("duration", _TIME, positive=True),
                q("start", _TIME, 0.0),
                q("offset", dim, 0.0),
                method,
            )
        if kind == "table":
            return _table(y, dim, base_dir)
    except InputError as e:
        raise e.with_location(y.file, y.line, y.path or None) from None
    raise AssertionError(kind)  # pragma: no cover


def _table(y: Y, dim, base_dir) -> Table:
    from ..results.csvio import read_csv

    fy = y.get("file")
    fname = F.text(fy, "a CSV file name")
    path = fname if os.path.isabs(fname) else os.path.join(base_dir or os.getcwd(), fname)
    tcol = F.opt_text(y, "time_column", "time")
    col = F.opt_text(y, "column", None)
    try:
        data = read_csv(path, [col] if col else [], time_column=tcol)
    except InputError as e:
        raise InputError(f"table file {fname!r}: {e}", fy.file, fy.line, fy.path) from None
    if col is None:
        if len(data.signals) != 1:
            raise F.missing(
                y,
                "column",
                f"the table (the file has columns {', '.join(data.signals)}; say which one)",
            )
        col = next(iter(data.signals))
    header_unit = data.meta.get("header_units", {}).get(col)
    if dim is not None and header_unit:
        got = dimension_of(header_unit)
        if got != dim:
            raise fy.error(
                f"column '{col}' of {fname!r} is in [{header_unit}], "
                f"{describe_dimension(got)}; expected {describe_dimension(dim)}"
            )
    return Table(data.time, data.signals[col], source=fname, column=col)
