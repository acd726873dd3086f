"""Identification settings derived from the rig and the target (no plant-specific numbers).

:func:`model_for_target` is the entry point; the white (or drive-shaped) identification is here, the one at
the test's level in :mod:`.test_level`, and what both share (the probe, the memory, the level) in
:mod:`.auto_base`, whose public names this module re-exports.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from ..errors import DivergenceError, DfidConfigError, ExcitationError, StepError
from .auto_base import (BUDGET_PER_INPUT_S, LEVEL_RANGE, PROBE_SHARE, _capped, _excitation_rms, _long, _memory,
                        _memory_info, _probe_pulse, _rational_instead, _Replay, _say_quality, _siso, _welch_segment,
                        check_excitation_level, identification_budget_s, input_scale, target_band_hz)
from .identify import _noise_maker, _rms_per_input, identify
from .test_level import LEVEL_GATE, LEVEL_MATCH, PILOT_LEVEL, SECOND_PILOT, _choose_excitation, _test_level_model

__all__ = ["target_band_hz", "model_for_target", "check_excitation_level", "input_scale", "LEVEL_RANGE", "EXCITATIONS",
           "identification_budget_s", "BUDGET_PER_INPUT_S", "LEVEL_TOLERANCE", "LEVEL_MATCH", "LEVEL_GATE",
           "PILOT_LEVEL", "SECOND_PILOT", "COHERENCE_GATE", "PROBE_SHARE"]



#: excitation kinds of :func:`model_for_target` (the first is the default)
EXCITATIONS = ("auto", "white", "test-level")


def model_for_target(rig, target, *, method: str = "ls", duration_s: float | None = None, seed: int = 0,
                     n_taps: int | None = None, progress: bool = True, max_retries: int = 6,
                     budget_s: float | None = None, limits=None, excitation: str = "auto"):
    """Identify a linear model whose excitation is chosen from the target.

    ``excitation="test-level"``: the model is identified at the test's level and spectrum,
    where the tests will run (:func:`_test_level_model`): a short low-level white pilot gives a first H1,
    its inverse applied to the target's spectrum gives the spectrum and level of the drive the target needs,
    and the excitation is noise with that spectrum (independent channels), never beyond ``limits`` (and the
    input ranges the rig declares). ``excitation="white"``: band-limited white noise at the level
    that makes the response's RMS the target's, as described below; it refuses, unplayed, an excitation beyond
    the limits and retries it at half the level. ``excitation="auto"`` (the default): white only where the white
    level drives every input well below the drive the target needs (under :data:`LEVEL_GATE` times it, both
    estimated through the probe's linearization, before anything but the probe is played), a gentle broadband
    look below the test's regime. At or above the test's drive level, white noise matched to the response's RMS
    spends its drive where the target needs little (a road simulator whose accelerations need small
    low-frequency strokes), meeting saturations and stops at other frequencies and amplitudes than the test will;
    the test-level excitation is used instead, said.

    * band: :func:`target_band_hz` of the target;
    * FIR length: from a numeric pulse response, where it has decayed to 1e-4 of its peak (up to
      a quarter of the excitation's samples over the number of inputs, so the least-squares fit
      has four samples per unknown; a cap is said, never silent);
    * level: the RMS that makes the (linearized) rig's response RMS equal the target's dynamic
      RMS; then checked on the rig by a pilot, the fresh validation excitation played first: a level
      whose response RMS is off by more than :data:`LEVEL_TOLERANCE` (the linearization at rest misjudges
      the gain at the target's level: a friction that sticks for small pulses) is scaled by the ratio, and
      said (the validation is then played again at the new level, the excitation shortened to stay within
      the budget); else the pilot is the validation record, at no extra rig time; the excitation (white or
      shaped) and its validation lowered by halves if the rig fails on them, up to ``max_retries`` plays;
    * spectrum: white in the band, unless (one input, one output) the pilot's coherence weighted by the
      target's spectrum, divided by the same estimate on the linearization's response to the pilot (the
      Welch segments of a short pilot are shorter than a slow plant's memory, which biases it low), is
      below :data:`COHERENCE_GATE`: the output is then mostly not linear in white
      noise at this level (a damper that rectifies high-frequency motion into a slow drift), and the
      excitation and its validation are noise with the spectrum of the drive the target needs, estimated
      through the pilot's H1 (said; the pilot's record is kept as ``model.pilot_data``, the excitation
      shortened to stay within the budget);
    * rig time: probe, excitation and a fresh validation excitation (a quarter of the
      excitation's length) within ``budget_s`` seconds, unless ``duration_s`` fixes the
      excitation's length. A rig that stays at rest under a zero drive is not played at rest again.

    Returns
    -------
    LinearModel
        ``info["auto"]`` records the derived band, level and taps.
    """
    if excitation not in EXCITATIONS:
        raise DfidConfigError(f"excitation must be one of {list(EXCITATIONS)}, got {excitation!r}", field="excitation")
    budget_s = identification_budget_s(len(rig.inputs), budget_s)
    target = np.asarray(target, dtype=np.float64)
    target = target[:, None] if target.ndim == 1 else target
    from ..iterate.limits import DriveLimits

    limits = DriveLimits.with_declared(limits, rig)
    pulse, pilot, spent = None, None, 0.0
    if excitation == "auto":
        excitation, pulse, pilot, spent = _choose_excitation(rig, target, limits, seed, progress, budget_s)
    if excitation == "test-level":
        return _test_level_model(rig, target, method=method, duration_s=duration_s, seed=seed, n_taps=n_taps,
                                 progress=progress, max_retries=max_retries, budget_s=budget_s, limits=limits,
                                 pulse=pulse, pilot=pilot, spent_s=spent or None)
    if limits is not None:
        rig = _Guarded(rig, limits)
    p = _white_plan(rig, target, pulse, spent, limits=limits, n_taps=n_taps, duration_s=duration_s, seed=seed,
                    progress=progress, budget_s=budget_s)
    _level_pilot(p, seed)
    if progress and p.shaped is None:
        print(f"identify: band {p.band[0]:g}-{p.band[1]:.3g} Hz from the target, {p.q} taps, excitation rms "
              f"{p.rms_text} for a response rms of {p.want:.4g}", file=sys.stderr, flush=True)
    return _fit_white(p, method, seed, progress, max_retries, gate_pilot=pilot)


@dataclass
class _WhitePlan:
    """What the white (or drive-shaped) identification has settled so far (the stages below fill it in)."""

    rig: object
    target: np.ndarray
    h: float
    m_n: int
    n_taps: int | None
    budget_s: float
    duration_s: float | None
    band: tuple
    pulse: object
    q: int
    memory: object
    cut: bool
    q_memory: int = 0
    probe_s: float = 0.0
    rms: object = None
    want: float = 0.0
    rms_text: str = ""
    rest: object = None
    pilot: object = None
    response: object = None
    play_rig: object = None
    pilot_ratio: float | None = None
    coh: float | None = None
    shaped: tuple | None = None
    given: bool = False              # the excitation's length is given (``duration_s``): not planned

    @property
    def siso(self) -> bool:
        return _siso(self.rig)

    def cap(self, seconds):          # least squares: unknowns per output (M·q) at most a quarter of the samples
        return max(64, int(seconds / self.h) // (4 * self.m_n))

    def plan(self, spent_s):         # excitation length for the rig time left after ``spent_s``
        q_fit, seconds = self.q, None
        for _ in range(3):           # the FIR's tails are rig time too: shorter taps leave more excitation
            seconds = max(10.0, (self.budget_s - spent_s - 2 * q_fit * self.h) / 1.25)
            q_fit = min(self.q, self.cap(seconds))
        return seconds

    def replan(self, spent_s) -> None:
        """The excitation's length and the FIR for the rig time left after ``spent_s`` (unless it is given)."""
        if not self.given:
            self.duration_s = self.plan(spent_s)
            self.q = _capped(self.q, self.cap(self.duration_s), self.duration_s, self.h)


def _white_plan(rig, target, pulse, spent, *, limits, n_taps, duration_s, seed, progress, budget_s) -> _WhitePlan:
    """The band, the probe (unless the level check played it), the FIR length, the excitation's length and
    its white level, checked."""
    band = target_band_hz(target, rig.step_size)
    pulse = pulse or _probe_pulse(rig, target.shape[0], limits, budget_s)
    h = rig.step_size
    q, memory, cut = (n_taps, None, False) if n_taps else _memory(pulse, progress, h)
    p = _WhitePlan(rig, target, h, len(rig.inputs), n_taps, budget_s, duration_s, band, pulse, q, memory, cut)
    p.q_memory = q                   # the FIR the measured memory asks for (q: what the record supports of it)
    p.given = duration_s is not None
    probe_s = (1 + 2 * p.m_n) * pulse.n_taps * h                    # numeric_linearization: rest + ± per input
    p.probe_s = max(probe_s, spent)                                 # the level check's pilot, if any
    if not p.given:
        p.duration_s = p.plan(p.probe_s)
    cap = p.cap(p.duration_s)
    p.q = _capped(p.q, cap, p.duration_s, h, rational=_long(n_taps, p.q_memory, cap, cut, target, p.siso))
    p.rms, p.want, p.rms_text = _excitation_rms(rig, target, pulse, band, p.duration_s, seed)
    check_excitation_level(rig, p.rms, p.want)
    p.rest = pulse.operating_point if pulse.info.get("at_rest") else None
    return p


def _level_pilot(p: _WhitePlan, seed: int) -> None:
    """Play the level pilot, the fresh validation excitation first: kept as the validation record when the level
    stays (no rig time added); a level off by more than :data:`LEVEL_TOLERANCE` is scaled (the validation is then
    played again at the new level, the excitation shortened to stay within the budget); one input and one output:
    the coherence gate (:func:`_coherence_gate`)."""
    rig, h = p.rig, p.h
    p.pilot = _noise_maker(rig, _rms_per_input(p.rms, p.m_n), p.band, p.duration_s / 4, p.q, None)(seed + 1)
    p.play_rig = rig
    try:
        response = rig.play(p.pilot)
    except (StepError, DivergenceError, ExcitationError) as exc:
        print(f"identify: the rig failed on the level pilot ({exc}); keeping the level", file=sys.stderr, flush=True)
        return
    p.response = response
    on = p.pilot.shape[0] - p.q                                    # rows with the noise on (then a silent tail)
    at_rest = np.broadcast_to(p.rest, response.shape) if p.rest is not None else rig.play(np.zeros_like(p.pilot))
    spent = p.probe_s + p.pilot.shape[0] * h * (1 if p.rest is not None else 2)
    got = float(np.sqrt(np.mean((response[:on] - at_rest[:on]) ** 2)))
    # against the linearization's response to the pilot when the memory outlasts the record: a lightly
    # damped mode has not built up to its steady-state level in a short pilot, linear or not
    ref = (float(np.sqrt(np.mean(p.pulse.predict(p.pilot, deviation=True)[:on] ** 2)))
           if _long(p.n_taps, p.q_memory, p.q, p.cut, p.target, p.siso) else p.want)
    p.pilot_ratio = got / ref if ref > 0 else None
    if p.pilot_ratio is not None and np.isfinite(p.pilot_ratio) and p.pilot_ratio > 0 and \
            not 1.0 / LEVEL_TOLERANCE <= p.pilot_ratio <= LEVEL_TOLERANCE:
        scaled = p.rms / p.pilot_ratio
        text = ", ".join(f"{r:.4g} {n}" for r, n in zip(np.atleast_1d(scaled), rig.inputs))
        p.replan(spent)
        print(f"identify: the level pilot's response rms is {p.pilot_ratio:.2g} x the target's (the plant is not "
              f"linear about rest): excitation rms {p.rms_text} -> {text}, {p.duration_s:.3g} s of excitation",
              file=sys.stderr, flush=True)
        check_excitation_level(rig, scaled, p.want)
        p.rms, p.rms_text = scaled, text
    else:
        p.play_rig = _Replay(rig, p.pilot, response)
    if p.siso:
        _coherence_gate(p, on, at_rest, spent, seed)


def _coherence_gate(p: _WhitePlan, on: int, at_rest, spent: float, seed: int) -> None:
    """Below :data:`COHERENCE_GATE` (the pilot's coherence weighted by the target's spectrum, re the
    linearization's) the excitation and its validation are noise shaped like the drive the target needs (said)."""
    h = p.h
    dev_t = p.target[:, 0] - p.target[:, 0].mean()
    dev_y = p.response[:on, 0] - at_rest[:on, 0]
    p.coh, raw, lin = _pilot_coherence(p.pilot[:on, 0], dev_y, p.pulse.predict(p.pilot, deviation=True)[:on, 0],
                                       dev_t, h)
    if not p.coh < COHERENCE_GATE:
        return
    p.replan(spent)
    shape, d_rms = _drive_shape(p.pilot[:on, 0], dev_y, dev_t, h, p.band)
    p.shaped = tuple(_shaped(shape, d_rms, p.band, t_s, h, p.q, seed_) for t_s, seed_ in
                     ((p.duration_s, seed), (p.duration_s / 4, seed + 1)))
    p.rms = np.array([d_rms])
    print(f"identify: the white pilot's coherence, weighted by the target's spectrum, is {raw:.2f}, "
          f"{p.coh:.2f} of the linearization's {lin:.2f} (below {COHERENCE_GATE:g}: a linear model from "
          f"white noise would predict the rig to about {10 * np.log10(max(1 - p.coh, 1e-12)):.0f} dB): "
          f"identifying instead with {p.duration_s:.3g} s of "
          f"noise shaped like the drive the target needs (its estimate from the pilot: rms "
          f"{d_rms:.4g} {p.rig.inputs[0]})", file=sys.stderr, flush=True)


def _fit_white(p: _WhitePlan, method, seed: int, progress: bool, max_retries: int, gate_pilot):
    """The identification itself, at the settled level, lowered by halves while the rig fails (``max_retries``)."""
    rig, band, q, duration_s, rms = p.rig, p.band, p.q, p.duration_s, p.rms
    last, long_memory = None, _long(p.n_taps, p.q_memory, q, p.cut, p.target, p.siso)
    for attempt in range(max_retries):
        level = 0.5 ** attempt                                     # lowered by halves when the rig fails
        recorder = _Recorder(p.play_rig if p.shaped is None else rig)
        try:
            if p.shaped is None:
                model = identify(recorder, method, band_hz=band, rms=rms * level, duration_s=duration_s, seed=seed,
                                 n_taps=q, progress=progress, validate_s=duration_s / 4, rest=p.rest)
            else:
                model = identify(recorder, method, excitation=p.shaped[0] * level,
                                 fresh_excitation=p.shaped[1] * level, n_taps=q, progress=progress, rest=p.rest)
        except ExcitationError as exc:
            last = exc
            if progress:
                print("identify: the rig failed, retrying at half the level", file=sys.stderr, flush=True)
            continue
        model.info["auto"] = {"band_hz": list(band), "rms": np.atleast_1d(rms * level).tolist(), "n_taps": q,
                              "duration_s": duration_s, "budget_s": p.budget_s,
                              "target_response_rms": p.want, "retries": attempt, "pilot_ratio": p.pilot_ratio,
                              "pilot_coherence": p.coh,
                              "excitation": "band-limited white" if p.shaped is None else "drive-shaped",
                              "memory": _memory_info(p.q_memory, p.memory, p.cut, q, p.h)}
        if p.shaped is not None:
            model.pilot_data = (p.pilot, p.response)
        elif gate_pilot is not None and p.siso:
            model.pilot_data = gate_pilot
        if progress:
            _say_quality(model)
        if long_memory:
            model = _rational_instead(model, recorder.last_fresh(), p.pulse, p.target.shape[0], p.memory, progress)
        return model
    raise last



#: the level pilot's response RMS over the target's beyond which the level is scaled (a factor, either way)
LEVEL_TOLERANCE = 2.0
#: below this coherence of the white pilot (weighted by the target's spectrum) a single-channel rig is identified
#: with noise shaped like the drive the target needs (the coherence threshold of :func:`~.identify.identify`)
COHERENCE_GATE = 0.75


def _weighted_coherence(u, y, target_dev, h: float) -> float:
    """Coherence of (u, y), averaged over frequency with the target's power spectrum as the weight."""
    from scipy import signal

    nper = min(_welch_segment(u.size), np.size(target_dev))          # one grid for both: the weights match
    _, c = signal.coherence(u, y, fs=1.0 / h, nperseg=nper)
    _, pt = signal.welch(target_dev, fs=1.0 / h, nperseg=nper)
    return float(np.sum(pt * np.nan_to_num(c)) / max(np.sum(pt), 1e-300))


def _pilot_coherence(u, y, y_lin, target_dev, h: float):
    """The white pilot's coherence weighted by the target's spectrum, divided by the same estimate on the
    linearization's response ``y_lin`` to it (the estimate is biased low when the Welch segments are shorter than
    the plant's memory: the linearization's value measures that bias); returns (ratio, raw, linearization's)."""
    raw = _weighted_coherence(u, y, target_dev, h)
    lin = _weighted_coherence(u, y_lin, target_dev, h)
    return (raw / lin if lin > 0 else raw), raw, lin


def _drive_shape(u, y, target_dev, h: float, band):
    """The power spectrum of the drive the target needs: the target's (Welch, segments of up to 8192 samples)
    over the pilot's H1 gain squared (coarser: the pilot is short; regularized at 1e-3 of its peak), zero at DC
    and outside the band, smoothed over 0.5 Hz: ``(shape(f), its RMS)``."""
    from scipy import signal

    nper = _welch_segment(u.size)
    fc, puu = signal.welch(u, fs=1.0 / h, nperseg=nper)
    _, puy = signal.csd(u, y, fs=1.0 / h, nperseg=nper)
    inside = (fc >= band[0]) & (fc <= band[1]) & (puu > 1e-12 * puu.max())
    g2 = np.where(inside, np.abs(puy / np.where(inside, puu, 1.0)) ** 2, 0.0)
    f, ptt = signal.welch(target_dev, fs=1.0 / h, nperseg=int(min(8192, target_dev.size)))
    g2f = np.interp(f, fc, g2)
    pdd = np.where((f > 0) & (f >= band[0]) & (f <= band[1]), ptt / np.maximum(g2f, 1e-3 * g2.max()), 0.0)
    width = max(1, int(round(0.5 / f[1])))
    pdd = np.convolve(pdd, np.ones(width) / width, mode="same")
    pdd[f == 0] = 0.0
    d_rms = float(np.sqrt(np.sum(pdd) * (f[1] - f[0])))
    return (lambda x: np.sqrt(np.interp(x, f, pdd))), d_rms


def _shaped(shape, rms: float, band, duration_s: float, h: float, q: int, seed: int) -> np.ndarray:
    from .excitation import _n_samples, _shaped_noise, fade_and_scale

    x = _shaped_noise(_n_samples(duration_s, h), 1, 1.0 / h, band, seed, shape)
    return fade_and_scale(x, rms, h, fade_s=0.5, tail_s=q * h)


class _Recorder:
    """A rig proxy that keeps every (drive, response) it plays (the fresh validation record is the last one with
    a drive)."""

    def __init__(self, rig):
        self.rig, self.records = rig, []

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive, *args, **kwargs):
        y = self.rig.play(drive, *args, **kwargs)
        self.records.append((np.asarray(drive, dtype=np.float64), np.asarray(y, dtype=np.float64)))
        return y

    def last_fresh(self):
        """The last record with a non-zero drive as (drive, response)."""
        for u, y in reversed(self.records):
            if np.any(u):
                return u, y
        return None


class _Guarded:
    """A rig proxy that refuses (:class:`ExcitationError`) a drive beyond the drive limits instead of playing it."""

    def __init__(self, rig, limits):
        self.rig, self._limits = rig, limits

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive, *args, **kwargs):
        u = np.asarray(drive, dtype=np.float64)
        u = u[:, None] if u.ndim == 1 else u
        if not np.array_equal(self._limits.project(u, self.rig.inputs, self.rig.step_size), u):
            raise ExcitationError(f"the white excitation (rms {np.sqrt(np.mean(u ** 2, axis=0)).round(4).tolist()} "
                                  f"for inputs {list(self.rig.inputs)}) goes beyond the drive limits "
                                  f"{self._limits.describe()}: not played")
        return self.rig.play(drive, *args, **kwargs)
