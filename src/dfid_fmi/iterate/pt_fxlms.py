"""PT-Fx-LMS: the Pulse Train Filtered-X LMS update law (Balasubramanya & Southward 2024, eq. 5).

With a unit pulse train of period K as reference, the Fx-LMS filter *is* the drive file and its
update reduces to: after playing sample k, ``w[k−i] += μ · e_k · ĝ_i`` for ``i = 0 … Q−1``
(indices below 0 dropped, never wrapped). Over one batch (one physical test) this sums to the
gradient step ``w += μ · Ĝᵀe`` — a correlation of the error with the model's impulse response,
computed here by FFT. MIMO: ``w_m += μ Σ_p correlate(e_p, ĝ_pm)``. Records longer than four block
grids (:mod:`._blocks`) are correlated block by block by overlap-add, each error channel
transformed once per block for all inputs; the result is the same correlation (to rounding).

Step size: ``normalized=True`` (default) takes ``μ = μₙ / max_f σ_max(Ĝ(f))²``, the inverse of
the largest eigenvalue of ĜĜᵀ for a long record, so the gradient iteration on the linear model is
stable for 0 < μₙ < 2 and fastest at the frequency of largest gain for μₙ = 1 (measured bound on
the bundled linear plant: see tests/iterate/test_pt_fxlms.py). ``normalized=False`` takes ``μ``
raw, in (input unit / output unit)² per sample, like the paper's 4.8e-9.

The normalizing maximum is taken over the band the model's identification excited
(:func:`excited_band_hz`, from the record the model keeps in ``model.data``), where the model's gain
was measured. Outside that band an FIR fitted to band-limited noise is held by no measurement, and a
least-squares fit puts there what the plant's harmonics and the fit's freedom leave, sometimes a gain
far above the plant's; normalized by it, μ would be too small at every in-band frequency, and the
iteration that much slower (``tests/iterate/test_pt_cli.py``). Where such an out-of-band gain² exceeds the in-band maximum, the correction is attenuated there by a
zero-phase weight ``min(1, max_band σ² / σ_max(Ĝ(f))²)``, so that ``μ(f)·σ_max(Ĝ(f))² ≤ μₙ`` at
every frequency (to the weight's ripple between its FFT grid's frequencies, about 1 %), as before:
the iteration on the model stays stable everywhere for μₙ < 2. A model
whose largest gain lies in its band (the paper study's: LMS on 0–40 Hz noise), or that keeps no
record (a linearization, an older saved model), gets exactly the former step and no weight.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import signal

from ..errors import DfidConfigError
from ._blocks import block_grid, overlap_add
from .base import UpdateLaw, check_step

__all__ = ["PTFxLMS", "pt_fxlms_batch", "pt_fxlms_per_sample", "max_gain_squared", "excited_band_hz",
           "EXCITED_FLOOR"]

#: the identification drive's power spectrum at or above this fraction of its peak marks the band where the
#: model's gain is known (:func:`excited_band_hz`): 30 dB down, within two Welch bins of a brick-wall band's
#: edge
EXCITED_FLOOR = 1e-3


def _gain2_spectrum(taps: np.ndarray, n_fft: int | None = None):
    """``(n_fft, σ_max(Ĝ(f))²)`` of an FIR bank (Q, P, M) on the ``rfft`` grid of a fine FFT."""
    q = taps.shape[0]
    n_fft = n_fft or max(8192, int(2 ** np.ceil(np.log2(8 * q))))
    h = np.fft.rfft(taps, n=n_fft, axis=0)  # (F, P, M)
    if h.shape[1] == 1 and h.shape[2] == 1:
        return n_fft, np.abs(h[:, 0, 0]) ** 2
    return n_fft, np.linalg.svd(h, compute_uv=False)[:, 0] ** 2


def _in_band(n_fft: int, step_size, band_hz) -> np.ndarray:
    """The ``rfft`` grid's frequencies in ``band_hz`` (every one when ``band_hz`` is None or holds none)."""
    f = np.fft.rfftfreq(n_fft, 1.0 if step_size is None else step_size)
    if band_hz is None:
        return np.ones(f.size, dtype=bool)
    if step_size is None:
        raise DfidConfigError("a band in Hz needs the model's step_size", field="step_size")
    inside = (f >= band_hz[0]) & (f <= band_hz[1])
    return inside if np.any(inside) else np.ones(f.size, dtype=bool)


def max_gain_squared(taps: np.ndarray, n_fft: int | None = None, *, band_hz=None,
                     step_size: float | None = None) -> float:
    """``max_f σ_max(Ĝ(f))²`` of an FIR bank (Q, P, M) on a fine FFT grid.

    ``band_hz=(lo, hi)``, with the model's ``step_size`` [s]: the maximum over the grid's frequencies in
    [lo, hi] (over every frequency when ``None``, or when the band holds none of the grid's).
    """
    n_fft, s2 = _gain2_spectrum(taps, n_fft)
    return float(np.max(s2[_in_band(n_fft, step_size, band_hz)]))


def excited_band_hz(model, floor: float = EXCITED_FLOOR):
    """The band ``(lo, hi)`` [Hz] the model's identification excited, or ``None``.

    From the identification drive the model keeps (``model.data[0]``; every input's Welch power spectrum,
    summed): the lowest and the highest frequency where that spectrum is at least ``floor`` of its peak,
    widened by one Welch bin each side. Everything between counts, dips included (a drive-shaped excitation
    is weakest at a resonance, where the gain is largest). ``None`` when the model keeps no record, the record
    is too short for a spectrum, or it excites every frequency.
    """
    data = getattr(model, "data", None)
    if data is None:
        return None
    u = np.asarray(data[0], dtype=np.float64)
    u = u[:, None] if u.ndim == 1 else u
    if u.shape[0] < 256 or not np.all(np.isfinite(u)):
        return None
    f, puu = signal.welch(u, fs=1.0 / model.step_size, nperseg=int(min(8192, u.shape[0] // 4)), axis=0)
    puu = puu.reshape(f.size, -1).sum(axis=1)
    peak = float(np.max(puu))
    if not peak > 0:
        return None
    above = np.nonzero(puu >= floor * peak)[0]
    df = float(f[1] - f[0])
    lo, hi = max(0.0, float(f[above[0]]) - df), min(float(f[-1]), float(f[above[-1]]) + df)
    if lo == 0.0 and hi >= float(f[-1]):
        return None
    return lo, hi


def _zero_phase(x: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``x`` (K, M) filtered by a zero-phase ``kernel`` whose lag 0 is at ``len(kernel) // 2`` (same length)."""
    c = len(kernel) // 2
    return signal.oaconvolve(x, kernel[:, None], axes=0)[c:c + x.shape[0]]


def pt_fxlms_batch(error: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Batch gradient ``Ĝᵀe``: ``g[n, m] = Σ_p Σ_i taps[i, p, m] · e[n + i, p]`` (zero past K).

    Parameters
    ----------
    error : ndarray, shape (K, P)
    taps : ndarray, shape (Q, P, M)

    Returns
    -------
    ndarray, shape (K, M)
    """
    k = error.shape[0]
    q, p_n, m_n = taps.shape
    n = block_grid(q)
    if k > 4 * n:      # long records: each error channel transformed once per block, not once per input
        return overlap_add(_correlation_bank(taps, n), np.asarray(error, dtype=np.float64), n)
    out = np.zeros((k, m_n))
    for m in range(m_n):
        for p in range(p_n):
            full = signal.oaconvolve(error[:, p], taps[::-1, p, m])
            out[:, m] += full[q - 1:q - 1 + k]
    return out


def _correlation_bank(taps: np.ndarray, n: int) -> np.ndarray:
    """The correlation with the FIR as a two-sided filter bank (F, M, P) on an ``n``-point grid: lag −i
    carries ``taps[i]`` (``g[t] = Σ_i taps[i] e[t + i]``), so :func:`~._blocks.overlap_add` applies it."""
    q = taps.shape[0]
    rev = np.zeros((n,) + taps.shape[1:])
    rev[0] = taps[0]
    rev[n - q + 1:] = taps[:0:-1]                      # taps[i] at row n − i: lag −i
    return np.swapaxes(np.fft.rfft(rev, axis=0), 1, 2)


@numba.njit(cache=True)
def _per_sample(w, error, taps, mu):
    k_n = error.shape[0]
    q_n, p_n, m_n = taps.shape
    for k in range(k_n):              # the sample just played
        for p in range(p_n):
            ek = mu * error[k, p]
            for m in range(m_n):
                for i in range(q_n):      # the Q weights behind it
                    n = k - i
                    if n < 0:
                        break             # no wrap-around into the previous period
                    w[n, m] += ek * taps[i, p, m]
    return w


def pt_fxlms_per_sample(drive: np.ndarray, error: np.ndarray, taps: np.ndarray, mu: float) -> np.ndarray:
    """The literal per-sample law over one batch; returns the updated drive (K, M).

    Reference implementation of eq. 5 (O(K·Q) per channel pair), for checking the FFT form.
    """
    w = np.array(drive, dtype=np.float64, copy=True)
    return _per_sample(w, np.ascontiguousarray(error, dtype=np.float64),
                       np.ascontiguousarray(taps, dtype=np.float64), float(mu))


class PTFxLMS(UpdateLaw):
    """PT-Fx-LMS drive update.

    Parameters
    ----------
    step : float
        μₙ when ``normalized`` (default 1.0; stable below ~2), else the raw μ.
    normalized : bool
        Normalize the step by ``max_f σ_max(Ĝ(f))²`` (portable across plants and units), the maximum over
        the band the model's identification excited (:func:`excited_band_hz`; the correction attenuated
        outside it where the model's gain is larger, see the module docstring).
    implementation : {"batch", "per-sample"}
        FFT correlation (fast) or the literal per-sample loop (reference).
    """

    name = "pt-fxlms"

    def __init__(self, step: float = 1.0, normalized: bool = True, implementation: str = "batch"):
        super().__init__()
        self.step = check_step(step, self.name)
        if implementation not in ("batch", "per-sample"):
            raise DfidConfigError(f"implementation must be 'batch' or 'per-sample', got {implementation!r}",
                                  field="implementation")
        self.normalized = bool(normalized)
        self.implementation = implementation

    def _setup(self, model, target):
        self.taps = np.ascontiguousarray(model.taps)
        self.gain_band_hz = excited_band_hz(model) if self.normalized else None
        n_fft, s2 = _gain2_spectrum(self.taps)
        self.gain2 = float(np.max(s2[_in_band(n_fft, model.step_size, self.gain_band_hz)]))
        if self.gain2 <= 0:
            raise DfidConfigError("the model's FIR is all zeros: no gradient to follow", field="model")
        self.mu = self.step / self.gain2 if self.normalized else self.step
        # outside the band, where the model's gain is larger than in it: the step the model's gain allows there
        self._weight = None
        if self.normalized and float(np.max(s2)) > self.gain2:
            weight = np.minimum(1.0, self.gain2 / np.maximum(s2, 1e-300))
            self._weight = np.roll(np.fft.irfft(weight, n_fft), n_fft // 2)   # zero phase, lag 0 in the middle

    def correction(self, drive, error):
        if self.implementation == "per-sample":
            step = pt_fxlms_per_sample(drive, error, self.taps, self.mu) - drive
        else:
            step = self.mu * pt_fxlms_batch(error, self.taps)
        return step if self._weight is None else _zero_phase(step, self._weight)

    def describe(self):
        mu = getattr(self, "mu", None)
        band = getattr(self, "gain_band_hz", None)
        return {**super().describe(), "normalized": self.normalized, "mu": None if mu is None else float(mu),
                "gain_band_hz": None if band is None else [float(b) for b in band],
                "out_of_band_weight": getattr(self, "_weight", None) is not None,
                "implementation": self.implementation}
