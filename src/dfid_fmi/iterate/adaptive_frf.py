"""Inverse-FRF iteration whose FRF learns from every physical test (a multi-secant update).

The regularized inverse of :mod:`.inverse_frf` is only as good as the FRF it inverts, and an FRF
identified around the operating point with a generic excitation can be far from the plant's
behaviour along the target's trajectory (a nonlinear plant's secant gain at the target's level,
its jacking, its saturation). Every test played during the iteration is a measurement of the
plant along that trajectory: the change between two tests, drive ΔU and response ΔY, satisfies
``ΔY ≈ H ΔU`` for the *local* FRF. By default (``update="lsq"``) Ĥ is, per frequency, the
least-squares fit of every such pair seen so far, pulled towards the identified FRF Ĥ₀ where
the tests carried little drive change,

    Ĥ = (Σ ΔY ΔUᴴ + λ Ĥ₀)(Σ ΔU ΔUᴴ + λ I)⁻¹,

with the sums smoothed over neighbouring bins (0.5 Hz) so a bin is not fitted to noise, and
λ = 1e-3 of the largest smoothed ΣΔU ΔUᴴ. ``update="broyden"`` is the rank-one secant update of
Broyden (1965) from the last pair only, ``Ĥ ← Ĥ + (ΔY − Ĥ ΔU) ΔUᴴ / (ΔUᴴ ΔU + δ)`` (the least-squares
form generalizes it to all pairs, as in multi-secant quasi-Newton methods). Correcting the model
from the rig's own measured responses during iteration is the "internal model update" of the
DFID literature (paper ref. [19]). The next step is the regularized inverse of the updated Ĥ.

Three details the plain inverse FRF gets wrong on long records (measured; see README):

* the record is zero-padded to at least ``2K + 2Q`` so the inverse's long impulse response does
  not wrap around;
* the correction is cut at the band edge (a half-cosine roll-off *inside* the band) instead of
  running on above it where the model is not measured;
* the correction is faded in over the first ``edge_s`` seconds (and out over the last), so drive
  row 0 stays at rest: the rig starts from rest, and a step at row 0 is in every test.

On top of the FRF's secant update, the step is accelerated across tests (``depth`` > 0, default
5): Anderson's type-II acceleration (Anderson 1965; Walker & Ni 2011) of the fixed-point iteration
``u ← u + L(e)``. With the last ``depth`` tests' differences ΔU_j = u_k − u_j, ΔE_j = e_k − e_j
(secant pairs of the plant along the trajectory, time-varying ones included), γ minimizes
‖e_k − ΔE γ‖ and the next drive is u* + L(e*), u* = u_k − ΔU γ, e* = e_k − ΔE γ. γ is fitted
per Hann window of ``window_s`` (50 % overlap, a partition of unity) and blended in time, so the
extrapolation follows a plant whose local gain changes along the record (end stops engaging, a
damper in rebound). Measured on the zoo (``benchmarks/bench_zoo.py``): 85 tests over the 18
cells instead of 108 without it, and no cell needing more.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as sfft
from scipy.ndimage import uniform_filter1d

from ..errors import DfidConfigError
from ..identify.excitation import check_band
from .base import UpdateLaw, check_step
from .inverse_frf import InverseFRF, largest_singular_value

__all__ = ["AdaptiveInverseFRF"]


def _inner_taper(f, band_hz, fraction: float) -> np.ndarray:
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


def _hann_partition(k: int, n_win: int) -> list:
    """``n_win`` Hann windows over ``k`` rows with 50 % overlap, normalized to sum to 1 at every row, each as
    ``(first row, weights over its support)``: O(k) memory (a row lies in at most two windows)."""
    if n_win <= 1:
        return [(0, np.ones(k))]
    hop = (k - 1) / (n_win - 1)
    rows = np.arange(k)
    windows, total = [], np.zeros(k)
    for w in range(n_win):
        i0, i1 = max(0, int(np.floor((w - 1) * hop))), min(k, int(np.ceil((w + 1) * hop)) + 1)
        x = (rows[i0:i1] - w * hop) / hop
        weight = np.where(np.abs(x) < 1, 0.5 + 0.5 * np.cos(np.pi * x), 0.0)
        total[i0:i1] += weight
        windows.append((i0, weight))
    return [(i0, weight / total[i0:i0 + weight.size]) for i0, weight in windows]


class AdaptiveInverseFRF(UpdateLaw):
    """Regularized inverse-FRF step on an FRF refined from every test (multi-secant least squares).

    Parameters
    ----------
    step : float
        β of the inverse step (default 1).
    epsilon : float
        Tikhonov regularization relative to ``max |Ĥ|²`` (default 1e-6: on the zoo, 1e-3 — the
        inverse-FRF default — leaves gains more than 30 dB below the peak under-corrected, so a
        lightly damped plant or a broadband target converges by a few dB per test; see
        ``benchmarks/bench_zoo.py``).
    band_hz : (float, float), "model" or None
        Correct only inside this band (default: the model's identification band).
    taper_fraction : float
        Width of the roll-off inside each band edge, as a fraction of the edge frequency.
    update : {"lsq", "broyden", "none"}
        ``"broyden"``: the rank-one secant update from the last (ΔU, ΔY) pair; ``"lsq"`` (default:
        fewer tests on the zoo, ``benchmarks/bench_zoo.py``): Ĥ is
        the least-squares fit of every (ΔU, ΔY) pair seen so far, regularized towards the
        identified FRF where the tests carried little drive change (a multi-secant update);
        ``"none"``: a plain inverse FRF with the padding, band and edge fixes.
    smooth_hz : float
        Width of the frequency smoothing of the secant update [Hz].
    edge_s : float
        Fade-in (and fade-out) of the correction at the record's ends [s].
    depth : int
        Past tests in the Anderson acceleration (0: none; default 5).
    window_s : float or None
        Length of the windows γ is fitted over [s] (default 4; None: one γ for the record).
    """

    name = "adaptive-frf"

    def __init__(self, step: float = 1.0, epsilon: float = 1e-6, band_hz="model", taper_fraction: float = 0.1,
                 update: str = "lsq", smooth_hz: float = 0.5, edge_s: float = 0.1, depth: int = 5,
                 window_s: float | None = 4.0):
        super().__init__()
        self.step = check_step(step, self.name)
        for name, value, ok in (("epsilon", epsilon, epsilon > 0), ("taper_fraction", taper_fraction,
                                                                   0 <= taper_fraction < 1),
                                ("smooth_hz", smooth_hz, smooth_hz >= 0), ("edge_s", edge_s, edge_s >= 0)):
            if not (np.isfinite(value) and ok):
                raise DfidConfigError(f"adaptive-frf: {name} out of range: {value!r}", field=name)
        if band_hz not in (None, "model"):
            band_hz = check_band(band_hz)
        self.epsilon, self.band_hz, self.taper_fraction = float(epsilon), band_hz, float(taper_fraction)
        update = {True: "broyden", False: "none"}.get(update, update)
        if update not in ("broyden", "lsq", "none"):
            raise DfidConfigError(f"adaptive-frf: update must be 'broyden', 'lsq' or 'none', got {update!r}",
                                  field="update")
        self.update, self.smooth_hz, self.edge_s = update, float(smooth_hz), float(edge_s)
        if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or depth < 0:
            raise DfidConfigError(f"adaptive-frf: depth must be an integer >= 0, got {depth!r}", field="depth")
        if window_s is not None and not (np.isfinite(window_s) and window_s > 0):
            raise DfidConfigError(f"adaptive-frf: window_s must be > 0 or None, got {window_s!r}", field="window_s")
        self.depth, self.window_s = int(depth), None if window_s is None else float(window_s)

    def _setup(self, model, target):
        k = target.shape[0]
        q = model.taps.shape[0]
        self.n_fft = sfft.next_fast_len(2 * k + 2 * q, real=True)
        self.h = np.fft.rfft(model.taps, n=self.n_fft, axis=0)                  # (F, P, M)
        f = np.fft.rfftfreq(self.n_fft, model.step_size)
        band = InverseFRF.model_band(model) if self.band_hz == "model" else self.band_hz
        self.weight = np.ones_like(f) if band is None else _inner_taper(f, band, self.taper_fraction)
        self.band_used_hz = band
        self.smooth_bins = max(1, int(round(self.smooth_hz * self.n_fft * model.step_size)))
        n_edge = min(int(round(self.edge_s / model.step_size)), k // 4)
        fade = np.ones(k)
        if n_edge > 0:
            ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_edge) / n_edge)
            fade[:n_edge], fade[k - n_edge:] = ramp, ramp[::-1]
        self.fade = fade[:, None]
        n_win = 1 if self.window_s is None else max(1, int(round(2 * k * model.step_size / self.window_s)) - 1)
        self.windows = _hann_partition(k, n_win)                                # Σ_w = 1 at every row
        self.history = []                                                      # (drive, error) of recent tests
        self.target = target
        self.previous = None                                                   # (U, Y) spectra of the last test
        self.updates = 0
        self.h0 = self.h.copy()
        self.syu = np.zeros_like(self.h)                                        # Σ ΔY ΔUᴴ (F, P, M)
        self.suu = np.zeros((self.h.shape[0], self.h.shape[2], self.h.shape[2]), dtype=complex)   # Σ ΔU ΔUᴴ

    def reset_memory(self):
        self.previous = None
        self.history = []

    def _secant(self, du, dy):
        """Broyden update of Ĥ from the spectra of the last drive and response changes."""
        resid = dy - np.einsum("fpm,fm->fp", self.h, du)                        # (F, P)
        num = resid[:, :, None] * np.conj(du)[:, None, :]                       # (F, P, M)
        den = np.sum(np.abs(du) ** 2, axis=1)                                   # (F,)
        num, den = self._smooth(num), self._smooth(den).real
        delta = 1e-6 * den.max() if den.max() > 0 else 1.0
        self.h = self.h + self.weight[:, None, None] * num / (den + delta)[:, None, None]
        self.updates += 1

    def _smooth(self, a):
        if self.smooth_bins <= 1:
            return a
        return uniform_filter1d(a.real, self.smooth_bins, axis=0) + 1j * uniform_filter1d(a.imag, self.smooth_bins, axis=0)

    def _least_squares(self, du, dy):
        """Ĥ = (Σ ΔY ΔUᴴ + λ Ĥ₀)(Σ ΔU ΔUᴴ + λ I)⁻¹ over every pair so far, smoothed over frequency."""
        self.syu += self._smooth(dy[:, :, None] * np.conj(du)[:, None, :])
        self.suu += self._smooth(du[:, :, None] * np.conj(du)[:, None, :])
        power = np.real(np.trace(self.suu, axis1=1, axis2=2))
        lam = (1e-3 * power.max() if power.max() > 0 else 1.0)
        eye = np.eye(self.h.shape[2])[None]
        rhs = self.syu + lam * self.h0                                          # (F, P, M)
        fit = np.swapaxes(np.linalg.solve(np.swapaxes(self.suu + lam * eye, 1, 2).conj(),
                                          np.swapaxes(rhs, 1, 2).conj()), 1, 2).conj()
        w = self.weight[:, None, None]
        self.h = w * fit + (1 - w) * self.h0
        self.updates += 1

    def _inverse_step(self, e_f):
        hh = np.conj(np.swapaxes(self.h, 1, 2))                                 # (F, M, P)
        if self.h.shape[1:] == (1, 1):
            g2 = np.abs(self.h[:, 0, 0]) ** 2
            return (hh[:, 0, 0] / (g2 + self.epsilon * g2.max()) * e_f[:, 0])[:, None]
        sig = largest_singular_value(self.h, 4096)
        eye = np.eye(self.h.shape[2])[None]
        return np.linalg.solve(hh @ self.h + self.epsilon * sig ** 2 * eye, hh @ e_f[:, :, None])[:, :, 0]

    def _step_for(self, error):
        """β L(e): the regularized inverse step on the current Ĥ, in band, faded at the ends."""
        k = error.shape[0]
        du_f = self._inverse_step(np.fft.rfft(error, n=self.n_fft, axis=0)) * self.weight[:, None]
        return self.step * np.fft.irfft(du_f, n=self.n_fft, axis=0)[:k] * self.fade

    def _anderson(self, drive, error):
        """(u*, e*): the drive and error extrapolated from the recent tests, γ fitted per window."""
        self.history = (self.history + [(drive.copy(), error.copy())])[-(self.depth + 1):]
        if len(self.history) < 2:
            return drive, error
        past = self.history[:-1]
        m = len(past)
        gamma = np.zeros((error.shape[0], m))
        for i0, phi in self.windows:                    # one window's slice at a time: no (K, ., m) array
            i1 = i0 + phi.size
            de = np.stack([error[i0:i1] - e[i0:i1] for _, e in past], -1)    # (L, P, m)
            a = np.einsum("k,kpi,kpj->ij", phi, de, de)
            g = np.linalg.solve(a + (1e-6 * np.trace(a) + 1e-300) * np.eye(m),
                                np.einsum("k,kpi,kp->i", phi, de, error[i0:i1]))
            gamma[i0:i1] += phi[:, None] * g[None, :]
        u_star, e_star = drive.copy(), error.copy()
        for i, (u, e) in enumerate(past):
            u_star -= gamma[:, i:i + 1] * (drive - u)
            e_star -= gamma[:, i:i + 1] * (error - e)
        return u_star, e_star

    def correction(self, drive, error):
        response = self.target - error
        u_f = np.fft.rfft(drive, n=self.n_fft, axis=0)
        y_f = np.fft.rfft(response, n=self.n_fft, axis=0)
        if self.update != "none" and self.previous is not None:
            update = self._secant if self.update == "broyden" else self._least_squares
            update(u_f - self.previous[0], y_f - self.previous[1])
        self.previous = (u_f, y_f)
        if self.depth == 0:
            return self._step_for(error)
        u_star, e_star = self._anderson(drive, error)
        return u_star - drive + self._step_for(e_star)

    def describe(self):
        return {**super().describe(), "epsilon": self.epsilon,
                "band_used_hz": None if self.band_used_hz is None else [float(b) for b in self.band_used_hz],
                "update": self.update, "smooth_hz": self.smooth_hz, "edge_s": self.edge_s, "depth": self.depth,
                "window_s": self.window_s,
                "secant_updates": int(getattr(self, "updates", 0))}
