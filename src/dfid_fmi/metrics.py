"""Error metrics: normalized error energy (NEE) and friends.

NEE follows the paper (Balasubramanya & Southward 2024, eq. 10): ``NEE = eᵀe / dᵀd`` over the
whole record and every channel, usually quoted in dB (``10·log10``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["nee", "nee_db"]


def _as2d(x) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    return a[:, None] if a.ndim == 1 else a


def nee(error, reference) -> float:
    """Normalized error energy ``Σ e² / Σ d²`` (a ratio, not dB).

    Parameters
    ----------
    error : array_like, shape (K,) or (K, P)
        Error signal ``d − y`` (same units as ``reference``).
    reference : array_like, shape (K,) or (K, P)
        The signal the error is normalized by (target, or measured response).
    """
    e, d = _as2d(error), _as2d(reference)
    if e.shape != d.shape:
        raise ValueError(f"error has shape {e.shape} but reference has shape {d.shape}")
    den = float(np.sum(d * d))
    if den == 0.0:
        raise ValueError("the reference signal has zero energy: NEE is undefined")
    return float(np.sum(e * e)) / den


def nee_db(error, reference) -> float:
    """:func:`nee` in dB, ``10·log10(Σ e² / Σ d²)``; ``-inf`` for a zero error."""
    ratio = nee(error, reference)
    return float(10.0 * np.log10(ratio)) if ratio > 0 else float("-inf")
