"""Excitation signals for identification, applied around the rig's operating point.

A zero drive is the operating point (the bundled FMU carries its static preload), so every
signal here is a zero-mean deviation. All are reproducible from ``seed``, shaped (K, M), float64,
and start and end at zero through half-cosine fades; an optional silent ``tail_s`` lets the
response ring out (it also makes the Toeplitz least-squares FIR fit exact).
"""

from __future__ import annotations

import numpy as np
from scipy import signal

__all__ = ["band_limited_noise", "pink_noise", "multisine", "chirp"]


def _n_samples(duration_s: float, step_size_s: float) -> int:
    if not (step_size_s > 0 and np.isfinite(step_size_s)):
        raise ValueError(f"step_size_s must be a positive number of seconds, got {step_size_s}")
    if not (duration_s > 0 and np.isfinite(duration_s)):
        raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s}")
    n = int(round(duration_s / step_size_s))
    if n < 4:
        raise ValueError(f"duration_s={duration_s} at step_size_s={step_size_s} gives only {n} samples")
    return n


def _check_band(band_hz, fs: float) -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in band_hz)
    except (TypeError, ValueError):
        raise ValueError(f"band_hz must be a pair (low, high) in Hz, got {band_hz!r}") from None
    nyq = fs / 2.0
    if not (0.0 <= lo < hi):
        raise ValueError(f"band_hz must satisfy 0 <= low < high, got ({lo}, {hi}) Hz")
    if hi > nyq:
        raise ValueError(f"band_hz high edge {hi} Hz is above the Nyquist frequency {nyq} Hz")
    return lo, hi


def _finish(x: np.ndarray, rms: float, fade_s: float, tail_s: float, step_size_s: float) -> np.ndarray:
    """Fade in/out, scale each channel to ``rms`` and append the silent tail."""
    if not (rms > 0 and np.isfinite(rms)):
        raise ValueError(f"rms must be a positive number (input units), got {rms}")
    if fade_s < 0 or tail_s < 0:
        raise ValueError("fade_s and tail_s must be >= 0")
    n = x.shape[0]
    n_fade = min(int(round(fade_s / step_size_s)), n // 2)
    if n_fade > 0:
        ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_fade) / n_fade)
        x[:n_fade] *= ramp[:, None]
        x[n - n_fade:] *= ramp[::-1, None]
    level = np.sqrt(np.mean(x * x, axis=0))
    level[level == 0] = 1.0
    x *= rms / level
    n_tail = int(round(tail_s / step_size_s))
    if n_tail:
        x = np.vstack([x, np.zeros((n_tail, x.shape[1]))])
    return np.ascontiguousarray(x)


def _shaped_noise(n: int, n_channels: int, fs: float, band_hz, seed, shape) -> np.ndarray:
    lo, hi = _check_band(band_hz, fs)
    rng = np.random.default_rng(seed)
    white = rng.standard_normal((n, n_channels))
    spec = np.fft.rfft(white, axis=0)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    gain = ((f >= lo) & (f <= hi)).astype(float) * shape(f)
    spec *= gain[:, None]
    return np.fft.irfft(spec, n=n, axis=0)


def band_limited_noise(duration_s: float, step_size_s: float, band_hz=(0.0, 40.0), rms: float = 1.0,
                       seed=0, n_channels: int = 1, fade_s: float = 0.5, tail_s: float = 0.0) -> np.ndarray:
    """Gaussian noise with a flat spectrum between the band edges (brick-wall in frequency).

    Parameters
    ----------
    duration_s : float
        Length of the excitation before the tail [s].
    step_size_s : float
        Rig time step [s].
    band_hz : (float, float)
        Band edges [Hz]; outside them the spectrum is zero.
    rms : float
        RMS of each channel (input units, e.g. N), measured after the fades, before the tail.
    seed : int or numpy Generator seed
        Reproducibility: the same seed gives the same signal.
    n_channels : int
        Number of independent (uncorrelated) channels M.
    fade_s, tail_s : float
        Half-cosine fade length at both ends, and silent tail appended [s].

    Returns
    -------
    numpy.ndarray, shape (K, n_channels)
    """
    n = _n_samples(duration_s, step_size_s)
    x = _shaped_noise(n, n_channels, 1.0 / step_size_s, band_hz, seed, lambda f: np.ones_like(f))
    return _finish(x, rms, fade_s, tail_s, step_size_s)


def pink_noise(duration_s: float, step_size_s: float, band_hz=(0.5, 40.0), rms: float = 1.0, seed=0,
               n_channels: int = 1, fade_s: float = 0.5, tail_s: float = 0.0) -> np.ndarray:
    """Gaussian noise whose power falls as 1/f inside the band (parameters as
    :func:`band_limited_noise`; the low band edge must be > 0)."""
    if float(band_hz[0]) <= 0:
        raise ValueError("pink noise needs a low band edge above 0 Hz")
    n = _n_samples(duration_s, step_size_s)
    x = _shaped_noise(n, n_channels, 1.0 / step_size_s, band_hz, seed,
                      lambda f: 1.0 / np.sqrt(np.maximum(f, 1e-12)))
    return _finish(x, rms, fade_s, tail_s, step_size_s)


def multisine(duration_s: float, step_size_s: float, band_hz=(0.0, 40.0), rms: float = 1.0, seed=0,
              n_channels: int = 1, period_s: float | None = None, fade_s: float = 0.0,
              tail_s: float = 0.0) -> np.ndarray:
    """Random-phase multisine: equal-amplitude tones on the grid ``1/period_s`` inside the band.

    ``period_s`` defaults to the whole duration (one period); the phases are drawn from ``seed``,
    independently per channel.
    """
    n = _n_samples(duration_s, step_size_s)
    fs = 1.0 / step_size_s
    lo, hi = _check_band(band_hz, fs)
    n_per = n if period_s is None else _n_samples(period_s, step_size_s)
    f = np.fft.rfftfreq(n_per, 1.0 / fs)
    lines = (f >= max(lo, f[1])) & (f <= hi)
    if not lines.any():
        raise ValueError(f"no tone of the {fs / n_per:g} Hz grid falls inside band {band_hz} Hz")
    rng = np.random.default_rng(seed)
    spec = np.zeros((f.size, n_channels), dtype=complex)
    spec[lines] = np.exp(2j * np.pi * rng.random((int(lines.sum()), n_channels)))
    period = np.fft.irfft(spec, n=n_per, axis=0)
    x = np.tile(period, (int(np.ceil(n / n_per)), 1))[:n]
    return _finish(x, rms, fade_s, tail_s, step_size_s)


def chirp(duration_s: float, step_size_s: float, band_hz=(0.1, 40.0), rms: float = 1.0,
          method: str = "logarithmic", fade_s: float = 0.1, tail_s: float = 0.0) -> np.ndarray:
    """Swept sine from ``band_hz[0]`` to ``band_hz[1]`` (``scipy.signal.chirp``), one channel."""
    n = _n_samples(duration_s, step_size_s)
    lo, hi = _check_band(band_hz, 1.0 / step_size_s)
    if method == "logarithmic" and lo <= 0:
        raise ValueError("a logarithmic chirp needs a low band edge above 0 Hz")
    t = np.arange(n) * step_size_s
    x = signal.chirp(t, f0=lo, t1=t[-1], f1=hi, method=method, phi=-90)[:, None]
    return _finish(x, rms, fade_s, tail_s, step_size_s)
