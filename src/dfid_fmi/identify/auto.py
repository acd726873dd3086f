"""Identification settings derived from the rig and the target (no plant-specific numbers)."""

from __future__ import annotations

import sys

import numpy as np

from ..errors import DivergenceError, DfidConfigError, ExcitationError, StepError
from .excitation import band_limited_noise
from .identify import _noise_maker, _rms_per_input, identify
from .linearize import numeric_linearization

__all__ = ["target_band_hz", "model_for_target", "check_excitation_level", "input_scale", "LEVEL_RANGE", "EXCITATIONS",
           "identification_budget_s", "BUDGET_PER_INPUT_S"]


def target_band_hz(target, step_size: float, energy_share: float = 0.999, margin: float = 2.0):
    """Band (0, f) holding ``energy_share`` of the target's dynamic energy, widened by ``margin``.

    Capped at 0.4·fs; at least 10 frequency bins wide.
    """
    d = np.asarray(target, dtype=np.float64)
    d = d[:, None] if d.ndim == 1 else d
    d = d - d.mean(axis=0)
    spec = np.sum(np.abs(np.fft.rfft(d, axis=0)) ** 2, axis=1)
    f = np.fft.rfftfreq(d.shape[0], step_size)
    total = spec.sum()
    if total == 0:
        raise DfidConfigError("the target has no dynamic content (it is constant)", field="target")
    cum = np.cumsum(spec) / total
    f_e = float(f[min(int(np.searchsorted(cum, energy_share)), f.size - 1)])
    hi = min(max(margin * f_e, 10 * f[1]), 0.4 / step_size)
    return 0.0, float(hi)


def _memory_taps(pulse: np.ndarray, floor: float = 1e-4, lo: int = 64, hi: int = 8192) -> int:
    """Length after which the pulse response stays below ``floor`` of its peak (× 1.25)."""
    env = np.max(np.abs(pulse.reshape(pulse.shape[0], -1)), axis=1)
    peak = env.max()
    if peak == 0:
        raise DfidConfigError("the rig does not respond to its inputs (zero pulse response): check the rig's "
                              "inputs and outputs", field="outputs")
    above = np.nonzero(env > floor * peak)[0]
    return int(np.clip(int(1.25 * (above[-1] + 1)), lo, hi))


#: the pulse response is "cut" by the probe when it is still above the floor in this last share of the probe
_CUT_SHARE = 1.0 / 16
#: the longest memory [samples] a cut pulse response is extrapolated to (beyond: "does not decay")
_MEMORY_CEILING = 1 << 24


def _pulse_decay(pulse: np.ndarray, floor: float = 1e-4):
    """Whether the probe cut the pulse response, and the samples it takes to decay to ``floor`` of its peak.

    Returns ``(cut, memory)``: ``cut`` is True when the response is still above the floor in the probe's last
    :data:`_CUT_SHARE`; ``memory`` is then the extrapolation of a straight line fitted to the log of its
    decaying envelope (the largest magnitude still to come, from the peak or the probe's second half on,
    whichever is later) × 1.25 (as :func:`_memory_taps`), or None when that envelope does not decay (an
    integrator, an undamped mode, a drift). Not cut: ``(False, None)`` (:func:`_memory_taps` measures it)."""
    env = np.max(np.abs(pulse.reshape(pulse.shape[0], -1)), axis=1)
    n, peak = env.size, env.max()
    if peak == 0 or env[n - max(1, int(n * _CUT_SHARE)):].max() <= floor * peak:
        return False, None
    remaining = np.maximum.accumulate(env[::-1])[::-1]
    k0, k1 = max(int(np.argmax(env)), n // 2), n - max(1, int(n * _CUT_SHARE))
    if k1 - k0 < 8 or np.any(remaining[k0:k1] <= 0):
        return True, None
    ks = np.arange(k0, k1)
    slope, icpt = np.polyfit(ks, np.log(remaining[k0:k1]), 1)
    if not slope < 0:
        return True, None
    reach = (np.log(floor * peak) - icpt) / slope
    return True, (int(min(1.25 * max(reach, n), _MEMORY_CEILING)) if np.isfinite(reach) else None)


def _memory(pulse, progress: bool, h: float):
    """``(FIR length, measured memory in samples or None, cut)`` from the probe's pulse response, the cut said."""
    cut, memory = _pulse_decay(pulse.taps)
    if not cut:
        q = _memory_taps(pulse.taps)
        return q, q, False
    if progress:
        probe_s = pulse.n_taps * h
        print(f"identify: the pulse response has not decayed at the end of the {probe_s:.3g} s probe (the probe cuts "
              "it): " + (f"its envelope extrapolates to 1e-4 of the peak after about {memory * h / 1.25:.3g} s"
                         if memory is not None else "its envelope does not decay over the probe"),
              file=sys.stderr, flush=True)
    return (memory if memory is not None else _MEMORY_CEILING), memory, True


#: rig time [s] per input a target-derived identification may take by default
BUDGET_PER_INPUT_S = 60.0


def identification_budget_s(n_inputs: int, budget_s: float | None = None) -> float:
    """The rig time [s] a target-derived identification may take: ``budget_s``, or :data:`BUDGET_PER_INPUT_S`
    per input (each input's paths need their share of the record)."""
    return float(budget_s) if budget_s is not None else BUDGET_PER_INPUT_S * int(n_inputs)


#: excitation kinds of :func:`model_for_target` (the first is the default)
EXCITATIONS = ("auto", "white", "test-level")
#: ``excitation="auto"``: white unless the white level would drive an input more than this many times the drive
#: the target needs (both through the probe's linearization): then the test-level excitation
OVERDRIVE_GATE = 2.0
#: the test-level identification's white pilot plays at this fraction of the level that would make the linearized
#: rig's response RMS the target's (a low-level look at the plant: below its saturations)
PILOT_LEVEL = 0.3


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
    the limits and retries it at half the level. ``excitation="auto"`` (the default): white, unless the white
    level would drive an input more than :data:`OVERDRIVE_GATE` times the drive the target needs (both estimated
    through the probe's linearization, before anything but the probe is played): white noise matched to the
    response's RMS then spends most of its drive where the target needs little (a road simulator whose
    accelerations need small low-frequency strokes), saturating valves the test would not; the test-level
    excitation is used instead, said.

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
    gate_pilot = pilot
    if excitation == "test-level":
        return _test_level_model(rig, target, method=method, duration_s=duration_s, seed=seed, n_taps=n_taps,
                                 progress=progress, max_retries=max_retries, budget_s=budget_s, limits=limits,
                                 pulse=pulse, pilot=pilot, spent_s=spent or None)
    if limits is not None:
        rig = _Guarded(rig, limits)
    band = target_band_hz(target, rig.step_size)
    pulse = pulse or _probe_pulse(rig, target.shape[0], limits, budget_s)
    h = rig.step_size
    q, memory, cut = (n_taps, None, False) if n_taps else _memory(pulse, progress, h)
    q_memory = q                     # the FIR the measured memory asks for (q: what the record supports of it)
    m_n = len(rig.inputs)

    def _cap(seconds):               # least squares: unknowns per output (M·q) at most a quarter of the samples
        return max(64, int(seconds / h) // (4 * m_n))

    def _plan(spent_s):              # excitation length for the rig time left after ``spent_s``
        q_fit, seconds = q, None
        for _ in range(3):           # the FIR's tails are rig time too: shorter taps leave more excitation
            seconds = max(10.0, (budget_s - spent_s - 2 * q_fit * h) / 1.25)
            q_fit = min(q, _cap(seconds))
        return seconds

    given = duration_s is not None
    probe_s = (1 + 2 * m_n) * pulse.n_taps * h                      # numeric_linearization: rest + ± per input
    probe_s = max(probe_s, spent)                                   # the overdrive check's pilot, if any
    if not given:
        duration_s = _plan(probe_s)
    siso = m_n == 1 and len(rig.outputs) == 1
    q = _capped(q, _cap(duration_s), duration_s, h, rational=_long(n_taps, q_memory, _cap(duration_s), cut, target, siso))
    rms, want, rms_text = _excitation_rms(rig, target, pulse, band, duration_s, seed)
    check_excitation_level(rig, rms, want)
    rest = pulse.operating_point if pulse.info.get("at_rest") else None
    # the level pilot is the fresh validation excitation, played first: kept as the validation record when the
    # level stays (no rig time added); when the level is scaled the validation is played again at the new level,
    # and the excitation is shortened to stay within the budget
    pilot = _noise_maker(rig, _rms_per_input(rms, m_n), band, duration_s / 4, q, None)(seed + 1)
    play_rig, pilot_ratio, coh, shaped = rig, None, None, None
    try:
        response = rig.play(pilot)
    except (StepError, DivergenceError, ExcitationError) as exc:
        print(f"identify: the rig failed on the level pilot ({exc}); keeping the level", file=sys.stderr, flush=True)
    else:
        on = pilot.shape[0] - q                                    # rows with the noise on (then a silent tail)
        at_rest = np.broadcast_to(rest, response.shape) if rest is not None else rig.play(np.zeros_like(pilot))
        spent = probe_s + pilot.shape[0] * h * (1 if rest is not None else 2)
        got = float(np.sqrt(np.mean((response[:on] - at_rest[:on]) ** 2)))
        # against the linearization's response to the pilot when the memory outlasts the record: a lightly
        # damped mode has not built up to its steady-state level in a short pilot, linear or not
        ref = (float(np.sqrt(np.mean(pulse.predict(pilot, deviation=True)[:on] ** 2)))
               if _long(n_taps, q_memory, q, cut, target, siso) else want)
        pilot_ratio = got / ref if ref > 0 else None
        if pilot_ratio is not None and np.isfinite(pilot_ratio) and pilot_ratio > 0 and \
                not 1.0 / LEVEL_TOLERANCE <= pilot_ratio <= LEVEL_TOLERANCE:
            scaled = rms / pilot_ratio
            text = ", ".join(f"{r:.4g} {n}" for r, n in zip(np.atleast_1d(scaled), rig.inputs))
            if not given:
                duration_s = _plan(spent)
                q = _capped(q, _cap(duration_s), duration_s, h)
            print(f"identify: the level pilot's response rms is {pilot_ratio:.2g} x the target's (the plant is not "
                  f"linear about rest): excitation rms {rms_text} -> {text}, {duration_s:.3g} s of excitation",
                  file=sys.stderr, flush=True)
            check_excitation_level(rig, scaled, want)
            rms, rms_text = scaled, text
        else:
            play_rig = _Replay(rig, pilot, response)
        if siso:
            dev_t = target[:, 0] - target[:, 0].mean()
            dev_y = response[:on, 0] - at_rest[:on, 0]
            coh, raw, lin = _pilot_coherence(pilot[:on, 0], dev_y, pulse.predict(pilot, deviation=True)[:on, 0],
                                             dev_t, h)
            if coh < COHERENCE_GATE:
                if not given:
                    duration_s = _plan(spent)
                    q = _capped(q, _cap(duration_s), duration_s, h)
                shape, d_rms = _drive_shape(pilot[:on, 0], dev_y, dev_t, h, band)
                shaped = tuple(_shaped(shape, d_rms, band, t_s, h, q, seed_) for t_s, seed_ in
                               ((duration_s, seed), (duration_s / 4, seed + 1)))
                rms = np.array([d_rms])
                print(f"identify: the white pilot's coherence, weighted by the target's spectrum, is {raw:.2f}, "
                      f"{coh:.2f} of the linearization's {lin:.2f} (below {COHERENCE_GATE:g}: a linear model from "
                      f"white noise would predict the rig to about {10 * np.log10(max(1 - coh, 1e-12)):.0f} dB): "
                      f"identifying instead with {duration_s:.3g} s of "
                      f"noise shaped like the drive the target needs (its estimate from the pilot: rms "
                      f"{d_rms:.4g} {rig.inputs[0]})", file=sys.stderr, flush=True)
    if progress and shaped is None:
        print(f"identify: band {band[0]:g}-{band[1]:.3g} Hz from the target, {q} taps, excitation rms "
              f"{rms_text} for a response rms of {want:.4g}", file=sys.stderr, flush=True)
    last, long_memory = None, _long(n_taps, q_memory, q, cut, target, siso)
    for attempt in range(max_retries):
        level = 0.5 ** attempt                                     # lowered by halves when the rig fails
        recorder = _Recorder(play_rig if shaped is None else rig)
        try:
            if shaped is None:
                model = identify(recorder, method, band_hz=band, rms=rms * level, duration_s=duration_s, seed=seed,
                                 n_taps=q, progress=progress, validate_s=duration_s / 4, rest=rest)
            else:
                model = identify(recorder, method, excitation=shaped[0] * level, fresh_excitation=shaped[1] * level,
                                 n_taps=q, progress=progress, rest=rest)
        except ExcitationError as exc:
            last = exc
            if progress:
                print("identify: the rig failed, retrying at half the level", file=sys.stderr, flush=True)
            continue
        model.info["auto"] = {"band_hz": list(band), "rms": np.atleast_1d(rms * level).tolist(), "n_taps": q,
                              "duration_s": duration_s, "budget_s": budget_s,
                              "target_response_rms": want, "retries": attempt, "pilot_ratio": pilot_ratio,
                              "pilot_coherence": coh,
                              "excitation": "band-limited white" if shaped is None else "drive-shaped",
                              "memory": _memory_info(q_memory, memory, cut, q, h)}
        if shaped is not None:
            model.pilot_data = (pilot, response)
        elif gate_pilot is not None and siso:
            model.pilot_data = gate_pilot
        if progress:
            _say_quality(model)
        if long_memory:
            model = _rational_instead(model, recorder.last_fresh(), pulse, target.shape[0], memory, progress)
        return model
    raise last


#: the level pilot's response RMS over the target's beyond which the level is scaled (a factor, either way)
LEVEL_TOLERANCE = 2.0
#: the test-level validation record's response RMS over the target's beyond which the excitation's level is
#: scaled (a factor, either way: about 2 dB)
LEVEL_MATCH = 1.25
#: the second pilot's length (played where the first drove beyond the test's level), a share of the excitation's
SECOND_PILOT = 0.125
#: below this coherence of the white pilot (weighted by the target's spectrum) a single-channel rig is identified
#: with noise shaped like the drive the target needs (the coherence threshold of :func:`~.identify.identify`)
COHERENCE_GATE = 0.75
_NPERSEG = 2048


def _welch_segment(n: int) -> int:
    """Welch segment for a record of ``n`` samples: a quarter of it (64 to :data:`_NPERSEG`), never longer than
    the record (a short target at a coarse step has records of a few dozen samples)."""
    return int(max(1, min(_NPERSEG, max(64, n // 4), n)))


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


def _capped(q: int, cap: int, duration_s: float, h: float, rational: bool = False) -> int:
    if q > cap:
        print(f"identify: the pulse response lasts {q * h:.3g} s but {duration_s:g} s of excitation support an FIR "
              f"of {cap * h:.3g} s at most: using {cap} taps (the model misses the tail; " +
              ("a rational model, which does not need the whole pulse response, is fitted on the same records "
               "and used if it predicts the fresh record better)" if rational else "a longer duration_s helps)"),
              file=sys.stderr, flush=True)
        return cap
    return q


def _long(n_taps, q_memory: int, q: int, cut: bool, target, siso: bool = True) -> bool:
    """Whether the plant's memory outlasts what the record supports as FIR taps (``q_memory > q``) and the tests
    would need that tail: the probe cut the pulse response, or the memory is as long as the target. Then a
    rational model is fitted too (:func:`_rational_instead`); never when ``n_taps`` is given, and only for one
    input and one output (the fit's cost grows with every input-output pair)."""
    return siso and not n_taps and q_memory > q and (cut or q_memory >= np.shape(target)[0])


def _memory_info(q_memory: int, memory, cut: bool, q: int, h: float) -> dict:
    """``info["auto"]["memory"]``: the measured memory [s] (None: not measured, it does not decay over the probe),
    whether the probe cut the pulse response and whether the FIR covers the memory."""
    return {"memory_s": None if memory is None else float(memory * h), "pulse_cut": bool(cut),
            "fir_s": float(q * h), "fir_covers_memory": bool(q >= q_memory)}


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


def _rational_instead(model, fresh, pulse, target_len: int, memory, progress: bool):
    """``model``, or the rational model (:mod:`.parametric`) fitted on its identification record when that predicts
    the ``fresh`` record (drive, absolute response) better; said either way.

    The rational model is kept as FIR taps as long as the longest record it must predict (the target's, the
    identification record's, the fresh one's), no longer than the measured ``memory`` [samples] when known."""
    from .identify import _unexplained_mean
    from .model import LinearModel
    from ..metrics import nee_db
    from .parametric import fit_rational, rational_taps, slowest_time_constant_s

    if fresh is None or model.data is None:
        return model
    h, rest = model.step_size, model.operating_point
    u0, y0 = model.data
    u0 = np.asarray(u0, dtype=np.float64).reshape(u0.shape[0], -1)
    y0 = np.asarray(y0, dtype=np.float64).reshape(y0.shape[0], -1) - rest
    fu = np.asarray(fresh[0], dtype=np.float64).reshape(np.shape(fresh[0])[0], -1)
    fy = np.asarray(fresh[1], dtype=np.float64).reshape(fu.shape[0], -1) - rest
    env = np.abs(pulse.taps)
    delays = []
    for p in range(env.shape[1]):
        col = env[:, p, :].max(axis=1)
        above = np.nonzero(col > 1e-6 * col.max())[0] if col.max() > 0 else np.array([0])
        delays.append(max(0, int(above[0]) - 1))
    fit = fit_rational([(u0, y0)], (fu, fy), delays=delays)
    if fit is None:
        return model
    n_taps = max(target_len, u0.shape[0], fu.shape[0], model.n_taps)
    if memory is not None:
        n_taps = max(model.n_taps, min(n_taps, int(memory)))
    taps = rational_taps(fit["a"], fit["b"], n_taps)
    candidate = LinearModel(taps=taps, step_size=h, inputs=model.inputs, outputs=model.outputs, method=model.method,
                            operating_point=rest, info=dict(model.info))
    e2 = fy - candidate.predict(fu, deviation=True)
    fresh_db = float(nee_db(e2, fy))
    tau = slowest_time_constant_s(fit["poles"], h)
    old = model.quality.get("fresh")
    orders = ", ".join(f"{n} {o}" for n, o in zip(model.outputs, fit["orders"]))
    if old is not None and not fresh_db < old:
        if progress:
            print(f"identify: a rational model (order {orders}) predicts the fresh record to {fresh_db:.1f} dB NEE, "
                  f"no better than the FIR: keeping the FIR", file=sys.stderr, flush=True)
        model.info["auto"]["rational"] = {"fresh_db": fresh_db, "orders": fit["orders"], "used": False}
        return model
    predicted = candidate.predict(u0, deviation=True)
    candidate.quality["identification"] = float(nee_db(y0 - predicted, y0))
    candidate.quality["fresh"] = fresh_db
    candidate.info["fresh_per_output_db"] = [float(nee_db(e2[:, j], fy[:, j])) for j in range(fy.shape[1])]
    candidate.info["unexplained_mean"], candidate.info["unexplained_mean_db"] = _unexplained_mean(y0, predicted,
                                                                                                  model.n_taps)
    candidate.info["n_taps"] = int(n_taps)
    candidate.info["auto"] = dict(model.info["auto"], rational={     # n_taps stays the least-squares FIR's
        "fresh_db": fresh_db, "fir_fresh_db": old, "orders": fit["orders"], "used": True, "n_taps": int(n_taps),
        "slowest_time_constant_s": tau})
    candidate.data, candidate.pilot_data = model.data, model.pilot_data
    if progress:
        print(f"identify: a rational model (order {orders}; its slowest decay time constant {tau:.3g} s) predicts "
              f"the fresh record to {fresh_db:.1f} dB NEE against the FIR's {old:.1f} dB: using it, as an FIR of "
              f"{n_taps} taps ({n_taps * h:.3g} s: the longest record it predicts)", file=sys.stderr, flush=True)
    return candidate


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


class _Replay:
    """A rig proxy that answers the one drive already played with its recorded response (the level pilot, reused
    as the validation record), and plays everything else."""

    def __init__(self, rig, drive, response):
        self.rig, self._drive, self._response = rig, drive, response

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive, *args, **kwargs):
        if self._drive is not None and not args and not kwargs and np.shape(drive) == self._drive.shape \
                and np.array_equal(drive, self._drive):
            self._drive = None
            return self._response.copy()
        return self.rig.play(drive, *args, **kwargs)


#: an excitation level outside [LEVEL_RANGE[0], LEVEL_RANGE[1]] × the input's scale is refused
LEVEL_RANGE = (1e-12, 1e12)


def input_scale(rig, name: str) -> tuple[float, str]:
    """The scale an input declares (nominal, else the larger of |min| and |max|, else 1), and its source."""
    md = getattr(rig, "model_description", None) or getattr(getattr(rig, "rig", None), "model_description", None)
    base = name.split("[", 1)[0]
    var = next((v for v in (md.modelVariables if md is not None else ()) if v.name == base), None)
    nominal = getattr(var, "nominal", None)
    if nominal not in (None, "") and np.isfinite(float(nominal)) and float(nominal) != 0:
        return abs(float(nominal)), "declared nominal"
    bounds = [abs(float(getattr(var, a))) for a in ("min", "max")
              if getattr(var, a, None) not in (None, "") and np.isfinite(float(getattr(var, a)))]
    if bounds and max(bounds) > 0:
        return max(bounds), "declared range"
    return 1.0, "no nominal or range declared: 1 input unit"


def check_excitation_level(rig, rms, response_rms: float) -> None:
    """Refuse an excitation that would need an absurd level (see :data:`LEVEL_RANGE`).

    Such a level means the rig barely responds (or responds absurdly strongly) in the target's
    band: a plant that diverges or is numerically degenerate at this step, or outputs that do
    not depend on the inputs.
    """
    for r, name in zip(np.atleast_1d(rms), rig.inputs):
        scale, source = input_scale(rig, name)
        if not (np.isfinite(r) and LEVEL_RANGE[0] <= r / scale <= LEVEL_RANGE[1]):
            raise ExcitationError(
                f"identification would need an excitation of rms {r:.3g} on input {name!r} ({source} {scale:g}) for a "
                f"response rms of {response_rms:.3g}: the rig does not respond to {name!r} in a usable way in the "
                "target's band. Check that the outputs depend on this input, that the FMU is stable at this "
                "--step-size (try a smaller one) and that its parameters are sane")


#: the probe's pulses (at rest, + and − per input) take at most this share of the identification's rig time
PROBE_SHARE = 0.25


def _probe_pulse(rig, target_len: int, limits=None, budget_s: float | None = None):
    """A first small-signal look at the plant: the numeric pulse response at growing heights until it answers.

    Its length is a quarter of the target's (4096 to 65536 samples), no more than :data:`PROBE_SHARE` of
    ``budget_s`` (at least 64 samples): at a coarse step 4096 samples would be many times the whole budget.

    A plant that diverges (:class:`~dfid_fmi.errors.DivergenceError`) even for a pulse a million
    times smaller is unstable by itself at this step: that is reported as it is, not retried.
    """
    probe_len = min(max(4096, target_len // 4), 65536)
    if budget_s is not None:
        per = PROBE_SHARE * float(budget_s) / ((1 + 2 * len(rig.inputs)) * rig.step_size)
        probe_len = int(min(probe_len, max(64, per)))
    amp, pulse, diverged = 1.0, None, []
    cap = _pulse_cap(rig, limits)
    for _ in range(12):
        try:
            pulse = numeric_linearization(rig, n_taps=probe_len, amplitude=np.minimum(amp, cap))
        except DivergenceError as exc:
            diverged.append(exc)
            if len(diverged) >= 3:
                raise ExcitationError(f"the rig diverges even for pulses of {amp:g} input units: {exc}") from exc
            amp *= 1e-3
            continue
        except StepError:
            amp *= 1e-3
            continue
        if np.max(np.abs(pulse.taps)) * amp > 1e-9 * max(np.max(np.abs(pulse.operating_point)), 1e-300):
            break
        amp *= 1e3
    if pulse is None:
        raise ExcitationError("the rig fails even for small pulses: cannot derive an excitation")
    return pulse


def _pulse_cap(rig, limits) -> np.ndarray:
    """Per input, the largest probe pulse (played with either sign): a tenth of the nearer drive limit."""
    cap = np.full(len(rig.inputs), np.inf)
    if limits is None:
        return cap
    one = np.ones((1, len(rig.inputs)))
    ratio = np.maximum(limits.peak_ratio(one, rig.inputs), limits.peak_ratio(-one, rig.inputs))
    return np.where(ratio > 0, 0.1 / np.where(ratio > 0, ratio, 1.0), cap)


def _excitation_rms(rig, target, pulse, band, duration_s: float, seed: int):
    """Per-input excitation RMS for the target's response RMS on the linearized rig.

    Returns ``(rms, target response rms, text)``; ``rms`` is a float for one input.
    """
    m_n = len(rig.inputs)
    unit = band_limited_noise(min(duration_s, 20.0), rig.step_size, band, 1.0, seed=seed + 12345, n_channels=m_n)
    at_rest = pulse.operating_point if pulse.info.get("at_rest") else rig.play(np.zeros((target.shape[0], m_n)))
    dev = target - at_rest
    want_p = np.sqrt(np.mean(dev ** 2, axis=0))                       # (P,)
    want = float(np.sqrt(np.mean(dev ** 2)))
    # response RMS of each output to unit-RMS noise on each input alone (linearized rig)
    gains = np.zeros((len(rig.outputs), m_n))
    for m in range(m_n):
        only = np.zeros_like(unit)
        only[:, m] = unit[:, m]
        gains[:, m] = np.sqrt(np.mean(pulse.predict(only, deviation=True) ** 2, axis=0))
    if not np.any(gains > 0):
        raise ExcitationError("the linearized rig does not respond in the target's band")
    # per input: the level that gives the target's RMS on the outputs it drives most, shared
    # between the M inputs that drive together
    rms = np.array([np.median(want_p[gains[:, m] > 0] / gains[gains[:, m] > 0, m]) if np.any(gains[:, m] > 0)
                    else 1.0 for m in range(m_n)]) / np.sqrt(m_n)
    rms_text = ", ".join(f"{r:.4g} {n}" for r, n in zip(rms, rig.inputs))
    return (float(rms[0]) if m_n == 1 else rms), want, rms_text


# --------------------------------------------------------------------------- identification at the test's level

def _test_level_model(rig, target, *, method, duration_s, seed, n_taps, progress, max_retries, budget_s, limits,
                      pulse=None, pilot=None, spent_s=None):
    """:func:`model_for_target` at the test's level and spectrum (see there); every drive played is inside
    ``limits`` (a :class:`~dfid_fmi.iterate.DriveLimits` or None).

    Rig time: the probe, a white pilot (a quarter of the excitation's length) at :data:`PILOT_LEVEL` of the
    white level, the shaped excitation and a fresh shaped validation record (a quarter), within ``budget_s``
    unless ``duration_s`` fixes the excitation's length. When the excitation's response RMS is off the
    target's by more than :data:`LEVEL_TOLERANCE` (the pilot's H1 misjudged the gain at the test's level),
    the level is scaled by the ratio and played again, said.
    """
    h, m_n = rig.step_size, len(rig.inputs)
    siso = m_n == 1 and len(rig.outputs) == 1
    band = target_band_hz(target, h)
    pulse = pulse or _probe_pulse(rig, target.shape[0], limits, budget_s)
    q, memory, cut = (n_taps, None, False) if n_taps else _memory(pulse, progress, h)
    q_memory = q
    probe_s = (1 + 2 * m_n) * pulse.n_taps * h if spent_s is None else spent_s
    rms, want, _ = _excitation_rms(rig, target, pulse, band, 20.0, seed)
    check_excitation_level(rig, rms, want)
    rest = pulse.operating_point if pulse.info.get("at_rest") else None
    dev_t = target - (rest if rest is not None else rig.play(np.zeros((target.shape[0], m_n))))
    dev_t = dev_t - dev_t.mean(axis=0)
    first = None                     # a given pilot that drove an input beyond the test's level: (its rms, the need)
    if pilot is not None:
        given_rms = np.sqrt(np.mean(pilot[0] ** 2, axis=0))
        at_rest0 = np.reshape(rest if rest is not None else rig.play(np.zeros_like(pilot[0]))[0], (1, -1))
        shapes0, need0 = _mimo_drive_shape(pilot[0], pilot[1] - at_rest0, dev_t, h, band)
        if np.max(given_rms / need0) > LEVEL_MATCH:   # its H1 is of a harder regime than the test's (clipping, stops)
            first, pilot = (given_rms, need0, shapes0), None
    # the validation (a quarter of the excitation) and the pilot (a quarter; an eighth when it is the second)
    share = 1.25 + (0.25 if pilot is None and first is None else SECOND_PILOT if first is not None else 0.0)
    fixed = duration_s is not None
    if not fixed:                    # excitation + its silent tail + pilot (1/4) + validation (1/4), these two untailed
        q_fit = q
        for _ in range(3):           # the tail is rig time too: shorter taps leave more excitation
            duration_s = max(10.0, (budget_s - probe_s - q_fit * h) / share)
            q_fit = min(q, _cap(duration_s, h, m_n))
    q = _capped(q, _cap(duration_s, h, m_n), duration_s, h,
                rational=_long(n_taps, q_memory, _cap(duration_s, h, m_n), cut, target, siso))
    if not fixed:                    # the taps settled: the excitation takes what they leave
        duration_s = max(10.0, (budget_s - probe_s - q * h) / share - 2 * h)   # less the records' rounding
    if first is not None:            # a second pilot, shaped like the first's estimate of the drive, at that level
        if progress:
            text = ", ".join(f"{r / n:.2g} x on {name}" for r, n, name in zip(first[0], first[1], rig.inputs))
            print(f"identify: the white pilot drove the rig {text} the drive it estimates the target needs: a second "
                  f"pilot ({duration_s * SECOND_PILOT:.3g} s) at that level and spectrum estimates it again", file=sys.stderr,
                  flush=True)
        pilot = _limited(_shaped_mimo(first[2], first[1], band, duration_s * SECOND_PILOT, h, 0, seed + 3), limits, rig)
        pilot = (pilot, rig.play(pilot))
    pilot, response = pilot or _pilot(rig, PILOT_LEVEL * np.atleast_1d(rms), band, duration_s / 4, q, seed + 2, limits)
    on = pilot.shape[0]
    at_rest = np.broadcast_to(rest, response.shape) if rest is not None else rig.play(np.zeros_like(pilot))
    shapes, d_rms = _mimo_drive_shape(pilot[:on], response[:on] - at_rest[:on], dev_t, h, band)
    if progress:
        text = ", ".join(f"{r:.4g} {n}" for r, n in zip(d_rms, rig.inputs))
        which = (f"the white pilot ({pilot.shape[0] * h:.3g} s at {PILOT_LEVEL:g} x the white level)" if first is None
                 else f"the second pilot ({pilot.shape[0] * h:.3g} s)")
        print(f"identify: band {band[0]:g}-{band[1]:.3g} Hz from the target, {q} taps; {which} "
              f"estimates the drive the target needs: rms {text}; identifying with "
              f"{duration_s:.3g} s of noise of that spectrum and level (and {duration_s / 4:.3g} s to validate)",
              file=sys.stderr, flush=True)
    level, last = 1.0, None
    for attempt in range(max_retries):
        fresh = _limited(_shaped_mimo(shapes, d_rms * level, band, duration_s / 4, h, 0, seed + 1), limits, rig)
        try:                         # the validation record first: it checks the level before the excitation
            fresh_y = rig.play(fresh)
        except (StepError, DivergenceError) as exc:
            last, level = ExcitationError(f"the test-level validation record made the rig fail: {exc}"), level / 2
            print("identify: the rig failed, retrying at half the level", file=sys.stderr, flush=True)
            continue
        ratio = _level_ratio(fresh, fresh_y, at_rest[0], want)
        scale = 1.0 if ratio is None or 1.0 / LEVEL_MATCH <= ratio <= LEVEL_MATCH else 1.0 / ratio
        if scale != 1.0 and progress:
            print(f"identify: the validation record's response rms is {ratio:.2g} x the target's (the pilot's H1 "
                  f"misjudged the gain at the test's level): the excitation plays at {scale:.3g} x that level",
                  file=sys.stderr, flush=True)
        u = _limited(_shaped_mimo(shapes, d_rms * level * scale, band, duration_s, h, q, seed), limits, rig)
        try:
            model = identify(_Replay(rig, fresh, fresh_y), method, excitation=u, fresh_excitation=fresh, n_taps=q,
                             progress=progress, rest=rest)
        except ExcitationError as exc:
            last, level = exc, level * 0.5
            if progress:
                print("identify: the rig failed, retrying at half the level", file=sys.stderr, flush=True)
            continue
        model.info["auto"] = {"band_hz": list(band), "rms": (d_rms * level * scale).tolist(), "n_taps": q,
                              "duration_s": duration_s, "budget_s": budget_s,
                              "target_response_rms": want, "retries": attempt, "pilot_level": PILOT_LEVEL,
                              "excitation": "test-level", "level_ratio": ratio, "level_scale": scale,
                              "limits": None if limits is None else limits.describe(),
                              "memory": _memory_info(q_memory, memory, cut, q, h)}
        if progress:           # the low-level pilot is not kept for the Lur'e fits: another regime than the test's
            _say_quality(model)
        if _long(n_taps, q_memory, q, cut, target, siso):
            return _rational_instead(model, (fresh, fresh_y), pulse, target.shape[0], memory,
                                     progress)
        return model
    raise last


def _cap(seconds: float, h: float, m_n: int) -> int:
    """The longest FIR ``seconds`` of excitation support: four samples per unknown (M·Q per output)."""
    return max(64, int(seconds / h) // (4 * m_n))


def _choose_excitation(rig, target, limits, seed: int, progress: bool, budget_s: float):
    """``(excitation, probe, pilot, rig seconds spent)``: ``"test-level"`` when the white level would overdrive an
    input (see :data:`OVERDRIVE_GATE`), else ``"white"``.

    The white level is the one that gives the target's response RMS through the probe's linearization; the drive
    the target needs, ``diag(H⁺ S_tt H⁺ᴴ)``, comes from the H1 of a low-level white pilot (:data:`PILOT_LEVEL` of
    that level: below the saturations, where the probe's pulses may stick), the test-level identification's own
    pilot. The probe and the pilot go on to the identification, so neither is played twice."""
    h, m_n = rig.step_size, len(rig.inputs)
    band = target_band_hz(target, h)
    pulse = _probe_pulse(rig, target.shape[0], limits, budget_s)
    probe_s = (1 + 2 * m_n) * pulse.n_taps * h
    rms, _, _ = _excitation_rms(rig, target, pulse, band, 20.0, seed)
    rest = pulse.operating_point if pulse.info.get("at_rest") else None
    at_rest = rest if rest is not None else rig.play(np.zeros((target.shape[0], m_n)))[0]
    probe_s += 0.0 if rest is not None else target.shape[0] * h
    seconds = max(5.0, (budget_s - probe_s) / 6)                      # a quarter of the test-level excitation
    u, y = _pilot(rig, PILOT_LEVEL * np.atleast_1d(rms), band, seconds, 0, seed + 2, limits)
    dev_t = target - at_rest
    _, need = _mimo_drive_shape(u, y - np.reshape(at_rest, (1, -1)), dev_t - dev_t.mean(axis=0), h, band)
    ratio = np.atleast_1d(rms) / need
    spent = probe_s + u.shape[0] * h
    if np.max(ratio) > OVERDRIVE_GATE:
        if progress:
            text = ", ".join(f"{r:.2g} x on {n}" for r, n in zip(ratio, rig.inputs))
            print(f"identify: white noise at the target's response level would drive the rig {text} the drive "
                  f"the target needs (more than {OVERDRIVE_GATE:g} x): identifying at the test's level and "
                  "spectrum instead", file=sys.stderr, flush=True)
        return "test-level", pulse, (u, y), spent
    return "white", pulse, (u, y), spent


def _level_ratio(u, y, rest, want: float):
    """The response RMS (deviation from ``rest``, where the drive is on) over the target's ``want``."""
    on = np.any(np.asarray(u) != 0, axis=1)
    got = float(np.sqrt(np.mean((np.asarray(y)[on] - np.asarray(rest).reshape(1, -1)) ** 2))) if on.any() else 0.0
    return got / want if want > 0 and np.isfinite(got) and got > 0 else None


def _say_quality(model) -> None:
    per = model.info.get("fresh_per_output_db")
    if per is None:
        return
    text = ", ".join(f"{n} {v:.1f} dB" for n, v in zip(model.outputs, per))
    print(f"identify: the model predicts the fresh validation record to {model.quality['fresh']:.1f} dB NEE "
          f"({text})", file=sys.stderr, flush=True)


def _pilot(rig, rms, band, seconds, q, seed, limits):
    """Play a white pilot of ``rms`` per input (halved while the rig fails on it): (drive, response)."""
    rms = np.asarray(rms, dtype=np.float64)
    for _ in range(6):
        u = _limited(_noise_maker(rig, _rms_per_input(rms if rms.size > 1 else float(rms[0]), len(rig.inputs)),
                                  band, seconds, q, 0.0)(seed), limits, rig)
        try:
            return u, rig.play(u)
        except (StepError, DivergenceError) as exc:
            print(f"identify: the rig failed on the white pilot ({exc}); halving its level", file=sys.stderr,
                  flush=True)
            rms = rms * 0.5
    raise ExcitationError("the rig fails on the white pilot even at 1/64 of the level the linearization asks for")


def _limited(u, limits, rig):
    """``u`` projected onto the drive limits (None: unchanged)."""
    return u if limits is None else np.ascontiguousarray(limits.project(u, rig.inputs, rig.step_size))


def _mimo_drive_shape(u, y, target_dev, h: float, band, rel_reg: float = 1e-3, floor: float = 1e-3):
    """Per input, the power spectrum of the drive the target needs and its RMS: ``diag(H⁺ S_tt H⁺ᴴ)`` with the
    pilot's H1 ``H = S_yu S_uu⁻¹`` (Welch, coarse: the pilot is short) and its Tikhonov inverse
    ``H⁺ = (HᴴH + λI)⁻¹Hᴴ`` (λ = ``rel_reg`` × the largest σ² in the band), ``S_tt`` the target's spectral matrix
    (interpolated onto the pilot's grid), zero at DC and outside the band, smoothed over 0.5 Hz and floored at
    ``floor`` of its peak inside the band (every frequency of the band is measured: a drive that needs little
    at a resonance would otherwise leave the model blind there).

    Returns ``(shapes, rms)``: a list of callables ``shape_m(f)`` (amplitude) and an array (M,)."""
    from scipy import signal

    fs = 1.0 / h
    m_n, p_n = u.shape[1], y.shape[1]
    # at least M + 1 segments (50 % overlap): one segment's spectral matrix has rank one
    nper = int(min(_welch_segment(u.shape[0]), max(2, 2 * u.shape[0] // (m_n + 2))))
    kw = dict(fs=fs, nperseg=nper)
    fc, _ = signal.welch(u[:, 0], **kw)
    s_uu = np.empty((fc.size, m_n, m_n), dtype=complex)
    s_uy = np.empty((fc.size, m_n, p_n), dtype=complex)
    for i in range(m_n):
        for j in range(m_n):
            s_uu[:, i, j] = signal.csd(u[:, i], u[:, j], **kw)[1]
        for p in range(p_n):
            s_uy[:, i, p] = signal.csd(u[:, i], y[:, p], **kw)[1]
    inside = (fc > 0) & (fc >= band[0]) & (fc <= band[1])
    hh = np.zeros((fc.size, p_n, m_n), dtype=complex)
    good = inside & (np.real(np.trace(s_uu, axis1=1, axis2=2)) > 1e-12 * np.real(np.trace(s_uu, axis1=1, axis2=2)).max())
    try:
        hh[good] = np.swapaxes(np.linalg.solve(s_uu[good], s_uy[good]), 1, 2)     # H = S_yu S_uu^-1, (P, M)
    except np.linalg.LinAlgError:    # too few segments somewhere (a short pilot): the least-squares H1 there
        hh[good] = np.swapaxes(np.linalg.pinv(s_uu[good]) @ s_uy[good], 1, 2)
    # the target's spectral matrix on a finer grid, then averaged onto the pilot's
    nt = int(min(8192, target_dev.shape[0]))
    f, _ = signal.welch(target_dev[:, 0], fs=fs, nperseg=nt)
    s_tt = np.empty((f.size, p_n, p_n), dtype=complex)
    for a in range(p_n):
        for b in range(p_n):
            s_tt[:, a, b] = signal.csd(target_dev[:, a], target_dev[:, b], fs=fs, nperseg=nt)[1]
    h_f = np.empty((f.size, p_n, m_n), dtype=complex)
    for p in range(p_n):
        for m in range(m_n):
            h_f[:, p, m] = np.interp(f, fc, hh[:, p, m].real) + 1j * np.interp(f, fc, hh[:, p, m].imag)
    sig = np.linalg.svd(hh[good], compute_uv=False)
    lam = rel_reg * (float(np.max(sig)) ** 2 if sig.size else 1.0)
    hc = np.conj(np.swapaxes(h_f, 1, 2))
    h_inv = np.linalg.solve(hc @ h_f + lam * np.eye(m_n)[None], hc)             # (F, M, P)
    s_dd = np.real(np.einsum("fmp,fpq,fnq->fmn", h_inv, s_tt, np.conj(h_inv)).diagonal(axis1=1, axis2=2))
    s_dd = np.where(((f > 0) & (f >= band[0]) & (f <= band[1]))[:, None], np.maximum(s_dd, 0.0), 0.0)
    width = max(1, int(round(0.5 / f[1])))
    kernel = np.ones(width) / width
    s_dd = np.stack([np.convolve(s_dd[:, m], kernel, mode="same") for m in range(m_n)], axis=1)
    in_band = (f > 0) & (f >= band[0]) & (f <= band[1])
    s_dd = np.where(in_band[:, None], np.maximum(s_dd, floor * s_dd.max(axis=0, keepdims=True)), 0.0)
    d_rms = np.sqrt(np.sum(s_dd, axis=0) * (f[1] - f[0]))
    if not np.all(np.isfinite(d_rms) & (d_rms > 0)):
        raise ExcitationError(f"the white pilot's H1 gives no usable drive estimate for inputs "
                              f"{[n for n, r in zip(range(m_n), d_rms) if not (np.isfinite(r) and r > 0)]}")
    shapes = [(lambda x, col=s_dd[:, m]: np.sqrt(np.interp(x, f, col))) for m in range(m_n)]
    return shapes, d_rms


def _shaped_mimo(shapes, rms, band, duration_s: float, h: float, q: int, seed: int) -> np.ndarray:
    """Independent noise channels, each with its ``shapes[m]`` spectrum and ``rms[m]``, faded, with a silent tail."""
    from .excitation import _n_samples, _shaped_noise, fade_and_scale

    n = _n_samples(duration_s, h)
    seeds = np.random.SeedSequence(int(seed)).spawn(len(shapes))
    cols = [fade_and_scale(_shaped_noise(n, 1, 1.0 / h, band, np.random.default_rng(s_), shape), float(r), h,
                           fade_s=0.5, tail_s=q * h)[:, 0] for shape, r, s_ in zip(shapes, rms, seeds)]
    return np.ascontiguousarray(np.stack(cols, axis=1))
