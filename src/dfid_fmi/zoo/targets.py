"""Targets with an exact solution for the zoo plants: responses to known, shaped drives.

Each target is the response of a zoo plant to a drive made here, so an exact drive exists
(replaying it reproduces the target bit for bit). The drive is seeded noise shaped so that the
*response* has a prescribed spectrum and level: the plant is linearised at a realistic level
(best linear approximation ``H(f)`` from a pilot run of band-limited noise, Welch-averaged),
the wanted response spectrum ``R(f)`` is inverted through it (regularised least squares,
``D = (H^H H + lambda I)^-1 H^H R``), the drive is faded in and out with half-cosines (0.5 s),
played, and the response level is corrected over a few plays. Where the plant declares its
actuators' authority (``plant.input_range``), every drive played is clipped to it, so the known
drives lie within the limits a run on the plant uses.

A plant's target kinds are its :attr:`~dfid_fmi.zoo.ZooPlant.kinds` (kind -> spectrum; default
``paper-like`` and ``broadband``, each with the spectrum of its name), their levels (RMS of
each controlled output about its rest value) its :attr:`~dfid_fmi.zoo.ZooPlant.response_rms`,
the targets are made at the plant's own step. Spectra (:data:`SPECTRA`; every one rises from
the plant's ``low_hz`` with a half cosine to ``2·low_hz``):

``paper-like``
    Response content from the plant's ``low_hz`` to 3 Hz (amplitude falling as
    ``1/sqrt(1 + (f/1 Hz)^2)``, cosine roll-off 3 → 3.8 Hz): about 99 % of the dynamic energy
    below 4 Hz, like the road + body-motion targets of :mod:`dfid_fmi.targets`.
``broadband``
    Response content from ``low_hz`` to 15 Hz (amplitude ``1/sqrt(1 + (f/4 Hz)^2)``, cosine
    roll-off 15 → 20 Hz): 30–50 % of the dynamic energy above 4 Hz, ~1 % above 16 Hz.
``road``
    A road simulator's displacement target: content from ``low_hz`` (0.5 Hz on the road
    simulators) to 20 Hz, amplitude ``1/sqrt(1 + (f/3 Hz)^2)``, cosine roll-off 20 → 25 Hz:
    the body modes (1–2 Hz) and the wheel hop (10–15 Hz).
``road-accel``
    A road simulator's acceleration target: the same band (to 20 Hz, roll-off 20 → 25 Hz),
    flat amplitude (body accelerations carry the wheel hop about as strongly as the body modes).
``shaker``
    A random vibration test: flat acceleration from ``low_hz`` (5 Hz on the shaker) to 450 Hz,
    cosine roll-off 450 → 500 Hz.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import DfidConfigError
from ._base import DEFAULT_KINDS
from .registry import ZOO, zoo_rig

__all__ = ["ZooTargets", "zoo_targets", "TARGET_KINDS", "SPECTRA", "response_shape"]

#: spectrum name -> (corner of the 1/sqrt(1 + (f/fc)^2) tilt, roll-off start, roll-off end) [Hz]
SPECTRA = {"paper-like": (1.0, 3.0, 3.8), "broadband": (4.0, 15.0, 20.0), "road": (3.0, 20.0, 25.0),
           "road-accel": (np.inf, 20.0, 25.0), "shaker": (np.inf, 450.0, 500.0)}
#: the target kinds of a plant that declares none (kind -> its spectrum's entry of :data:`SPECTRA`)
TARGET_KINDS = {kind: SPECTRA[spectrum] for kind, spectrum in DEFAULT_KINDS.items()}
FADE_S = 0.5
_NPERSEG = 4096
_CACHE: dict = {}


@dataclass(frozen=True)
class ZooTargets(Mapping):
    """Targets of one zoo plant and the drives that produce them exactly.

    A read-only mapping ``kind -> target`` (so ``zoo_targets(name)["broadband"]`` works) with
    the drives alongside.

    Attributes
    ----------
    name : str
        Zoo plant name.
    targets : dict
        Kind -> target, ndarray (K, P), the controlled outputs in their units (absolute values:
        rest value + dynamic part).
    drives : dict
        Kind -> the drive, ndarray (K, M) in the input units, that reproduces the target exactly
        on ``zoo_rig(name)``.
    inputs, outputs : tuple of str
        Drive and target channel names.
    step_size : float
        Time step [s].
    """

    name: str
    targets: dict
    drives: dict
    inputs: tuple
    outputs: tuple
    step_size: float

    def __getitem__(self, kind):
        return self.targets[kind]

    def __iter__(self):
        return iter(self.targets)

    def __len__(self):
        return len(self.targets)


def response_shape(f, spectrum: str, low_hz: float) -> np.ndarray:
    """Amplitude shape of a response spectrum (a key of :data:`SPECTRA`) at frequencies ``f`` [Hz].

    Zero below ``low_hz``, a cosine rise to ``2·low_hz``, the spectrum's tilt, a cosine roll-off
    to zero (see :data:`SPECTRA`; the default target kinds are named after their spectra).
    """
    fc, f1, f2 = SPECTRA[spectrum]
    f = np.asarray(f, dtype=np.float64)
    rise = np.clip((f - low_hz) / low_hz, 0.0, 1.0)
    fall = np.clip((f - f1) / (f2 - f1), 0.0, 1.0)
    return (0.5 - 0.5 * np.cos(np.pi * rise)) * (0.5 + 0.5 * np.cos(np.pi * fall)) / np.sqrt(1.0 + (f / fc) ** 2)


def _fade(x: np.ndarray, step_size: float) -> np.ndarray:
    """Half-cosine fade-in and fade-out of :data:`FADE_S` on every column (row 0 becomes 0)."""
    n_fade = min(int(round(FADE_S / step_size)), x.shape[0] // 2)
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_fade) / n_fade)
    x = np.array(x, dtype=np.float64)
    x[:n_fade] *= ramp[:, None]
    x[x.shape[0] - n_fade:] *= ramp[::-1, None]
    return np.ascontiguousarray(x)


def _band_noise(rng, n: int, n_ch: int, step_size: float, gain) -> np.ndarray:
    """Complex spectra (rfft grid, shape (F, n_ch)) of seeded white noise times ``gain(f)``."""
    f = np.fft.rfftfreq(n, step_size)
    spec = np.fft.rfft(rng.standard_normal((n, n_ch)), axis=0)
    return spec * np.asarray(gain(f), dtype=np.float64)[:, None]


def best_linear_approximation(drive, response, step_size: float, n_rows: int) -> np.ndarray:
    """Welch estimate of ``H(f)`` (P×M per frequency) interpolated onto the rfft grid of ``n_rows``.

    ``H = S_yu S_uu^-1`` from Hann-windowed, half-overlapping segments of :data:`_NPERSEG`
    samples; returns an array (F, P, M), F = ``n_rows // 2 + 1``.
    """
    u, y = np.asarray(drive, dtype=np.float64), np.asarray(response, dtype=np.float64)
    nseg = min(_NPERSEG, u.shape[0])
    starts = range(0, u.shape[0] - nseg + 1, nseg // 2)
    win = np.hanning(nseg)[:, None]
    us = np.stack([np.fft.rfft(win * u[s:s + nseg], axis=0) for s in starts])
    ys = np.stack([np.fft.rfft(win * y[s:s + nseg], axis=0) for s in starts])
    s_yu = np.einsum("sfp,sfm->fpm", ys, us.conj())
    s_uu = np.einsum("sfm,sfn->fmn", us, us.conj())
    h_seg = s_yu @ np.linalg.pinv(s_uu)
    f_seg = np.fft.rfftfreq(nseg, step_size)
    f = np.fft.rfftfreq(n_rows, step_size)
    out = np.empty((f.size,) + h_seg.shape[1:], dtype=complex)
    for p in range(h_seg.shape[1]):
        for m in range(h_seg.shape[2]):
            out[:, p, m] = np.interp(f, f_seg, h_seg[:, p, m].real) + 1j * np.interp(f, f_seg, h_seg[:, p, m].imag)
    return out


def _inverse(h: np.ndarray, r: np.ndarray, band: np.ndarray, rel_reg: float = 1e-6) -> np.ndarray:
    """Regularised least-squares drive spectra ``(H^H H + lambda I)^-1 H^H R`` (F, M) in the band."""
    hb = h[band]
    lam = rel_reg * np.max(np.linalg.norm(hb, ord=2, axis=(1, 2))) ** 2
    hh = np.conj(np.swapaxes(hb, 1, 2))
    lhs = hh @ hb + lam * np.eye(h.shape[2])[None]
    d = np.zeros((h.shape[0], h.shape[2]), dtype=complex)
    d[band] = np.linalg.solve(lhs, (hh @ r[band][:, :, None]))[:, :, 0]
    return d


def _rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.asarray(x, dtype=np.float64) ** 2, axis=0))


def _within_range(zp, drive: np.ndarray) -> np.ndarray:
    """``drive`` clipped to the plant's declared input range (unchanged for a plant that declares none)."""
    if not zp.plant.input_range:
        return drive
    lo = np.array([zp.plant.input_range.get(name, (-np.inf, np.inf))[0] for name in zp.inputs], dtype=np.float64)
    hi = np.array([zp.plant.input_range.get(name, (-np.inf, np.inf))[1] for name in zp.inputs], dtype=np.float64)
    return np.ascontiguousarray(np.clip(drive, lo, hi))


def _pilot_bla(zp, rig, n: int, rng) -> np.ndarray:
    """Best linear approximation of the plant from a pilot run at ``zp.drive_rms`` in ``zp.pilot_hz``."""
    lo, hi = zp.pilot_hz
    step = rig.step_size
    u = np.fft.irfft(_band_noise(rng, n, len(zp.inputs), step, lambda f: ((f >= lo) & (f <= hi)) * 1.0), n=n, axis=0)
    u = _within_range(zp, _fade(u * (np.asarray(zp.drive_rms) / _rms(u)), step))
    rest = np.array([zp.rest[o] for o in zp.outputs])
    return best_linear_approximation(u, rig.play(u) - rest, step, n)


def _shaped(zp, rig, kind: str, h: np.ndarray, rng, n: int, max_plays: int = 8, tol: float = 0.02,
            relinearise: int = 1):
    """Drive and response of one target kind: invert the wanted spectrum, then fix the level.

    The first ``relinearise`` plays also re-estimate ``H`` in the band from the drive just
    played (the best linear approximation at the target's own level and spectrum; above four
    Welch bins only, below that the short record gives no reliable estimate).

    Returns ``(drive (K, M), response (K, P))`` of the last play (so they match exactly).
    """
    step = rig.step_size
    shape = response_shape(np.fft.rfftfreq(n, step), zp.kinds[kind], zp.low_hz)
    r = _band_noise(rng, n, len(zp.outputs), step, lambda f: shape)
    want = np.asarray(zp.response_rms[kind], dtype=np.float64)
    r *= want / _rms(np.fft.irfft(r, n=n, axis=0))
    rest = np.array([zp.rest[o] for o in zp.outputs])
    gain = np.ones(len(zp.outputs))
    band = shape > 0
    fine = band & (np.fft.rfftfreq(n, step) >= 4.0 / (_NPERSEG * step))   # >= 4 Welch bins
    for play in range(max_plays):
        drive = _within_range(zp, _fade(np.fft.irfft(_inverse(h, r * gain, band), n=n, axis=0), step))
        response = rig.play(drive)
        ratio = want / _rms(response - rest)
        if play < relinearise:      # re-linearise in the band at this drive's level and spectrum
            h = h.copy()
            h[fine] = best_linear_approximation(drive, response - rest, step, n)[fine]
        elif np.all(np.abs(ratio - 1.0) < tol):
            break
        gain *= ratio
    return drive, response


def zoo_targets(name: str, duration_s: float = 20.0, seed: int = 0) -> ZooTargets:
    """Targets with an exact solution for a zoo plant (see the module docstring).

    Parameters
    ----------
    name : str
        Zoo plant name (a key of :data:`dfid_fmi.zoo.ZOO`).
    duration_s : float
        Length of each target [s] (``K = duration_s / step`` rows at the plant's step:
        20 000 at 1 ms).
    seed : int
        Reproducibility: the same seed gives the same drives and targets.

    Returns
    -------
    ZooTargets
        Mapping kind (the plant's :attr:`~dfid_fmi.zoo.ZooPlant.kinds`: ``"paper-like"`` and
        ``"broadband"`` unless it declares its own) -> target (K, P) [output units], with the exact
        drives in ``.drives`` (K, M) [input units]: ``zoo_rig(name).play(drives[kind])`` returns
        ``targets[kind]`` bit for bit.
    """
    if name not in ZOO:
        raise DfidConfigError(f"unknown zoo plant {name!r}; available: {sorted(ZOO)}", field="name")
    zp = ZOO[name]
    n = int(round(duration_s / zp.plant.default_step_size))
    if n < 4 * int(round(FADE_S / zp.plant.default_step_size)):
        raise DfidConfigError(f"duration_s = {duration_s} is too short (at least {4 * FADE_S} s)", field="duration_s")
    key = (name, n, int(seed))
    if key not in _CACHE:
        rig = zoo_rig(name)
        streams = np.random.SeedSequence([int(seed), 7]).spawn(1 + len(zp.kinds))
        h = _pilot_bla(zp, rig, n, np.random.default_rng(streams[0]))
        made = {kind: _shaped(zp, rig, kind, h, n=n, rng=np.random.default_rng(s))
                for kind, s in zip(zp.kinds, streams[1:])}
        _CACHE[key] = made
    made = _CACHE[key]
    return ZooTargets(name=name, targets={k: v[1].copy() for k, v in made.items()},
                      drives={k: v[0].copy() for k, v in made.items()}, inputs=zp.inputs, outputs=zp.outputs,
                      step_size=zp.plant.default_step_size)
