"""Sensor noise: the thesis's sensors (for synthesis) and a noise-floor estimate from
the measurement itself (so that noise is not called an effect).

Thesis (§3.5, §3.6; digest): LVDT noise about 3 µm with a 73 Hz peak, bandwidth 100 Hz;
pressure sensors 0-250 bar, 0.5 % FS; sampling 1 kHz.  Chosen here: LVDT 2.2 µm rms
broadband + a 73 Hz tone of 2.9 µm amplitude with a random phase (3.0 µm rms in all);
chamber pressures 1.25 bar (0.5 % of the 0-250 bar range) rms Gaussian, the accumulator
outlet's 0.05 bar (0.5 % of its 0-10 bar range); motor speed (the drive's reading, not
given in the thesis) 2 rpm rms.
"""

from __future__ import annotations

import numpy as np

__all__ = ["THESIS_NOISE", "add_thesis_noise", "noise_floor", "MIN_FLOOR"]

THESIS_NOISE = {
    "x": {"white": 2.2e-6, "tone_amp": 2.9e-6, "tone_hz": 73.0},
    "p_a": {"white": 1.25e5},
    "p_b": {"white": 1.25e5},
    "p_acc": {"white": 0.05e5},
    "w": {"white": 2 * np.pi / 60 * 2.0},
}

#: floors below which a channel's noise estimate is not trusted (resolution)
MIN_FLOOR = {"x": 0.5e-6, "w": 0.05, "p_a": 2e3, "p_b": 2e3, "p_acc": 100.0, "v": 1e-5}


def add_thesis_noise(t, signals: dict, rng) -> dict:
    out = {}
    for ch, y in signals.items():
        spec = THESIS_NOISE.get(ch)
        if spec is None:
            out[ch] = np.asarray(y, float).copy()
            continue
        n = rng.standard_normal(len(t)) * spec["white"]
        if "tone_amp" in spec:
            n = n + spec["tone_amp"] * np.sin(
                2 * np.pi * spec["tone_hz"] * t + rng.uniform(0, 2 * np.pi)
            )
        out[ch] = np.asarray(y, float) + n
    return out


def _highpass(y, fs, fc):
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, fc / (fs / 2), btype="high", output="sos")
    return sosfiltfilt(sos, y)


def _raw_floor(h, n):
    k = len(h) // n
    if k < 2:
        return float(np.std(h))
    w = np.sqrt(np.mean(h[: k * n].reshape(k, n) ** 2, axis=1))
    return float(np.percentile(w, 25))


_GAIN = {}


def _white_gain(length, fs, fc, n):
    """The estimator's response to unit white noise (self-calibration: the percentile of
    windowed rms and the high-pass filter both bias it low)."""
    key = (length, round(fs), round(fc, 6), n)
    if key not in _GAIN:
        rng = np.random.default_rng(12345)
        g = [_raw_floor(_highpass(rng.standard_normal(length), fs, fc), n) for _ in range(3)]
        _GAIN[key] = float(np.mean(g))
    return _GAIN[key]


def noise_floor(t, y, ch: str = "", fc: float = 50.0, window: float = 0.05) -> float:
    """rms of the sensor noise in ``y``: the high-passed (> ``fc``) signal's rms in
    windows of ``window`` s, the 25th percentile of the windows (noise is stationary,
    the plant's fast dynamics are transient), divided by what the same estimator gives
    for unit white noise (so that a white noise is estimated without bias).  A narrow tone above ``fc`` (the LVDT's 73 Hz) is counted."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    if fc >= 0.45 * fs:
        fc = 0.25 * fs
    h = _highpass(y - np.mean(y), fs, fc)
    n = max(int(round(window * fs)), 8)
    rms = _raw_floor(h, n) / _white_gain(len(h), fs, fc, n)
    return max(rms, MIN_FLOOR.get(ch, 0.0))
