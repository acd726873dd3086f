"""The identification at the test's level and spectrum (``excitation="test-level"`` of
:func:`~.auto.model_for_target`), and the level check of ``excitation="auto"`` that chooses it.

A white pilot's H1 turns the target's spectrum into the spectrum and level of the drive the target needs;
the excitation is noise with that spectrum, within the drive limits.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from ..errors import DivergenceError, ExcitationError, StepError
from .auto_base import (_cap, _capped, _excitation_rms, _long, _memory, _memory_info, _probe_pulse,
                        _rational_instead, _Replay, _say_quality, _siso, _welch_segment, check_excitation_level,
                        target_band_hz)
from .identify import _noise_maker, _rms_per_input, identify

__all__ = ["LEVEL_GATE", "PILOT_LEVEL", "LEVEL_MATCH", "SECOND_PILOT"]


#: ``excitation="auto"``: white only where the white level drives every input less than this many times the drive
#: the target needs (both through the probe's linearization), a gentle broadband look below the test's regime;
#: at or near the test's drive level white noise meets the plant's saturations and stops at other frequencies and
#: amplitudes than the test will, so the test-level excitation is used instead
LEVEL_GATE = 0.8
#: the test-level identification's white pilot plays at this fraction of the level that would make the linearized
#: rig's response RMS the target's (a low-level look at the plant: below its saturations)
PILOT_LEVEL = 0.3
#: the test-level validation record's response RMS over the target's beyond which the excitation's level is
#: scaled (a factor, either way: about 2 dB)
LEVEL_MATCH = 1.25
#: the second pilot's length (played where the first drove beyond the test's level), a share of the excitation's
SECOND_PILOT = 0.125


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
    p = _LevelPlan(rig, target, limits, seed, progress, n_taps, budget_s)
    p.h, p.m_n = rig.step_size, len(rig.inputs)
    p.band = target_band_hz(target, p.h)
    p.pulse = pulse or _probe_pulse(rig, target.shape[0], limits, budget_s)
    p.q, p.memory, p.cut = (n_taps, None, False) if n_taps else _memory(p.pulse, progress, p.h)
    p.q_memory = p.q
    probe_s = (1 + 2 * p.m_n) * p.pulse.n_taps * p.h if spent_s is None else spent_s
    p.rms, p.want, _ = _excitation_rms(rig, target, p.pulse, p.band, 20.0, seed)
    check_excitation_level(rig, p.rms, p.want)
    p.rest = p.pulse.operating_point if p.pulse.info.get("at_rest") else None
    dev_t = target - (p.rest if p.rest is not None else rig.play(np.zeros((target.shape[0], p.m_n))))
    p.dev_t = dev_t - dev_t.mean(axis=0)
    first, pilot = _harder_pilot(p, pilot)
    _settle_duration(p, duration_s, probe_s, first, pilot)
    pilot, response = _second_or_white_pilot(p, first, pilot)
    at_rest, shapes, d_rms = _drive_estimate(p, first, pilot, response)
    return _fit_at_test_level(p, method, max_retries, at_rest, shapes, d_rms)


@dataclass
class _LevelPlan:
    """What the test-level identification has settled so far (the stages below fill it in, in order)."""

    rig: object
    target: np.ndarray
    limits: object
    seed: int
    progress: bool
    n_taps: int | None
    budget_s: float
    h: float = 0.0
    m_n: int = 0
    band: tuple = ()
    pulse: object = None
    q: int = 0
    q_memory: int = 0
    memory: object = None
    cut: bool = False
    rms: object = None
    want: float = 0.0
    rest: object = None
    dev_t: object = None
    duration_s: float = 0.0

    @property
    def siso(self) -> bool:
        return _siso(self.rig)


def _harder_pilot(p: _LevelPlan, pilot):
    """``(first, pilot)``: a given pilot that drove an input beyond the test's level (by :data:`LEVEL_MATCH`) is
    not used, its H1 is of a harder regime than the test's (clipping, stops): ``first`` = (its rms, the need it
    estimates, its drive shapes) for a second pilot at that level; else ``(None, pilot)``."""
    if pilot is None:
        return None, None
    given_rms = np.sqrt(np.mean(pilot[0] ** 2, axis=0))
    at_rest0 = np.reshape(p.rest if p.rest is not None else p.rig.play(np.zeros_like(pilot[0]))[0], (1, -1))
    shapes0, need0 = _mimo_drive_shape(pilot[0], pilot[1] - at_rest0, p.dev_t, p.h, p.band)
    if np.max(given_rms / need0) > LEVEL_MATCH:
        return (given_rms, need0, shapes0), None
    return None, pilot


def _settle_duration(p: _LevelPlan, duration_s, probe_s: float, first, pilot) -> None:
    """The FIR length and the excitation's length within the budget (unless ``duration_s`` fixes it)."""
    h, m_n, q = p.h, p.m_n, p.q
    # the validation (a quarter of the excitation) and the pilot (a quarter; an eighth when it is the second)
    share = 1.25 + (0.25 if pilot is None and first is None else SECOND_PILOT if first is not None else 0.0)
    fixed = duration_s is not None
    if not fixed:                    # excitation + its silent tail + pilot (1/4) + validation (1/4), these two untailed
        q_fit = q
        for _ in range(3):           # the tail is rig time too: shorter taps leave more excitation
            duration_s = max(10.0, (p.budget_s - probe_s - q_fit * h) / share)
            q_fit = min(q, _cap(duration_s, h, m_n))
    q = _capped(q, _cap(duration_s, h, m_n), duration_s, h,
                rational=_long(p.n_taps, p.q_memory, _cap(duration_s, h, m_n), p.cut, p.target, p.siso))
    if not fixed:                    # the taps settled: the excitation takes what they leave
        duration_s = max(10.0, (p.budget_s - probe_s - q * h) / share - 2 * h)   # less the records' rounding
    p.q, p.duration_s = q, duration_s


def _second_or_white_pilot(p: _LevelPlan, first, pilot):
    """``(drive, response)`` of the pilot the drive estimate comes from: the given one, a second pilot shaped like
    the first's estimate of the drive at that level, or a white pilot at :data:`PILOT_LEVEL` of the white level."""
    rig = p.rig
    if first is not None:            # a second pilot, shaped like the first's estimate of the drive, at that level
        if p.progress:
            text = ", ".join(f"{r / n:.2g} x on {name}" for r, n, name in zip(first[0], first[1], rig.inputs))
            print(f"identify: the white pilot drove the rig {text} the drive it estimates the target needs: a second "
                  f"pilot ({p.duration_s * SECOND_PILOT:.3g} s) at that level and spectrum estimates it again",
                  file=sys.stderr, flush=True)
        pilot = _limited(_shaped_mimo(first[2], first[1], p.band, p.duration_s * SECOND_PILOT, p.h, 0, p.seed + 3),
                         p.limits, rig)
        pilot = (pilot, rig.play(pilot))
    return pilot or _pilot(rig, PILOT_LEVEL * np.atleast_1d(p.rms), p.band, p.duration_s / 4, p.q, p.seed + 2,
                           p.limits)


def _drive_estimate(p: _LevelPlan, first, pilot, response):
    """``(the rig at rest, shapes, rms)``: the drive the target needs, estimated from the pilot's H1 (said)."""
    rig, h = p.rig, p.h
    on = pilot.shape[0]
    at_rest = np.broadcast_to(p.rest, response.shape) if p.rest is not None else rig.play(np.zeros_like(pilot))
    shapes, d_rms = _mimo_drive_shape(pilot[:on], response[:on] - at_rest[:on], p.dev_t, h, p.band)
    if p.progress:
        text = ", ".join(f"{r:.4g} {n}" for r, n in zip(d_rms, rig.inputs))
        which = (f"the white pilot ({pilot.shape[0] * h:.3g} s at {PILOT_LEVEL:g} x the white level)" if first is None
                 else f"the second pilot ({pilot.shape[0] * h:.3g} s)")
        print(f"identify: band {p.band[0]:g}-{p.band[1]:.3g} Hz from the target, {p.q} taps; {which} "
              f"estimates the drive the target needs: rms {text}; identifying with "
              f"{p.duration_s:.3g} s of noise of that spectrum and level (and {p.duration_s / 4:.3g} s to validate)",
              file=sys.stderr, flush=True)
    return at_rest, shapes, d_rms


def _fit_at_test_level(p: _LevelPlan, method, max_retries: int, at_rest, shapes, d_rms):
    """The validation record (checking the level), then the excitation and the fit; halved while the rig fails."""
    rig, limits, band, h, q, duration_s, seed, progress = (p.rig, p.limits, p.band, p.h, p.q, p.duration_s, p.seed,
                                                           p.progress)
    level, last = 1.0, None
    for attempt in range(max_retries):
        fresh = _limited(_shaped_mimo(shapes, d_rms * level, band, duration_s / 4, h, 0, seed + 1), limits, rig)
        try:                         # the validation record first: it checks the level before the excitation
            fresh_y = rig.play(fresh)
        except (StepError, DivergenceError) as exc:
            last, level = ExcitationError(f"the test-level validation record made the rig fail: {exc}"), level / 2
            print("identify: the rig failed, retrying at half the level", file=sys.stderr, flush=True)
            continue
        ratio = _level_ratio(fresh, fresh_y, at_rest[0], p.want)
        scale = 1.0 if ratio is None or 1.0 / LEVEL_MATCH <= ratio <= LEVEL_MATCH else 1.0 / ratio
        if scale != 1.0 and progress:
            print(f"identify: the validation record's response rms is {ratio:.2g} x the target's (the pilot's H1 "
                  f"misjudged the gain at the test's level): the excitation plays at {scale:.3g} x that level",
                  file=sys.stderr, flush=True)
        u = _limited(_shaped_mimo(shapes, d_rms * level * scale, band, duration_s, h, q, seed), limits, rig)
        try:
            model = identify(_Replay(rig, fresh, fresh_y), method, excitation=u, fresh_excitation=fresh, n_taps=q,
                             progress=progress, rest=p.rest)
        except ExcitationError as exc:
            last, level = exc, level * 0.5
            if progress:
                print("identify: the rig failed, retrying at half the level", file=sys.stderr, flush=True)
            continue
        model.info["auto"] = {"band_hz": list(band), "rms": (d_rms * level * scale).tolist(), "n_taps": q,
                              "duration_s": duration_s, "budget_s": p.budget_s,
                              "target_response_rms": p.want, "retries": attempt, "pilot_level": PILOT_LEVEL,
                              "excitation": "test-level", "level_ratio": ratio, "level_scale": scale,
                              "limits": None if limits is None else limits.describe(),
                              "memory": _memory_info(p.q_memory, p.memory, p.cut, q, h)}
        if progress:           # the low-level pilot is not kept for the Lur'e fits: another regime than the test's
            _say_quality(model)
        if _long(p.n_taps, p.q_memory, q, p.cut, p.target, p.siso):
            return _rational_instead(model, (fresh, fresh_y), p.pulse, p.target.shape[0], p.memory,
                                     progress)
        return model
    raise last


def _choose_excitation(rig, target, limits, seed: int, progress: bool, budget_s: float):
    """``(excitation, probe, pilot, rig seconds spent)``: ``"test-level"`` when the white level would drive an input
    at :data:`LEVEL_GATE` times the drive the target needs or more, else ``"white"``.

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
    if np.max(ratio) >= LEVEL_GATE:
        if progress:
            text = ", ".join(f"{r:.2g} x on {n}" for r, n in zip(ratio, rig.inputs))
            print(f"identify: white noise at the target's response level would drive the rig {text} the drive "
                  f"the target needs (at least {LEVEL_GATE:g} x): identifying at the test's level and "
                  "spectrum instead", file=sys.stderr, flush=True)
        return "test-level", pulse, (u, y), spent
    return "white", pulse, (u, y), spent


def _level_ratio(u, y, rest, want: float):
    """The response RMS (deviation from ``rest``, where the drive is on) over the target's ``want``."""
    on = np.any(np.asarray(u) != 0, axis=1)
    got = float(np.sqrt(np.mean((np.asarray(y)[on] - np.asarray(rest).reshape(1, -1)) ** 2))) if on.any() else 0.0
    return got / want if want > 0 and np.isfinite(got) and got > 0 else None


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
