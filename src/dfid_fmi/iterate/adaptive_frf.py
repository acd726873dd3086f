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

The law composes its three parts: the FRF model and its secant update (:class:`~.secant_frf.SecantFRF`),
the Anderson step across tests (:class:`~.anderson.AndersonAccelerator`) and the step solved over the
record (:class:`~.cg_step.CGStep`); the law itself chooses the grid, the regularization and the fades.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as sfft

from ..errors import DfidConfigError
from ..identify.excitation import check_band
from ._blocks import block_grid, overlap_add
from .anderson import AndersonAccelerator
from .base import UpdateLaw, check_step
from .cg_step import CGStep
from .inverse_frf import InverseFRF, tikhonov_inverse
from .secant_frf import SecantFRF

__all__ = ["AdaptiveInverseFRF"]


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
        white noise would have driven the rig at the test's level or beyond
        (``model.info["auto"]["excitation"] == "test-level"``: saturations may be in play at the test's level,
        so the linear model's error may be large), else True. False: λ = ε σ² at every frequency. The blocked form keeps λ = ε σ². After a rollback, the pair back to the best drive (the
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
        self.frf = SecantFRF(self.update, self.smooth_hz, self.taper_fraction, self.pair_weight)
        self.anderson = AndersonAccelerator(self.depth, self.window_s)
        self.cg = CGStep(self.cg_iter)

    def _setup(self, model, target):
        self.relax_epsilon = self.relax_option
        if self.relax_option == "auto":      # mmse where the identification chose the test-level excitation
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
        band = InverseFRF.model_band(model) if self.band_hz == "model" else self.band_hz
        self.band_used_hz = band
        self.frf.setup(model, target, self.n_fft, band)
        n_edge = min(int(round(self.edge_s / model.step_size)), k // 4)
        fade = np.ones(k)
        if n_edge > 0:
            ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_edge) / n_edge)
            fade[:n_edge], fade[k - n_edge:] = ramp, ramp[::-1]
        self.fade = fade[:, None]
        self.anderson.setup(k, model.step_size, np.float32 if self.is_blocked else np.float64)
        self.cg.setup(self.frf, self.fade)
        self.target = target
        self.corrections = 0
        self.mean_gated = self._gated_outputs(model, target)
        self.mean_gated_outputs = [str(model.outputs[p]) for p in self.mean_gated]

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
        self.frf.previous = None
        self.anderson.forget()

    # ----------------------------------------------------------------------- the inverse of the model

    def _regularization(self, sig2: float):
        """λ: ε σ², or per frequency once a test has measured δ (``relax_epsilon``) |Ĥ|² δ² clipped to
        [:data:`MMSE_FLOOR` σ², σ²] (``"mmse"``) or min(ε σ², |Ĥ|² δ²) (True); |Ĥ|² is the mean squared
        singular value, ‖Ĥ‖²_F / min(M, P)."""
        lam = self.epsilon * sig2
        if not self.relax_epsilon or self.frf.model_error2 is None:
            return lam
        h = self.frf.h
        gain2 = np.sum(np.abs(h) ** 2, axis=(1, 2)) / min(h.shape[1:])
        if self.relax_epsilon == "mmse":        # the minimum-mean-square λ, either way of ε σ²
            return np.clip(gain2 * self.frf.model_error2, MMSE_FLOOR * sig2, sig2)
        return np.minimum(lam, gain2 * self.frf.model_error2)

    def _inverse_step(self, e_f):
        """(ĤᴴĤ + ε σ² I)⁻¹ Ĥᴴ E: the regularized inverse of the current Ĥ applied to the error's spectrum."""
        h = self.frf.h
        if h.shape[1:] == (1, 1):
            return tikhonov_inverse(h, self.epsilon)[:, :, 0] * e_f
        return np.einsum("fmp,fp->fm", tikhonov_inverse(h, self.epsilon, block=4096), e_f)

    def _relaxed_inverse_step(self, e_f, lam):
        """(ĤᴴĤ + λ(f) I)⁻¹ Ĥᴴ E with the relaxed, per-frequency λ (F,)."""
        h = self.frf.h
        hh = np.conj(np.swapaxes(h, 1, 2))
        eye = np.eye(h.shape[2])[None]
        return np.linalg.solve(hh @ h + lam[:, None, None] * eye, hh @ e_f[:, :, None])[:, :, 0]

    def _step_for(self, error):
        """β Δu: the regularized inverse step on the current Ĥ, in band, faded at the ends, refined over the
        record by ``cg_iter`` preconditioned conjugate-gradient iterations (:class:`~.cg_step.CGStep`)."""
        k = error.shape[0]
        if self.cg_iter == 0:
            e_f = np.fft.rfft(error, n=self.n_fft, axis=0)
            lam = self._regularization(self.frf.sigma2())                      # scalar, or (F,) once relaxed
            du_f = (self._relaxed_inverse_step(e_f, lam) if np.ndim(lam) else self._inverse_step(e_f)) \
                * self.frf.weight[:, None]
            return self.step * np.fft.irfft(du_f, n=self.n_fft, axis=0)[:k] * self.fade
        return self.step * self.cg.confine(self.cg.solve(error, self._regularization(self.frf.sigma2())))

    # ----------------------------------------------------------------------- tests: learning and the step

    def _learn(self, drive, error):
        """The FRF's secant update from the last test to this one (the blocked form keeps this test as the
        last one itself only without an Anderson step, whose buffers keep it otherwise)."""
        if self.is_blocked:
            self.frf.learn_blocked(drive, error, keep=self.depth == 0)
        else:
            self.frf.learn(drive, error, measure=bool(self.relax_epsilon))

    def _anderson(self, drive, error):
        """(u*, e*): the drive and error extrapolated from the recent tests (:class:`~.anderson.AndersonAccelerator`);
        this test is kept for the next ones."""
        u_star, e_star = self.anderson.extrapolate(drive, error)
        self._remember(drive, error)
        return u_star, e_star

    def _remember(self, drive, error):
        """Keep a test in the Anderson step's buffers; in the blocked form the stored (float32) copy is also the
        FRF's last test."""
        kept = self.anderson.remember(drive, error)
        if self.is_blocked:
            self.frf.previous = kept

    def rejected(self, drive, error):
        """A test the loop rolled back is still a measurement of the plant: with ``on_rollback="learn"``
        (default) its secant pair enters Ĥ and the test joins the Anderson step's past tests (the
        next correction starts from the best drive, so the pair (rolled-back test → best) enters too);
        ``"forget"``: the memory is reset, as other laws do."""
        if self.on_rollback == "forget":
            self.reset_memory()
            return
        self._learn(drive, error)
        if not self.is_blocked:
            self.frf.reverse_next = True      # the next pair (rolled-back test -> best) is this one reversed
        if self.depth:
            self._remember(drive, error)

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
        self._learn(drive, error)
        if self.depth == 0:
            return self._blocked_step(error)
        u_star, e_star = self._anderson(drive, error)                          # sets previous: this test
        if u_star is drive:                                                     # no past test yet
            return self._blocked_step(error)
        u_star -= drive                                                         # in place: rig-sized arrays
        u_star += self._blocked_step(e_star)
        return u_star

    def _inverse_bank(self):
        """G = W (ĤᴴĤ + ε σ²I)⁻¹ Ĥᴴ on the block grid, (F, M, P)."""
        bank = tikhonov_inverse(self.frf.h, self.epsilon, block=4096)
        bank *= self.frf.weight[:, None, None]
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
                "secant_updates": int(getattr(self.frf, "updates", 0))}
