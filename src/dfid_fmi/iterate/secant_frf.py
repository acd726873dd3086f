"""The FRF model of the adaptive-frf law: Ĥ refined from every test by a multi-secant (or Broyden) update.

:class:`SecantFRF` holds Ĥ on the law's FFT grid, the identified Ĥ₀ it is pulled towards, the secant sums
Σ ΔY ΔUᴴ and Σ ΔU ΔUᴴ, the band weight and the frequency smoothing, and δ(f), the relative error of Ĥ's
prediction of the last drive change's response. :class:`~.adaptive_frf.AdaptiveInverseFRF` composes it
with the Anderson step (:mod:`.anderson`) and the record step (:mod:`.cg_step`); the equations are in
:mod:`.adaptive_frf`'s docstring.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from ._blocks import welch_sums
from .inverse_frf import largest_singular_value

__all__ = ["SecantFRF", "inner_taper"]


def inner_taper(f, band_hz, fraction: float) -> np.ndarray:
    """1 inside ``[lo, hi]`` but for half-cosine roll-offs of ``fraction`` of each edge *inside* it; 0 outside."""
    lo, hi = band_hz
    w = np.zeros_like(f)
    inside = (f >= lo) & (f <= hi)
    w[inside] = 1.0
    top = hi * (1 - fraction)
    roll = inside & (f > top)
    w[roll] = 0.5 + 0.5 * np.cos(np.pi * (f[roll] - top) / max(hi - top, 1e-12))
    if lo > 0:
        bottom = lo * (1 + fraction)
        roll = inside & (f < bottom)
        w[roll] = 0.5 - 0.5 * np.cos(np.pi * (f[roll] - lo) / max(bottom - lo, 1e-12))
    return w


class SecantFRF:
    """Ĥ (F, P, M) on an FFT grid of ``n_fft`` points, learned from the (ΔU, ΔY) pairs of successive tests.

    The attributes below exist once :meth:`setup` has bound it to a model and a target.

    Parameters
    ----------
    update : {"lsq", "broyden", "none"}
        The multi-secant least-squares fit of every pair, the rank-one update from the last pair, or none.
    smooth_hz : float
        Width of the frequency smoothing of the secant sums [Hz] (narrowing below ``2 * smooth_hz``).
    taper_fraction : float
        Width of the band weight's roll-off inside each band edge, as a fraction of the edge frequency.
    pair_weight : {"equal", "power"}
        How the ``"lsq"`` update weights the pairs: each scaled to unit in-band drive-change power, or as measured.

    Attributes
    ----------
    h, h0 : ndarray (F, P, M)
        The current and the identified FRF.
    weight : ndarray (F,)
        The band weight (1 inside the band, the roll-offs, 0 outside).
    model_error2 : ndarray (F,) or None
        δ(f)², once a test has measured it (exact form).
    previous : tuple or None
        The last test: (U, Y) spectra (exact form) or its (drive, error) in float32 (blocked form).
    reverse_next : bool
        The next pair reverses one Ĥ has just learned (after a rollback): it is no measurement of δ.
    updates : int
        Secant updates so far.
    """

    def __init__(self, update: str = "lsq", smooth_hz: float = 0.5, taper_fraction: float = 0.1,
                 pair_weight: str = "equal"):
        self.update, self.smooth_hz = update, float(smooth_hz)
        self.taper_fraction, self.pair_weight = float(taper_fraction), pair_weight

    def setup(self, model, target, n_fft: int, band) -> None:
        """Ĥ = Ĥ₀ from ``model``'s taps on ``n_fft`` points, the band weight of ``band`` (None: all bins) and
        the smoothing windows; the secant memory emptied. ``target`` (K, P) turns errors into responses."""
        self.n_fft = n_fft
        self.h = np.fft.rfft(model.taps, n=self.n_fft, axis=0)                  # (F, P, M)
        f = np.fft.rfftfreq(self.n_fft, model.step_size)
        self.weight = np.ones_like(f) if band is None else inner_taper(f, band, self.taper_fraction)
        self.smooth_bins = max(1, int(round(self.smooth_hz * self.n_fft * model.step_size)))
        # below 2·smooth_hz the window narrows to half the frequency (constant relative bandwidth, at least
        # 3 bins): a 0.5 Hz window at 0.2 Hz averages a gain that varies ~100-fold over it (no static gain)
        width = np.minimum(self.smooth_bins, np.maximum(3, np.round(0.5 * np.arange(self.h.shape[0]))))
        half = width.astype(np.int64) // 2
        low = np.arange(int(np.count_nonzero(2 * half + 1 < self.smooth_bins)))     # a prefix: half grows with f
        self._narrow = (np.clip(low - half[low], 0, None), low + half[low] + 1)
        inside = np.nonzero(self.weight > 0)[0]                       # blocked secant sums: the band + smoothing
        self._secant_bins = int(inside[-1]) + 1 + 2 * self.smooth_bins if inside.size else 1
        self.target = target
        self.previous = None
        self.updates = 0
        self.model_error2 = None
        self.reverse_next = False
        self.h0 = self.h.copy()
        self.syu = np.zeros_like(self.h)                                        # Σ ΔY ΔUᴴ (F, P, M)
        self.suu = np.zeros((self.h.shape[0], self.h.shape[2], self.h.shape[2]), dtype=complex)   # Σ ΔU ΔUᴴ

    # ----------------------------------------------------------------------- exact form

    def learn(self, drive, error, measure: bool = True) -> None:
        """The secant update of Ĥ from the last test to this one (exact form); with ``measure``, δ(f) first."""
        response = self.target - error
        u_f = np.fft.rfft(drive, n=self.n_fft, axis=0)
        y_f = np.fft.rfft(response, n=self.n_fft, axis=0)
        if self.previous is not None:
            du, dy = u_f - self.previous[0], y_f - self.previous[1]
            if measure and not self.reverse_next:      # a pair Ĥ has learned says nothing of its error
                self.measure_model_error(du, dy)
            if self.update != "none":
                (self.broyden if self.update == "broyden" else self.least_squares)(du, dy)
        self.previous = (u_f, y_f)
        self.reverse_next = False

    def measure_model_error(self, du, dy) -> None:
        """δ(f)² = S|ΔY − Ĥ ΔU|² / S|Ĥ ΔU|² (S: the secant's frequency smoothing, sums over the outputs): how
        far the current Ĥ (before it learns from this pair) mispredicted the response to the last drive change."""
        predicted = (self.h @ du[:, :, None])[:, :, 0]
        miss = self.smooth(np.sum(np.abs(dy - predicted) ** 2, axis=1))
        said = self.smooth(np.sum(np.abs(predicted) ** 2, axis=1))
        with np.errstate(divide="ignore", invalid="ignore"):
            self.model_error2 = np.where(said > 0, miss / said, np.inf)

    def broyden(self, du, dy) -> None:
        """Broyden update of Ĥ from the spectra of the last drive and response changes."""
        resid = dy - np.einsum("fpm,fm->fp", self.h, du)                        # (F, P)
        num = resid[:, :, None] * np.conj(du)[:, None, :]                       # (F, P, M)
        den = np.sum(np.abs(du) ** 2, axis=1)                                   # (F,)
        num, den = self.smooth(num), self.smooth(den).real
        delta = 1e-6 * den.max() if den.max() > 0 else 1.0
        self.h = self.h + self.weight[:, None, None] * num / (den + delta)[:, None, None]
        self.updates += 1

    def least_squares(self, du, dy) -> None:
        """Ĥ = (Σ w ΔY ΔUᴴ + λ Ĥ₀)(Σ w ΔU ΔUᴴ + λ I)⁻¹ over every pair so far, smoothed over
        frequency (w: ``pair_weight``)."""
        w = self.pair_scale(np.sum(np.abs(du) ** 2, axis=1))
        self.syu += w * self.smooth(dy[:, :, None] * np.conj(du)[:, None, :])
        self.suu += w * self.smooth(du[:, :, None] * np.conj(du)[:, None, :])
        self.solve_lsq()

    # ----------------------------------------------------------------------- blocked form (long records)

    def learn_blocked(self, drive, error, keep: bool = True) -> None:
        """The secant update of Ĥ from the last test to this one (blocked form: Welch sums on the grid); with
        ``keep``, this test becomes the last one (the law's Anderson step keeps it otherwise)."""
        if self.update != "none" and self.previous is not None:
            du = np.subtract(drive, self.previous[0], dtype=np.float32)         # float32 like the stored tests
            dy = np.subtract(self.previous[1], error, dtype=np.float32)         # Δy = Δ(target − e) = −Δe
            syu, suu = welch_sums(du, dy, self.n_fft, bins=self._secant_bins)  # Ĥ = Ĥ₀ where the band weight is 0
            del du, dy
            w = self.pair_scale(np.real(np.trace(suu[:self._secant_bins], axis1=1, axis2=2)))
            syu, suu = self.smooth(syu * w), self.smooth(suu * w)
            if self.update == "lsq":
                self.syu += syu
                self.suu += suu
                self.solve_lsq()
            else:                                                               # Broyden from the last pair
                num = syu - self.h @ suu
                den = np.real(np.trace(suu, axis1=1, axis2=2))
                delta = 1e-6 * den.max() if den.max() > 0 else 1.0
                self.h = self.h + self.weight[:, None, None] * num / (den + delta)[:, None, None]
                self.updates += 1
        if keep:
            self.previous = (drive.astype(np.float32), error.astype(np.float32))

    # ----------------------------------------------------------------------- shared pieces

    def solve_lsq(self) -> None:
        """Ĥ from the secant sums, regularized towards Ĥ₀ (λ = 1e-3 of the largest Σ ΔU ΔUᴴ trace), in band."""
        power = np.real(np.trace(self.suu, axis1=1, axis2=2))
        lam = (1e-3 * power.max() if power.max() > 0 else 1.0)
        eye = np.eye(self.h.shape[2])[None]
        rhs = self.syu + lam * self.h0
        fit = np.swapaxes(np.linalg.solve(np.swapaxes(self.suu + lam * eye, 1, 2).conj(),
                                          np.swapaxes(rhs, 1, 2).conj()), 1, 2).conj()
        w = self.weight[:, None, None]
        self.h = w * fit + (1 - w) * self.h0
        self.updates += 1

    def smooth(self, a):
        """Moving average over frequency: ``smooth_bins`` wide, narrowing to half the frequency below
        2·smooth_hz (at least 3 bins; see ``smooth_hz``)."""
        if self.smooth_bins <= 1:
            return a
        if np.iscomplexobj(a):
            return self.smooth(a.real) + 1j * self.smooth(a.imag)
        out = uniform_filter1d(a, self.smooth_bins, axis=0)
        lo, hi = self._narrow
        if lo.size:                                     # the low bins: a window of constant relative width
            c = np.zeros((hi[-1] + 1,) + a.shape[1:])
            np.cumsum(a[:hi[-1]], axis=0, out=c[1:])
            out[:lo.size] = (c[hi] - c[lo]) / (hi - lo).reshape((-1,) + (1,) * (a.ndim - 1))
        return out

    def pair_scale(self, power):
        """The factor a pair's sums are multiplied by (``pair_weight``): 1 / (its mean drive-change power
        in the band), from ``power`` (F',) = Σ_m |ΔU_m(f)|² over the first F' bins; 1 for "power" or an
        empty pair."""
        if self.pair_weight == "power":
            return 1.0
        inside = self.weight[:power.shape[0]] > 0
        mean = float(np.mean(power[inside])) if inside.any() else 0.0
        return 1.0 / mean if mean > 0 else 1.0

    def sigma2(self) -> float:
        """σ²: max |Ĥ|², or the largest singular value squared for several channels."""
        if self.h.shape[1:] == (1, 1):
            return float(np.max(np.abs(self.h[:, 0, 0]) ** 2))
        return largest_singular_value(self.h, 4096) ** 2
