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
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import signal

from ..errors import DfidConfigError
from ._blocks import block_grid, overlap_add
from .base import UpdateLaw, check_step

__all__ = ["PTFxLMS", "pt_fxlms_batch", "pt_fxlms_per_sample", "max_gain_squared"]


def max_gain_squared(taps: np.ndarray, n_fft: int | None = None) -> float:
    """``max_f σ_max(Ĝ(f))²`` of an FIR bank (Q, P, M) on a fine FFT grid."""
    q = taps.shape[0]
    n_fft = n_fft or max(8192, int(2 ** np.ceil(np.log2(8 * q))))
    h = np.fft.rfft(taps, n=n_fft, axis=0)  # (F, P, M)
    if h.shape[1] == 1 and h.shape[2] == 1:
        return float(np.max(np.abs(h[:, 0, 0]) ** 2))
    return float(np.max(np.linalg.svd(h, compute_uv=False)[:, 0] ** 2))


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
        Normalize the step by ``max_f σ_max(Ĝ(f))²`` (portable across plants and units).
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
        self.gain2 = max_gain_squared(self.taps)
        if self.gain2 <= 0:
            raise DfidConfigError("the model's FIR is all zeros: no gradient to follow", field="model")
        self.mu = self.step / self.gain2 if self.normalized else self.step

    def correction(self, drive, error):
        if self.implementation == "per-sample":
            return pt_fxlms_per_sample(drive, error, self.taps, self.mu) - drive
        return self.mu * pt_fxlms_batch(error, self.taps)

    def describe(self):
        mu = getattr(self, "mu", None)
        return {**super().describe(), "normalized": self.normalized, "mu": None if mu is None else float(mu),
                "implementation": self.implementation}
