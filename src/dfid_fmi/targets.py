"""Targets: synthetic displacement targets and CSV targets."""

from __future__ import annotations

import numpy as np

from .errors import DfidConfigError

__all__ = ["filtered_noise_target", "load_target_csv", "suspension_target", "PRESETS", "preset_target",
           "band_energy_shares", "blend_intervals", "ISO8608_GD0"]

#: ISO 8608 road classes: displacement PSD Gd(n0) at n0 = 0.1 cycle/m [m^3] (geometric means)
ISO8608_GD0 = {c: 16e-6 * 4.0 ** i for i, c in enumerate("ABCDEFGH")}

#: quarter car of a light race car corner (documented; only the target's spectral shape uses it)
QUARTER_CAR = dict(ms=300.0, mu=40.0, ks=1.0e5, cs=4.0e3, kt=3.0e5)


def _grid(duration_s: float, step_size_s: float, corner_hz: float, corner_name: str) -> int:
    """Samples of the target; checks the step, the length and a low-pass corner below Nyquist."""
    if not (step_size_s > 0 and np.isfinite(step_size_s)):
        raise DfidConfigError(f"step_size_s must be a positive number of seconds, got {step_size_s}",
                              field="step_size_s")
    if not np.isfinite(duration_s):
        raise DfidConfigError(f"duration_s must be a finite number of seconds, got {duration_s}", field="duration_s")
    n = int(round(duration_s / step_size_s))
    if n < 16:
        raise DfidConfigError(f"duration_s = {duration_s} gives only {n} samples", field="duration_s")
    fs = 1.0 / step_size_s
    if not 0 < corner_hz < fs / 2:
        raise DfidConfigError(f"{corner_name} must be in (0, {fs / 2}) Hz, got {corner_hz}", field=corner_name)
    return n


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

    from .identify.excitation import fade_and_scale

    n = _grid(duration_s, step_size_s, cutoff_hz, "cutoff_hz")
    rng = np.random.default_rng(seed)
    sos = signal.butter(order, cutoff_hz, fs=1.0 / step_size_s, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal(n))[:, None]
    x -= x.mean()
    return fade_and_scale(x, rms, step_size_s, fade_s=fade_s) + offset


def load_target_csv(path, channels, step_size=None, resample: bool = False):
    """Read a target CSV (``time`` + one column per output) or RPC III file (.rsp/.tim) onto the
    rig's time grid.

    With ``resample=True`` a file at another (uniform) step is linearly interpolated onto
    ``step_size``; otherwise a step mismatch is an error.

    Returns
    -------
    time : ndarray (K,), data : ndarray (K, P)
    """
    from .io import TimeSeriesError, read_timeseries, warn_time_origin

    t, data, _ = read_timeseries(path, channels=channels, step_size=None if resample else step_size)
    warn_time_origin(path, t)
    if resample and step_size is not None:
        h = float(np.median(np.diff(t)))
        if abs(h - step_size) > 1e-9 * step_size:
            t_new = t[0] + step_size * np.arange(int(np.floor((t[-1] - t[0]) / step_size + 1e-9)) + 1)
            data = np.column_stack([np.interp(t_new, t, data[:, j]) for j in range(data.shape[1])])
            t = t_new
    if data.shape[0] < 2:
        raise TimeSeriesError(f"{path}: the target is too short")
    return t, data


# --------------------------------------------------------------------------- realistic targets

def _iso8608_road(n: int, step_size_s: float, road_class: str, speed_mps: float, rng) -> np.ndarray:
    """Road height under the tyre [m] at constant speed: ISO 8608 PSD Gd(n) = Gd(n0)(n/n0)^-2."""
    key = str(road_class).upper()
    if key not in ISO8608_GD0:
        raise DfidConfigError(f"road_class must be one of {sorted(ISO8608_GD0)}, got {road_class!r}",
                              field="road_class")
    if not speed_mps > 0:
        raise DfidConfigError(f"speed_mps must be > 0, got {speed_mps}", field="speed_mps")
    fs = 1.0 / step_size_s
    f = np.fft.rfftfreq(n, step_size_s)
    n_sp = np.maximum(f, f[1]) / speed_mps                      # spatial frequency [cycle/m]
    g_t = ISO8608_GD0[key] * (n_sp / 0.1) ** -2.0 / speed_mps   # temporal PSD [m^2/Hz]
    g_t[0] = 0.0
    amp = np.sqrt(g_t * fs * n / 2.0)                           # one-sided PSD -> rfft amplitude
    spec = amp * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2.0)
    return np.fft.irfft(spec, n=n)


def _quarter_car_deflection(road: np.ndarray, step_size_s: float, qc: dict) -> np.ndarray:
    """Suspension deflection z_s − z_u [m] of a linear quarter car driven by the road height."""
    from scipy import signal

    ms, mu, ks, cs, kt = qc["ms"], qc["mu"], qc["ks"], qc["cs"], qc["kt"]
    a = np.array([[0, 1, 0, 0],
                  [-ks / ms, -cs / ms, ks / ms, cs / ms],
                  [0, 0, 0, 1],
                  [ks / mu, cs / mu, -(ks + kt) / mu, -cs / mu]])
    b = np.array([[0], [0], [0], [kt / mu]])
    c = np.array([[1, 0, -1, 0]])
    sysd = signal.cont2discrete((a, b, c, np.zeros((1, 1))), step_size_s, method="zoh")
    _, y, _ = signal.dlsim(sysd[:4] + (step_size_s,), road)
    return y[:, 0]


def _body_motion(n: int, step_size_s: float, amplitude_m: float, rng) -> np.ndarray:
    """Low-frequency chassis motion of a lap: braking/accelerating pitch, cornering roll, aero.

    Smooth raised-cosine events (0.8–2.5 s long, one every 1.5–4 s) of random sign and size; aero
    compression follows a slow speed profile (square of a 0.05–0.2 Hz speed variation).
    """
    t = np.arange(n) * step_size_s
    x = np.zeros(n)
    pos = rng.uniform(0.5, 2.0)
    while pos < t[-1]:
        width = rng.uniform(0.8, 2.5)
        height = amplitude_m * rng.uniform(0.4, 1.0) * (1.0 if rng.random() < 0.35 else -1.0)
        sel = (t >= pos) & (t <= pos + width)
        x[sel] += height * (0.5 - 0.5 * np.cos(2 * np.pi * (t[sel] - pos) / width))
        pos += width * rng.uniform(0.6, 1.2) + rng.uniform(0.7, 1.5)
    f_speed = rng.uniform(0.05, 0.2)
    speed = 1.0 + 0.4 * np.sin(2 * np.pi * f_speed * t + rng.uniform(0, 2 * np.pi))
    x -= 0.5 * amplitude_m * (speed ** 2 - np.mean(speed ** 2))  # aero load compresses with speed²
    return x


def suspension_target(duration_s: float = 25.0, step_size_s: float = 0.001, *, road_class: str = "D",
                      speed_mps: float = 30.0, body_amplitude_m: float = 0.02, lowpass_hz: float = 4.0,
                      rms: float | None = 0.015, offset: float = -0.05, seed: int = 0, fade_s: float = 1.0,
                      quarter_car: dict | None = None) -> np.ndarray:
    """A realistic suspension-displacement target around the operating point.

    ``offset + lowpass( quarter_car_deflection(ISO 8608 road) + body_motion )``, faded in and out
    so that the rig starts and ends at rest at the operating point.

    Parameters
    ----------
    duration_s, step_size_s : float
        Length and time step [s].
    road_class : str
        ISO 8608 class "A" (smooth) … "H" (very rough).
    speed_mps : float
        Vehicle speed over the road profile [m/s].
    body_amplitude_m : float
        Size of the braking/cornering/aero chassis motion events [m].
    lowpass_hz : float
        Zero-phase low-pass band edge [Hz] (8th-order Butterworth).
    rms : float or None
        Scale the dynamic part to this RMS [m] (None: keep the physical levels).
    offset : float
        Operating point, the static ride height y_B [m]; compression is negative.
    seed : int
        Reproducibility: the same seed gives the same target.
    quarter_car : dict, optional
        ``ms, mu, ks, cs, kt`` of the quarter car (default :data:`QUARTER_CAR`).

    Returns
    -------
    ndarray, shape (K, 1)
    """
    from scipy import signal

    from .identify.excitation import fade_and_scale

    n = _grid(duration_s, step_size_s, lowpass_hz, "lowpass_hz")
    fs = 1.0 / step_size_s
    rng = np.random.default_rng(seed)
    road = _iso8608_road(n, step_size_s, road_class, speed_mps, rng)
    x = _quarter_car_deflection(road, step_size_s, quarter_car or QUARTER_CAR)
    x = x + _body_motion(n, step_size_s, body_amplitude_m, rng)
    sos = signal.butter(8, lowpass_hz, fs=fs, output="sos")
    x = signal.sosfiltfilt(sos, x)
    x = (x - x[0])[:, None]
    if rms is None:
        level = float(np.sqrt(np.mean(x ** 2)))
        return fade_and_scale(x, level if level > 0 else 1.0, step_size_s, fade_s=fade_s) + offset
    return fade_and_scale(x, rms, step_size_s, fade_s=fade_s) + offset


#: named target presets (keyword arguments of :func:`suspension_target`)
PRESETS = {
    "paper-like": dict(road_class="D", speed_mps=30.0, body_amplitude_m=0.03, lowpass_hz=4.0, rms=0.015),
    "broadband": dict(road_class="E", speed_mps=40.0, body_amplitude_m=0.01, lowpass_hz=25.0, rms=0.012),
}


def preset_target(name: str, duration_s: float = 25.0, step_size_s: float = 0.001, seed: int = 0,
                  **overrides) -> np.ndarray:
    """:func:`suspension_target` with a named preset (``"paper-like"`` or ``"broadband"``)."""
    if name not in PRESETS:
        raise DfidConfigError(f"unknown target preset {name!r}; presets: {sorted(PRESETS)}", field="name")
    return suspension_target(duration_s, step_size_s, seed=seed, **{**PRESETS[name], **overrides})


def band_energy_shares(target, step_size_s: float, edges_hz=(0, 1, 2, 4, 8, 16, 32)):
    """Share of the target's dynamic energy (mean removed) per band, as a pandas Series.

    Bands are ``[edges[i], edges[i+1])`` plus one above the last edge.
    """
    import pandas as pd

    d = np.asarray(target, dtype=np.float64)
    d = d[:, None] if d.ndim == 1 else d
    d = d - d.mean(axis=0)
    spec = np.sum(np.abs(np.fft.rfft(d, axis=0)) ** 2, axis=1)
    spec[1:-1] *= 2.0
    f = np.fft.rfftfreq(d.shape[0], step_size_s)
    total = spec.sum()
    edges = list(edges_hz) + [np.inf]
    labels, shares = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f >= lo) & (f < hi)
        labels.append(f"{lo:g}-{hi:g} Hz" if np.isfinite(hi) else f">{lo:g} Hz")
        shares.append(float(spec[sel].sum() / total))
    return pd.Series(shares, index=labels, name="energy share")


def blend_intervals(x, step_size_s: float, intervals, taper_s: float = 0.5, baseline=0.0,
                    start_time: float = 0.0) -> np.ndarray:
    """Set a drive or target to ``baseline`` over intervals, with smooth (half-cosine) transitions.

    ``x_new = (1 − w)·x + w·baseline`` with ``w`` the tapered interval weight of
    :func:`dfid_fmi.iterate.slice_mask` (ramps of ``taper_s`` inside each interval): "zeroing" a
    drive uses baseline 0 (the operating point); zeroing an absolute displacement target uses the
    ride height as baseline, so that its dynamic part is zero there.

    Parameters
    ----------
    x : array_like (K,) or (K, C)
    intervals : sequence of (t0, t1) [s]
    baseline : float or sequence (per column)
    """
    from .iterate.slices import slice_mask

    a = np.asarray(x, dtype=np.float64)
    two_d = a.ndim == 2
    a2 = a if two_d else a[:, None]
    w = slice_mask(a2.shape[0], step_size_s, intervals, taper_s=taper_s, start_time=start_time)[:, None]
    out = (1.0 - w) * a2 + w * np.broadcast_to(np.asarray(baseline, dtype=np.float64), (a2.shape[1],))
    out = np.where(w > 0, out, a2)
    return out if two_d else out[:, 0]
