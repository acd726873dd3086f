"""Conventional DFID with a regularized inverse FRF (the Remote Parameter Control family).

``u += β · IFFT( (ĤᴴĤ + εI)⁻¹ Ĥᴴ · E )`` per frequency, with ``ε = ε_rel · max_f σ_max(Ĥ)²``,
the correction zeroed outside a band (half-cosine edges), and β per input channel. For one
channel this is ``Ĥ* / (|Ĥ|² + ε) · E``. The record is zero-padded (K + 2Q, rounded up to a fast
FFT length) so that the inverse's non-causal part does not wrap around the record.

Long records (``blocked=None``: when that padded FFT would be more than four times the block
grid of :func:`~._blocks.block_grid`) build the inverse on the block grid instead and apply it as a
two-sided FIR by overlap-add (:mod:`._blocks`): no (record × inputs × outputs) array.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as sfft

from ..identify.excitation import check_band
from ..identify.frf import band_taper
from ..errors import DfidConfigError
from ._blocks import block_grid, overlap_add
from .base import UpdateLaw, check_step

__all__ = ["InverseFRF", "largest_singular_value", "tikhonov_inverse"]


def largest_singular_value(h: np.ndarray, block: int = 65536) -> float:
    """``max_f σ_max(H(f))`` of an FRF bank (F, P, M), computed ``block`` frequencies at a time."""
    return max(float(np.max(np.linalg.svd(h[a:a + block], compute_uv=False)[:, 0]))
               for a in range(0, h.shape[0], block))


def tikhonov_inverse(h: np.ndarray, epsilon: float, *, block: int = 65536, overwrite: bool = False) -> np.ndarray:
    """The Tikhonov-regularized inverse bank ``(ĤᴴĤ + ε σ² I)⁻¹ Ĥᴴ`` of an FRF bank ``h`` (F, P, M) → (F, M, P).

    σ² is ``max_f |Ĥ(f)|²`` for one channel and ``max_f σ_max(Ĥ(f))²`` for several; the banks are
    solved ``block`` frequencies at a time. ``overwrite=True`` writes a square bank's inverse into
    ``h`` itself (one (F, M, M) array in memory)."""
    p_n, m_n = h.shape[1:]
    if p_n == 1 and m_n == 1:
        g2 = np.abs(h[:, 0, 0]) ** 2
        return (np.conj(h[:, 0, 0]) / (g2 + epsilon * g2.max()))[:, None, None]
    eps = epsilon * largest_singular_value(h, block) ** 2
    inv = h if (overwrite and p_n == m_n) else np.empty((h.shape[0], m_n, p_n), dtype=complex)
    eye = np.eye(m_n)[None]
    for a in range(0, h.shape[0], block):
        hb = h[a:a + block].copy()
        hh = np.conj(np.swapaxes(hb, 1, 2))                                      # (B, M, P)
        inv[a:a + block] = np.linalg.solve(hh @ hb + eps * eye, hh)
    return inv


class InverseFRF(UpdateLaw):
    """Regularized inverse-FRF drive update.

    Parameters
    ----------
    step : float or sequence of float
        β, one value or one per input channel (default 1.0).
    epsilon : float
        Regularization ε relative to ``max |Ĥ|²`` (default 1e-3).
    band_hz : (float, float), "model" or None
        Correct only inside this band. ``"model"`` (default): the band the model was identified
        in (outside it the model is not measured), or all frequencies when the model records no
        band; None: all frequencies.
    taper_fraction : float
        Edge roll-off of the band, as a fraction of the edge frequency.
    regularization : {"tikhonov", "svd"}
        ``(ĤᴴĤ + εI)⁻¹Ĥᴴ`` or a truncated-SVD pseudo-inverse that drops the singular values
        below ``sqrt(ε)·σ_max`` (per frequency, MIMO).
    block : int
        Frequencies processed at once while building the inverse (bounds the memory of long
        records; the result does not depend on it).
    blocked : bool or None
        Build the inverse on a block grid and apply it by overlap-add (None, default: when the
        padded record's FFT would be longer than four block grids; True/False force it).
    block_fft : int or None
        Points of the block grid (None: ``max(2**15, 4 * taps)`` rounded to a fast length).
    """

    name = "inverse-frf"

    def __init__(self, step=1.0, epsilon: float = 1e-3, band_hz="model", taper_fraction: float = 0.25,
                 regularization: str = "tikhonov", block: int = 65536, blocked: bool | None = None,
                 block_fft: int | None = None):
        super().__init__()
        self.beta = check_step(step, self.name, per_channel=True)
        self.step = float(self.beta.mean())
        if not (np.isfinite(epsilon) and epsilon > 0):
            raise DfidConfigError(f"inverse-frf: epsilon must be > 0, got {epsilon!r}", field="epsilon")
        if band_hz is not None and band_hz != "model":
            band_hz = check_band(band_hz)
        if not 0 <= taper_fraction <= 1:
            raise DfidConfigError(f"inverse-frf: taper_fraction must be in [0, 1], got {taper_fraction!r}",
                                  field="taper_fraction")
        if regularization not in ("tikhonov", "svd"):
            raise DfidConfigError(f"inverse-frf: regularization must be 'tikhonov' or 'svd', got {regularization!r}",
                                  field="regularization")
        if int(block) < 1:
            raise DfidConfigError(f"inverse-frf: block must be >= 1, got {block!r}", field="block")
        self.epsilon = float(epsilon)
        self.band_hz = band_hz
        self.taper_fraction = float(taper_fraction)
        self.regularization = regularization
        self.block = int(block)
        if blocked not in (None, True, False):
            raise DfidConfigError(f"inverse-frf: blocked must be True, False or None, got {blocked!r}", field="blocked")
        if block_fft is not None and (isinstance(block_fft, bool) or not isinstance(block_fft, (int, np.integer))
                                      or block_fft < 64):
            raise DfidConfigError(f"inverse-frf: block_fft must be an integer >= 64 or None, got {block_fft!r}",
                                  field="block_fft")
        self.blocked, self.block_fft = blocked, None if block_fft is None else int(block_fft)

    @staticmethod
    def model_band(model):
        """The band a model was identified in (``info["auto"]["band_hz"]`` or ``info["band_hz"]``), or None."""
        band = (model.info.get("auto") or {}).get("band_hz") or model.info.get("band_hz")
        return tuple(band) if band else None

    def _setup(self, model, target):
        k = target.shape[0]
        q, p_n, m_n = model.taps.shape
        if self.beta.size not in (1, m_n):
            raise DfidConfigError(f"inverse-frf: step has {self.beta.size} values but the model has {m_n} "
                                  f"inputs {list(model.inputs)}", field="step")
        if self.regularization == "svd" and p_n == m_n == 1:
            raise DfidConfigError("inverse-frf: regularization = 'svd' needs several channels; for one channel "
                                  "the Tikhonov inverse is the same up to the cut-off (use 'tikhonov')",
                                  field="regularization")
        band = self.model_band(model) if self.band_hz == "model" else self.band_hz
        self.inverse = None   # release a previous inverse before building the next
        n_exact = sfft.next_fast_len(k + 2 * q, real=True)
        n_block = block_grid(q, self.block_fft)
        if n_block < 2 * q:
            raise DfidConfigError(f"inverse-frf: block_fft = {n_block} is shorter than twice the model's {q} taps",
                                  field="block_fft")
        self.is_blocked = n_exact > 4 * n_block if self.blocked is None else self.blocked
        self.n_fft = n_block if self.is_blocked else n_exact
        h = np.fft.rfft(model.taps, n=self.n_fft, axis=0)                      # (F, P, M)
        f = np.fft.rfftfreq(self.n_fft, model.step_size)
        if self.regularization == "tikhonov":       # square banks inverted in place, block by block
            inv = tikhonov_inverse(h, self.epsilon, block=self.block, overwrite=True)
        else:                                          # truncated SVD (several channels only)
            sig_max = largest_singular_value(h, self.block)
            inv = h if p_n == m_n else np.empty((h.shape[0], m_n, p_n), dtype=complex)
            for a in range(0, h.shape[0], self.block):
                u_, sv, vh = np.linalg.svd(h[a:a + self.block].copy(), full_matrices=False)
                keep = sv >= np.sqrt(self.epsilon) * sig_max
                sinv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
                inv[a:a + self.block] = np.conj(np.swapaxes(vh, 1, 2)) @ (sinv[:, :, None] *
                                                                           np.conj(np.swapaxes(u_, 1, 2)))
        del h
        if band is not None:
            inv *= band_taper(f, band, self.taper_fraction)[:, None, None]
        self.band_used_hz = band
        self.inverse = inv
        self.frequencies_hz = f

    def correction(self, drive, error):
        if self.is_blocked:
            du = overlap_add(self.inverse, error, self.n_fft)
            du *= self.beta if self.beta.size > 1 else self.beta[0]
            return du
        k = error.shape[0]
        e_f = np.fft.rfft(error, n=self.n_fft, axis=0)                          # (F, P)
        du_f = np.einsum("fmp,fp->fm", self.inverse, e_f)
        du = np.fft.irfft(du_f, n=self.n_fft, axis=0)[:k]
        return du * (self.beta if self.beta.size > 1 else self.beta[0])

    def describe(self):
        return {**super().describe(), "beta": self.beta.tolist(), "epsilon": self.epsilon,
                "band_hz": self.band_hz if self.band_hz in (None, "model") else list(self.band_hz),
                "band_used_hz": None if getattr(self, "band_used_hz", None) is None else
                [float(b) for b in self.band_used_hz],
                "regularization": self.regularization,
                "form": "blocked" if getattr(self, "is_blocked", False) else "exact",
                "fft_points": int(getattr(self, "n_fft", 0))}
