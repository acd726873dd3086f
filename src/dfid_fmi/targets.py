"""Targets: synthetic displacement targets and CSV targets."""

from __future__ import annotations

import numpy as np

__all__ = ["filtered_noise_target", "load_target_csv"]


def filtered_noise_target(duration_s: float = 25.0, step_size_s: float = 0.001, cutoff_hz: float = 4.0,
                          rms: float = 0.01, offset: float = -0.05, seed: int = 0, order: int = 4,
                          fade_s: float = 1.0) -> np.ndarray:
    """Low-pass filtered Gaussian noise around an offset: a simple stand-in displacement target.

    Parameters
    ----------
    duration_s, step_size_s : float
        Length and time step [s].
    cutoff_hz : float
        Butterworth low-pass corner [Hz] (most energy below it).
    rms : float
        RMS of the dynamic part (output units, e.g. m).
    offset : float
        Operating point the target swings around (e.g. the ride height y_B = −0.05 m).
    seed : int
        Reproducibility.
    order : int
        Filter order (applied forward-backward, zero phase).
    fade_s : float
        Half-cosine fade of the dynamic part at both ends [s] (the rig starts at rest).

    Returns
    -------
    ndarray, shape (K, 1)
    """
    from scipy import signal

    from .identify.excitation import _finish

    n = int(round(duration_s / step_size_s))
    rng = np.random.default_rng(seed)
    sos = signal.butter(order, cutoff_hz, fs=1.0 / step_size_s, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal(n))[:, None]
    x -= x.mean()
    return _finish(x, rms, fade_s, 0.0, step_size_s) + offset


def load_target_csv(path, channels, step_size=None, resample: bool = False):
    """Read a target CSV (``time`` + one column per output) onto the rig's time grid.

    With ``resample=True`` a file at another (uniform) step is linearly interpolated onto
    ``step_size``; otherwise a step mismatch is an error.

    Returns
    -------
    time : ndarray (K,), data : ndarray (K, P)
    """
    from .io import TimeSeriesError, read_timeseries_csv

    t, data, _ = read_timeseries_csv(path, channels=channels, step_size=None if resample else step_size)
    if resample and step_size is not None:
        h = float(np.median(np.diff(t)))
        if abs(h - step_size) > 1e-9 * step_size:
            t_new = t[0] + step_size * np.arange(int(np.floor((t[-1] - t[0]) / step_size + 1e-9)) + 1)
            data = np.column_stack([np.interp(t_new, t, data[:, j]) for j in range(data.shape[1])])
            t = t_new
    if data.shape[0] < 2:
        raise TimeSeriesError(f"{path}: the target is too short")
    return t, data
