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

with the sums smoothed over neighbouring bins (0.5 Hz, narrowing to half the frequency below
1 Hz, so a gain that grows from zero — a plant with no static gain — is not averaged over a window
wider than the frequency) so a bin is not fitted to noise, and λ = 1e-3 of the largest smoothed
ΣΔU ΔUᴴ. ``update="broyden"`` is the rank-one secant update of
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
damper in rebound). Without it (``depth=0``) some of the zoo's cells do not reach the threshold
within the bench's test budget (``benchmarks/bench_zoo.py``, ``benchmarks/results/zoo.md``).

The step itself is solved over the record (``cg_iter`` > 0, default 10): the regularized
frequency-domain inverse is the least-squares answer for an infinitely long record, and near the
record's start its correction would need drive before t = 0 (it leads the error it corrects), which
is cut off, so the error of the first second is corrected only in part at every test (on the half
car much of the correction for an error in the first second falls before t = 0, and that second
then holds most of the error). The step is therefore refined by conjugate
gradients on ``min ‖e − Ĥ B x‖² + ε σ² ‖x‖²`` with the drive change ``B x`` confined to the record,
the band and the fades, started from and preconditioned by the frequency-domain inverse (each
iteration: two passes through Ĥ and the band filter and one through the preconditioner, by FFT) —
the norm-optimal step of ILC (Amann, Owens & Rogers 1996) on the secant-updated model.

The regularization is relaxed per frequency once a test has measured the model's error
(``relax_epsilon``, default True): λ(f) = min(ε σ², |Ĥ(f)|² δ(f)²), δ(f) the relative error of
Ĥ's prediction of the response to the last drive change. With a model error of relative size δ,
(1 + δ²)⁻¹ Ĥ⁻¹ is the minimum-mean-square step, and ε σ² caps it where the rig has not confirmed
the model. ``relax_epsilon="mmse"`` drops the cap, λ(f) = |Ĥ(f)|² δ(f)²: it also damps the step
where the tests show the model wrong (a response partly not linear in the drive), so the iteration
does not chase what the model cannot predict.

Long records (rig-sized problems: tens of minutes × many channels) use the *blocked* form
(``blocked=None``: automatically when the padded record would need more than four times the
block grid): Ĥ, Ĥ₀ and the secant sums live on a grid of ``block_fft`` points (default
``max(2¹⁵, 4 Q)`` rounded to a fast length — a frequency resolution finer than the identified
FIR's), the secant sums are Welch averages of the (ΔU, ΔY) pair over Hann segments of that length
(50 % overlap) instead of the smoothed full-record cross products, and the regularized inverse is
applied as a two-sided FIR of ``block_fft`` taps by overlap-add over time blocks, so no array is
(record × outputs × inputs); the stored past tests of the Anderson step are float32 there. The
two forms agree to the inverse's impulse-response truncation (``tests/iterate/test_adaptive_frf.py``).
"""

from __future__ import annotations

from functools import partial

import numba
import numpy as np
from scipy import fft as sfft
from scipy.ndimage import uniform_filter1d

from ..errors import DfidConfigError
from ..identify.excitation import check_band
from ._blocks import block_grid, overlap_add, welch_sums
from ._threads import n_threads, run_all, split
from .base import UpdateLaw, check_step
from .inverse_frf import InverseFRF, largest_singular_value, tikhonov_inverse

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


#: the smallest λ of ``relax_epsilon="mmse"``, relative to σ² (a confirmed model is inverted to this)
MMSE_FLOOR = 1e-12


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
        Width of the frequency smoothing of the secant update [Hz]; below ``2 * smooth_hz`` the window
        narrows to half the frequency (at least 3 bins), so a gain that changes fast at low frequency
        (a plant with no static gain: ∝ f²) is not averaged over a window wider than the frequency.
    edge_s : float
        Fade-in (and fade-out) of the correction at the record's ends [s].
    depth : int
        Past tests in the Anderson acceleration (0: none; default 5).
    window_s : float or None
        Length of the windows γ is fitted over [s] (default 4; None: one γ for the record).
    blocked : bool or None
        Use the blocked form for long records (None, default: when the padded record's FFT would be
        longer than ``4 * block_fft``; True/False force it).
    block_fft : int or None
        Grid of the blocked form (None: ``max(2**15, 4 * taps)`` rounded to a fast FFT length).
    cg_iter : int
        Preconditioned conjugate-gradient iterations refining each step over the record (default 10;
        0: the frequency-domain inverse alone). The blocked form (long records) takes the
        frequency-domain inverse alone whatever ``cg_iter`` says: on records of many minutes the
        first second is a small share.
    on_rollback : {"learn", "forget"}
        What a test the loop rolls back leaves behind (:meth:`rejected`): its measurement, in Ĥ and
        in the Anderson step's past tests (default), or nothing.
    relax_epsilon : {"auto", "mmse", True, False}
        Set the regularization, per frequency, from the model error the last test measured, δ(f) the
        relative error of Ĥ's prediction of the last drive change's response (smoothed like the secant
        sums). ``"mmse"``: λ(f) = |Ĥ(f)|² δ(f)², the minimum-mean-square step for a model error
        of that size, kept within [:data:`MMSE_FLOOR` σ², σ²]: it inverts (nearly) fully where the rig has
        confirmed the model and damps the step where a test showed the model wrong (a plant whose response
        is partly not linear in the drive: tyres that leave the pad, saturating valves), so the iteration
        does not chase what the model cannot predict. True: λ(f) = min(ε σ², |Ĥ(f)|² δ(f)²), never more
        than ε says. ``"auto"`` (default): ``"mmse"`` on a model identified at the test's level because
        white noise would have overdriven the rig (``model.info["auto"]["excitation"] == "test-level"``:
        saturations are in play at the test's level, so the linear model's error is large), else True. False: λ = ε σ² at every frequency. The blocked form keeps λ = ε σ². After a rollback, the pair back to the best drive (the
        rolled-back pair reversed, which Ĥ has just learned) is not taken as a measurement of δ.
    pair_weight : {"equal", "power"}
        How the ``"lsq"`` update weights the (ΔU, ΔY) pairs (default ``"equal"``): each pair scaled to unit
        mean drive-change power over the band, so Ĥ minimizes the sum of the pairs' *relative* prediction
        errors and every test counts alike; ``"power"``: as measured, so the first drive change, much
        larger than the later ones, sets Ĥ. On a plant whose gain changes with amplitude (cubic springs)
        the later, smaller changes around the current drive are the secant the next step needs, which is
        why ``"equal"`` is the default.
    mean_gate_db : float or None
        Off by default (None). A number [dB]: the first step (before any test) leaves the error's mean
        uncorrected on an output whose identification measured a mean response the linear model does not
        explain by more than this, |mean(y − ŷ)| re the response's RMS (``model.info["unexplained_mean_db"]``),
        in the direction of the target's mean (``model.info["unexplained_mean"]`` and the target's mean re
        the operating point have the same sign): a rectifying plant (an asymmetric damper that jacks) makes
        its mean from the motion, and the model's static gain would put a mean drive under it that the next
        tests must take back. The first test (the zero drive, unless a first drive is given) is then not
        remembered: the secant pairs and the Anderson step start from the second, which has measured the
        mean the motion makes. It helps the asymmetric damper and costs a test where the second test
        gains less without the first test's secant pair (the broadband half and full cars), and on targets
        with a static offset a mean drive must make it can cost tests: the gate cannot tell a mean the
        motion makes from a static offset in the same direction. Hence off by default.
    """

    name = "adaptive-frf"
    scale_recovers = True          # it learns from a rolled-back test (``on_rollback``), so its full step comes back

    def __init__(self, step: float = 1.0, epsilon: float = 1e-6, band_hz="model", taper_fraction: float = 0.1,
                 update: str = "lsq", smooth_hz: float = 0.5, edge_s: float = 0.1, depth: int = 5,
                 window_s: float | None = 4.0, blocked: bool | None = None, block_fft: int | None = None,
                 cg_iter: int = 10, on_rollback: str = "learn", relax_epsilon="auto",
                 pair_weight: str = "equal", mean_gate_db: float | None = None):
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
        if blocked not in (None, True, False):
            raise DfidConfigError(f"adaptive-frf: blocked must be True, False or None, got {blocked!r}",
                                  field="blocked")
        if block_fft is not None and (isinstance(block_fft, bool) or not isinstance(block_fft, (int, np.integer))
                                      or block_fft < 64):
            raise DfidConfigError(f"adaptive-frf: block_fft must be an integer >= 64 or None, got {block_fft!r}",
                                  field="block_fft")
        self.blocked, self.block_fft = blocked, None if block_fft is None else int(block_fft)
        if isinstance(cg_iter, bool) or not isinstance(cg_iter, (int, np.integer)) or cg_iter < 0:
            raise DfidConfigError(f"adaptive-frf: cg_iter must be an integer >= 0, got {cg_iter!r}", field="cg_iter")
        self.cg_iter = int(cg_iter)
        if on_rollback not in ("learn", "forget"):
            raise DfidConfigError(f"adaptive-frf: on_rollback must be 'learn' or 'forget', got {on_rollback!r}",
                                  field="on_rollback")
        self.on_rollback = on_rollback
        if relax_epsilon not in (True, False, "mmse", "auto"):
            raise DfidConfigError(f"adaptive-frf: relax_epsilon must be True, False, 'mmse' or 'auto', got "
                                  f"{relax_epsilon!r}", field="relax_epsilon")
        self.relax_option = relax_epsilon if relax_epsilon in ("mmse", "auto") else bool(relax_epsilon)
        self.relax_epsilon = self.relax_option
        if pair_weight not in ("equal", "power"):
            raise DfidConfigError(f"adaptive-frf: pair_weight must be 'equal' or 'power', got {pair_weight!r}",
                                  field="pair_weight")
        self.pair_weight = pair_weight
        if mean_gate_db is not None and (isinstance(mean_gate_db, bool) or not isinstance(mean_gate_db, (int, float))
                                         or not np.isfinite(mean_gate_db)):
            raise DfidConfigError(f"adaptive-frf: mean_gate_db must be a number [dB] or None, got {mean_gate_db!r}",
                                  field="mean_gate_db")
        self.mean_gate_db = None if mean_gate_db is None else float(mean_gate_db)

    def _setup(self, model, target):
        self.relax_epsilon = self.relax_option
        if self.relax_option == "auto":      # mmse where the identification found white noise would overdrive the rig
            auto = (getattr(model, "info", None) or {}).get("auto") or {}
            self.relax_epsilon = "mmse" if auto.get("excitation") == "test-level" else True
        k = target.shape[0]
        q = model.taps.shape[0]
        n_exact = sfft.next_fast_len(2 * k + 2 * q, real=True)
        n_block = block_grid(q, self.block_fft)                                 # even: lags -n/2 .. n/2-1
        if n_block < 2 * q:
            raise DfidConfigError(f"adaptive-frf: block_fft = {n_block} is shorter than twice the model's "
                                  f"{q} taps", field="block_fft")
        self.is_blocked = n_exact > 4 * n_block if self.blocked is None else self.blocked
        self.n_fft = n_block if self.is_blocked else n_exact
        self.h = np.fft.rfft(model.taps, n=self.n_fft, axis=0)                  # (F, P, M)
        f = np.fft.rfftfreq(self.n_fft, model.step_size)
        band = InverseFRF.model_band(model) if self.band_hz == "model" else self.band_hz
        self.weight = np.ones_like(f) if band is None else _inner_taper(f, band, self.taper_fraction)
        self.band_used_hz = band
        self.smooth_bins = max(1, int(round(self.smooth_hz * self.n_fft * model.step_size)))
        # below 2·smooth_hz the window narrows to half the frequency (constant relative bandwidth, at least
        # 3 bins): a 0.5 Hz window at 0.2 Hz averages a gain that varies ~100-fold over it (no static gain)
        width = np.minimum(self.smooth_bins, np.maximum(3, np.round(0.5 * np.arange(self.h.shape[0]))))
        half = width.astype(np.int64) // 2
        low = np.arange(int(np.count_nonzero(2 * half + 1 < self.smooth_bins)))     # a prefix: half grows with f
        self._narrow = (np.clip(low - half[low], 0, None), low + half[low] + 1)
        inside = np.nonzero(self.weight > 0)[0]                       # blocked secant sums: the band + smoothing
        self._secant_bins = int(inside[-1]) + 1 + 2 * self.smooth_bins if inside.size else 1
        n_edge = min(int(round(self.edge_s / model.step_size)), k // 4)
        fade = np.ones(k)
        if n_edge > 0:
            ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_edge) / n_edge)
            fade[:n_edge], fade[k - n_edge:] = ramp, ramp[::-1]
        self.fade = fade[:, None]
        n_win = 1 if self.window_s is None else max(1, int(round(2 * k * model.step_size / self.window_s)) - 1)
        windows = _hann_partition(k, n_win)                                     # Σ_w = 1 at every row
        self._win_start = np.array([i0 for i0, _ in windows], dtype=np.int64)
        self._win_len = np.array([phi.size for _, phi in windows], dtype=np.int64)
        self._win_offset = np.concatenate([[0], np.cumsum(self._win_len)]).astype(np.int64)
        self._win_phi = np.concatenate([phi for _, phi in windows])
        self._past_u = self._past_e = None                                      # ring buffers of past tests
        self._slots = []                                                        # their slots, oldest first
        self.target = target
        self.previous = None          # (U, Y) spectra of the last test; blocked: its (drive, error), float32
        self.updates = 0
        self.model_error2 = None      # δ(f)²: Ĥ's relative prediction error on the last drive change (exact form)
        self._reverse_next = False    # the next secant pair reverses one Ĥ has learned (after a rollback)
        self.h0 = self.h.copy()
        self.corrections = 0
        self.mean_gated = self._gated_outputs(model, target)
        self.mean_gated_outputs = [str(model.outputs[p]) for p in self.mean_gated]
        self.syu = np.zeros_like(self.h)                                        # Σ ΔY ΔUᴴ (F, P, M)
        self.suu = np.zeros((self.h.shape[0], self.h.shape[2], self.h.shape[2]), dtype=complex)   # Σ ΔU ΔUᴴ

    def _gated_outputs(self, model, target) -> list:
        """The outputs whose mean the first step leaves to the tests (``mean_gate_db``)."""
        info = model.info or {}
        db, mean = info.get("unexplained_mean_db"), info.get("unexplained_mean")
        if self.mean_gate_db is None or db is None or mean is None:
            return []
        offset = target.mean(axis=0) - np.asarray(model.operating_point, dtype=np.float64)
        return [p for p in range(target.shape[1])
                if db[p] > self.mean_gate_db and offset[p] != 0 and np.sign(mean[p]) == np.sign(offset[p])]

    def reset_memory(self):
        self.previous = None
        self._slots = []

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
        """Moving average over frequency: ``smooth_bins`` wide, narrowing to half the frequency below
        2·smooth_hz (at least 3 bins; see the ``smooth_hz`` parameter)."""
        if self.smooth_bins <= 1:
            return a
        if np.iscomplexobj(a):
            return self._smooth(a.real) + 1j * self._smooth(a.imag)
        out = uniform_filter1d(a, self.smooth_bins, axis=0)
        lo, hi = self._narrow
        if lo.size:                                     # the low bins: a window of constant relative width
            c = np.zeros((hi[-1] + 1,) + a.shape[1:])
            np.cumsum(a[:hi[-1]], axis=0, out=c[1:])
            out[:lo.size] = (c[hi] - c[lo]) / (hi - lo).reshape((-1,) + (1,) * (a.ndim - 1))
        return out

    def _pair_scale(self, power):
        """The factor a pair's sums are multiplied by (``pair_weight``): 1 / (its mean drive-change power
        in the band), from ``power`` (F',) = Σ_m |ΔU_m(f)|² over the first F' bins; 1 for "power" or an
        empty pair."""
        if self.pair_weight == "power":
            return 1.0
        inside = self.weight[:power.shape[0]] > 0
        mean = float(np.mean(power[inside])) if inside.any() else 0.0
        return 1.0 / mean if mean > 0 else 1.0

    def _least_squares(self, du, dy):
        """Ĥ = (Σ w ΔY ΔUᴴ + λ Ĥ₀)(Σ w ΔU ΔUᴴ + λ I)⁻¹ over every pair so far, smoothed over
        frequency (w: ``pair_weight``)."""
        w = self._pair_scale(np.sum(np.abs(du) ** 2, axis=1))
        self.syu += w * self._smooth(dy[:, :, None] * np.conj(du)[:, None, :])
        self.suu += w * self._smooth(du[:, :, None] * np.conj(du)[:, None, :])
        self._solve_lsq()

    def _inverse_step(self, e_f):
        """(ĤᴴĤ + ε σ² I)⁻¹ Ĥᴴ E: the regularized inverse of the current Ĥ applied to the error's spectrum."""
        if self.h.shape[1:] == (1, 1):
            return tikhonov_inverse(self.h, self.epsilon)[:, :, 0] * e_f
        return np.einsum("fmp,fp->fm", tikhonov_inverse(self.h, self.epsilon, block=4096), e_f)

    def _sigma2(self) -> float:
        """σ²: max |Ĥ|², or the largest singular value squared for several channels."""
        if self.h.shape[1:] == (1, 1):
            return float(np.max(np.abs(self.h[:, 0, 0]) ** 2))
        return largest_singular_value(self.h, 4096) ** 2

    def _relaxed_inverse_step(self, e_f, lam):
        """(ĤᴴĤ + λ(f) I)⁻¹ Ĥᴴ E with the relaxed, per-frequency λ (F,)."""
        hh = np.conj(np.swapaxes(self.h, 1, 2))
        eye = np.eye(self.h.shape[2])[None]
        return np.linalg.solve(hh @ self.h + lam[:, None, None] * eye, hh @ e_f[:, :, None])[:, :, 0]

    def _step_for(self, error):
        """β Δu: the regularized inverse step on the current Ĥ, in band, faded at the ends, refined over the
        record by ``cg_iter`` preconditioned conjugate-gradient iterations."""
        k = error.shape[0]
        if self.cg_iter == 0:
            e_f = np.fft.rfft(error, n=self.n_fft, axis=0)
            lam = self._regularization(self._sigma2())                          # scalar, or (F,) once relaxed
            du_f = (self._relaxed_inverse_step(e_f, lam) if np.ndim(lam) else self._inverse_step(e_f)) \
                * self.weight[:, None]
            return self.step * np.fft.irfft(du_f, n=self.n_fft, axis=0)[:k] * self.fade
        return self.step * self._confine(self._record_lsq(error))

    def _fft(self, x):
        return sfft.rfft(x, n=self.n_fft, axis=0, workers=-1)

    def _ifft(self, x, k):
        return sfft.irfft(x, n=self.n_fft, axis=0, workers=-1)[:k]

    def _confine(self, x, adjoint=False):
        """B x: ``x`` (K, M) filtered by the band weight (zero phase) and faded at the record's ends; or Bᵀ x
        (faded, then filtered: the filter is symmetric on the record, the fade diagonal, but they do not commute)."""
        k = x.shape[0]
        if adjoint:
            x = x * self.fade
        out = self._ifft(self._fft(x) * self.weight[:, None], k)
        return out if adjoint else out * self.fade

    def _through_model(self, du, adjoint=False):
        """Ĥ du on the record (K, M) → (K, P), or the adjoint Ĥᴴ applied to (K, P) → (K, M), truncated to K rows."""
        spec = self._fft(du)[:, :, None]
        out = (np.conj(np.swapaxes(self.h, 1, 2)) @ spec) if adjoint else (self.h @ spec)
        return self._ifft(out[:, :, 0], du.shape[0])

    def _record_lsq(self, error):
        """The drive change x (before B) from ``cg_iter`` preconditioned conjugate-gradient iterations on
        (Aᵀ A + λ) x = Aᵀ e, A = Ĥ B on the record, started from the frequency-domain inverse;
        λ = ε σ², the frequency-domain inverse's regularization (σ² = max|Ĥ|², or the largest singular
        value squared for several channels), or once relaxed (``relax_epsilon``) λ(f) per frequency,
        a zero-phase filter on the record.

        The preconditioner is the normal operator's circulant approximation, per frequency
        (W² ĤᴴĤ + λ I)⁻¹ (band weight W, λ per frequency when relaxed; the fades and the record's ends
        left out): with W = 1 it is the frequency-domain inverse, so only what the record's ends change
        is left to iterate on
        (circulant preconditioning of Toeplitz least squares, Strang 1986, T. Chan 1988), so a few
        preconditioned iterations do the work of many plain CG iterations, in fewer FFT round trips."""
        k = error.shape[0]
        lam = self._regularization(self._sigma2())                              # scalar, or (F,) once relaxed
        per_bin = np.ndim(lam) > 0
        lam_b = lam[:, None, None] if per_bin else lam
        hh = np.conj(np.swapaxes(self.h, 1, 2))                                 # (F, M, P)
        gram = hh @ self.h                                                      # (F, M, M)
        eye = np.eye(self.h.shape[2])[None]
        start = np.linalg.solve(gram + lam_b * eye, hh @ self._fft(error)[:, :, None])[:, :, 0]
        x = self._ifft(start, k)                                                # the frequency-domain inverse
        circulant_inv = np.linalg.inv(self.weight[:, None, None] ** 2 * gram + lam_b * eye)
        del gram, hh, start

        def precondition(v):
            return self._ifft((circulant_inv @ self._fft(v)[:, :, None])[:, :, 0], k)

        def normal(v):
            if not per_bin:
                return self._confine(self._through_model(self._through_model(self._confine(v)), adjoint=True),
                                     adjoint=True) + lam * v
            # λ(f) as a zero-phase filter on the record, summed with Bᵀ's band filter before one inverse FFT
            v_f = self._fft(v)
            z = self._through_model(self._through_model(self._ifft(v_f * self.weight[:, None], k) * self.fade),
                                    adjoint=True)
            return self._ifft(self._fft(z * self.fade) * self.weight[:, None] + lam[:, None] * v_f, k)

        r = self._confine(self._through_model(error, adjoint=True), adjoint=True) - normal(x)
        z = precondition(r)
        p = z.copy()
        rz = float(np.vdot(r, z))
        for _ in range(self.cg_iter):
            if rz <= 0:
                break
            q = normal(p)
            alpha = rz / float(np.vdot(p, q))
            x = x + alpha * p
            r = r - alpha * q
            z = precondition(r)
            rz, rz_old = float(np.vdot(r, z)), rz
            p = z + (rz / rz_old) * p
        return x

    def _anderson(self, drive, error):
        """(u*, e*): the drive and error extrapolated from the recent tests, γ fitted per window.

        The past tests live in ring buffers (depth, K, ·) — float32 in the blocked form — and the
        per-window normal equations and the extrapolation are compiled loops over them (no
        temporary of the record's size per past test)."""
        order = np.asarray(self._slots, dtype=np.int64)                         # oldest first
        if order.size:
            windows = (self._win_start, self._win_len, self._win_phi, self._win_offset)
            n_w = self._win_start.size
            a, b = np.zeros((n_w, order.size, order.size)), np.zeros((n_w, order.size))
            run_all([partial(_anderson_normal, error, self._past_e, order, *windows, w0, w1, a, b)
                     for w0, w1 in split(n_w, n_threads())])                     # the windows in chunks
            reg = (1e-6 * np.trace(a, axis1=1, axis2=2) + 1e-300)[:, None, None] * np.eye(order.size)[None]
            gamma = np.linalg.solve(a + reg, b[:, :, None])[:, :, 0]             # (W, m)
            u_star, e_star = np.empty_like(drive), np.empty_like(error)
            run_all([partial(_anderson_extrapolate, x, past, order, gamma, *windows, out)   # u* and e* at once
                     for x, past, out in ((drive, self._past_u, u_star), (error, self._past_e, e_star))])
        else:
            u_star, e_star = drive, error
        self._remember(drive, error)
        return u_star, e_star

    def _remember(self, drive, error):
        """Store a test in the ring buffers of the Anderson step (the oldest of ``depth`` goes)."""
        if self._past_u is None:
            dtype = np.float32 if self.is_blocked else np.float64
            self._past_u = np.empty((self.depth,) + drive.shape, dtype=dtype)
            self._past_e = np.empty((self.depth,) + error.shape, dtype=dtype)
        slot = len(self._slots) if len(self._slots) < self.depth else self._slots.pop(0)
        self._past_u[slot] = drive
        self._past_e[slot] = error
        self._slots.append(slot)
        if self.is_blocked:          # the blocked secant's "last test": views of the stored (float32) copy
            self.previous = (self._past_u[slot], self._past_e[slot])

    def rejected(self, drive, error):
        """A test the loop rolled back is still a measurement of the plant: with ``on_rollback="learn"``
        (default) its secant pair enters Ĥ and the test joins the Anderson step's past tests (the
        next correction starts from the best drive, so the pair (rolled-back test → best) enters too);
        ``"forget"``: the memory is reset, as other laws do."""
        if self.on_rollback == "forget":
            self.reset_memory()
            return
        if self.is_blocked:
            self._blocked_learn(drive, error)
        else:
            self._learn(drive, error)
            self._reverse_next = True     # the next pair (rolled-back test -> best) is this one reversed
        if self.depth:
            self._remember(drive, error)

    def _learn(self, drive, error):
        """The secant update of Ĥ from the last test to this one (exact form)."""
        response = self.target - error
        u_f = np.fft.rfft(drive, n=self.n_fft, axis=0)
        y_f = np.fft.rfft(response, n=self.n_fft, axis=0)
        if self.previous is not None:
            du, dy = u_f - self.previous[0], y_f - self.previous[1]
            if self.relax_epsilon and not self._reverse_next:   # a pair Ĥ has learned says nothing of its error
                self._measure_model_error(du, dy)
            if self.update != "none":
                (self._secant if self.update == "broyden" else self._least_squares)(du, dy)
        self.previous = (u_f, y_f)
        self._reverse_next = False

    def _measure_model_error(self, du, dy):
        """δ(f)² = S|ΔY − Ĥ ΔU|² / S|Ĥ ΔU|² (S: the secant's frequency smoothing, sums over the outputs): how
        far the current Ĥ (before it learns from this pair) mispredicted the response to the last drive change."""
        predicted = (self.h @ du[:, :, None])[:, :, 0]
        miss = self._smooth(np.sum(np.abs(dy - predicted) ** 2, axis=1))
        said = self._smooth(np.sum(np.abs(predicted) ** 2, axis=1))
        with np.errstate(divide="ignore", invalid="ignore"):
            self.model_error2 = np.where(said > 0, miss / said, np.inf)

    def _regularization(self, sig2: float):
        """λ: ε σ², or per frequency once a test has measured δ (``relax_epsilon``) |Ĥ|² δ² clipped to
        [:data:`MMSE_FLOOR` σ², σ²] (``"mmse"``) or min(ε σ², |Ĥ|² δ²) (True); |Ĥ|² is the mean squared
        singular value, ‖Ĥ‖²_F / min(M, P)."""
        lam = self.epsilon * sig2
        if not self.relax_epsilon or self.model_error2 is None:
            return lam
        gain2 = np.sum(np.abs(self.h) ** 2, axis=(1, 2)) / min(self.h.shape[1:])
        if self.relax_epsilon == "mmse":        # the minimum-mean-square λ, either way of ε σ²
            return np.clip(gain2 * self.model_error2, MMSE_FLOOR * sig2, sig2)
        return np.minimum(lam, gain2 * self.model_error2)

    def correction(self, drive, error):
        self.corrections += 1
        if self.corrections == 1 and self.mean_gated:
            # the first step without the error's mean on the gated outputs, and nothing of this test (the zero
            # drive) remembered: the next test measures the mean the motion makes, and the law starts from it
            error = error.copy()
            error[:, self.mean_gated] -= error[:, self.mean_gated].mean(axis=0)
            return self._blocked_step(error) if self.is_blocked else self._step_for(error)
        if self.is_blocked:
            return self._blocked_correction(drive, error)
        self._learn(drive, error)
        if self.depth == 0:
            return self._step_for(error)
        u_star, e_star = self._anderson(drive, error)
        return u_star - drive + self._step_for(e_star)

    # ----------------------------------------------------------------------- blocked form (long records)

    def _blocked_correction(self, drive, error):
        self._blocked_learn(drive, error)
        if self.depth == 0:
            return self._blocked_step(error)
        u_star, e_star = self._anderson(drive, error)                          # sets previous: this test
        if u_star is drive:                                                     # no past test yet
            return self._blocked_step(error)
        u_star -= drive                                                         # in place: rig-sized arrays
        u_star += self._blocked_step(e_star)
        return u_star

    def _blocked_learn(self, drive, error):
        """The secant update of Ĥ from the last test to this one (blocked form: Welch sums on the grid)."""
        if self.update != "none" and self.previous is not None:
            du = np.subtract(drive, self.previous[0], dtype=np.float32)         # float32 like the stored tests
            dy = np.subtract(self.previous[1], error, dtype=np.float32)         # Δy = Δ(target − e) = −Δe
            syu, suu = welch_sums(du, dy, self.n_fft, bins=self._secant_bins)  # Ĥ = Ĥ₀ where the band weight is 0
            del du, dy
            w = self._pair_scale(np.real(np.trace(suu[:self._secant_bins], axis1=1, axis2=2)))
            syu, suu = self._smooth(syu * w), self._smooth(suu * w)
            if self.update == "lsq":
                self.syu += syu
                self.suu += suu
                self._solve_lsq()
            else:                                                               # Broyden from the last pair
                num = syu - self.h @ suu
                den = np.real(np.trace(suu, axis1=1, axis2=2))
                delta = 1e-6 * den.max() if den.max() > 0 else 1.0
                self.h = self.h + self.weight[:, None, None] * num / (den + delta)[:, None, None]
                self.updates += 1
        if self.depth == 0:
            self.previous = (drive.astype(np.float32), error.astype(np.float32))

    def _solve_lsq(self):
        power = np.real(np.trace(self.suu, axis1=1, axis2=2))
        lam = (1e-3 * power.max() if power.max() > 0 else 1.0)
        eye = np.eye(self.h.shape[2])[None]
        rhs = self.syu + lam * self.h0
        fit = np.swapaxes(np.linalg.solve(np.swapaxes(self.suu + lam * eye, 1, 2).conj(),
                                          np.swapaxes(rhs, 1, 2).conj()), 1, 2).conj()
        w = self.weight[:, None, None]
        self.h = w * fit + (1 - w) * self.h0
        self.updates += 1

    def _inverse_bank(self):
        """G = W (ĤᴴĤ + ε σ²I)⁻¹ Ĥᴴ on the block grid, (F, M, P)."""
        bank = tikhonov_inverse(self.h, self.epsilon, block=4096)
        bank *= self.weight[:, None, None]
        return bank

    def _blocked_step(self, error):
        """β L(e) as a two-sided FIR of ``n_fft`` taps (lags −n/2 … n/2 − 1), applied by overlap-add."""
        du = overlap_add(self._inverse_bank(), error, self.n_fft)
        du *= self.step * self.fade
        return du

    def describe(self):
        return {**super().describe(), "epsilon": self.epsilon,
                "band_used_hz": None if self.band_used_hz is None else [float(b) for b in self.band_used_hz],
                "update": self.update, "smooth_hz": self.smooth_hz, "edge_s": self.edge_s, "depth": self.depth,
                "window_s": self.window_s, "form": "blocked" if getattr(self, "is_blocked", False) else "exact",
                "fft_points": int(getattr(self, "n_fft", 0)), "cg_iter": self.cg_iter,
                "on_rollback": self.on_rollback, "relax_epsilon": self.relax_epsilon,
                "relax_option": self.relax_option,
                "pair_weight": self.pair_weight, "mean_gate_db": self.mean_gate_db,
                "first_step_mean_left_on": list(getattr(self, "mean_gated_outputs", [])),
                "secant_updates": int(getattr(self, "updates", 0))}


@numba.njit(cache=True, nogil=True)
def _anderson_normal(err, past_e, order, start, length, phi, offset, w0, w1, a, b):
    """Windows w0 … w1 − 1 of (a, b), zero on entry: A_ij = Σ_k φ_w(k) Σ_p Δe_i Δe_j and
    b_i = Σ_k φ_w(k) Σ_p Δe_i e, Δe_i = e − e_(order[i]) (threads: chunks of the windows)."""
    m, p_n = order.size, err.shape[1]
    de = np.empty(m)
    for w in range(w0, w1):
        for r in range(length[w]):
            k = start[w] + r
            ph = phi[offset[w] + r]
            for p in range(p_n):
                e = err[k, p]
                for i in range(m):
                    de[i] = e - past_e[order[i], k, p]
                for i in range(m):
                    b[w, i] += ph * de[i] * e
                    for j in range(i + 1):
                        a[w, i, j] += ph * de[i] * de[j]
        for i in range(m):
            for j in range(i):
                a[w, j, i] = a[w, i, j]


@numba.njit(cache=True, nogil=True)
def _anderson_extrapolate(x, past, order, gamma, start, length, phi, offset, out):
    """out = x − Σ_w φ_w Σ_i γ_wi (x − x_i) (Σ_w φ_w = 1 at every row): u* from the drives, e* from the
    errors (threads: one array each); the even windows, then the odd ones (windows overlap only their
    neighbours). Compiled loops without numba's parallel ones, which run Python code
    (``_numba_unpickle``) at every call, where Ctrl-C has to wait (see ``cli._sigint``)."""
    for k in range(x.shape[0]):
        for c in range(x.shape[1]):
            out[k, c] = x[k, c]
    m = order.size
    n_half = (start.size + 1) // 2
    for parity in range(2):
        for h in range(n_half):
            w = 2 * h + parity
            if w >= start.size:
                continue
            for r in range(length[w]):
                k = start[w] + r
                ph = phi[offset[w] + r]
                for c in range(x.shape[1]):
                    acc = 0.0
                    for i in range(m):
                        acc += gamma[w, i] * (x[k, c] - past[order[i], k, c])
                    out[k, c] -= ph * acc
