"""A plain-RPC reference loop: the drive file iteration a test engineer sets up by hand on an MTS
RPC-class system. A yardstick for the project's laws (``benchmarks/bench_zoo.py``), not a law users
need: it is not registered in :data:`dfid_fmi.iterate.LAWS`.

Identification (:func:`identify_plain_rpc`), within the rig time of the project's default
identification (:func:`default_budget_s`: ``IdentificationSpec().budget_s``, 60 s per input; every sample
played counted):

1. level bursts: short white bursts in the target's band (:func:`~dfid_fmi.identify.auto.target_band_hz`),
   from a tiny level up, each rescaled by the response RMS it measured, until the response RMS is within
   a factor of 2 of the pilot's (``pilot_level`` × the target's dynamic RMS, −12 dB by default);
2. a low-level white pilot in the band at that level, and its H1 (Welch);
3. an excitation shaped like the drive the target needs: the drive spectral matrix
   ``S_dd = H⁺ S_tt H⁺ᴴ`` through the pilot's H1 (Tikhonov-regularized inverse H⁺), one independent
   random-phase channel per input with that input's drive PSD (its diagonal; floored at ``floor_db``
   below its peak inside the band, so every frequency of the band is measured), scaled so that the
   pilot's H1 predicts the target's dynamic RMS, faded in and out, projected onto the drive limits (and the
   rig's declared input ranges);
   it takes the rig time the bursts and the pilot left;
4. ``H1 = S_yu S_uu⁻¹`` from that record (Welch, Hann, 50 % overlap, segments as long as the record
   affords with ``min_averages`` averages, lengthened towards four times the plant's memory, as its
   H1's impulse response shows it, while at least three averages remain). The model is a
   :class:`~dfid_fmi.identify.LinearModel` whose ``frf``/``frequencies_hz`` are the measured H1 on the Welch
   grid (``coherence``: the ordinary coherence) and whose taps are the causal half of H1's impulse response
   inside the band (for predictions only).

Update (:class:`PlainRPC`): ``u_{k+1} = u_k + β · H⁺ e_k`` with ``H⁺ = (HᴴH + λ σ²_max I)⁻¹ Hᴴ`` per line of
the model's H1 grid inside the band (λ relative to the largest singular value squared over the band), zero
outside it, as an RPC system forms its inverse at its frame size; the inverse's two-sided impulse response
(one frame, N0 points: negative lags in its second half) is applied to the error by FFT convolution
zero-padded to K + N0 (no wrap-around). The loop (:func:`~dfid_fmi.iterate.run_dfid`) plays the zero drive
first, so the first drive is ``β H⁺ (target − response at rest)``.

:func:`plain_rpc` identifies and iterates; :class:`RecordingRig` counts the plays, the rig time and the
drives' peaks against the limits.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np
from scipy import fft as sfft
from scipy import signal

from ..errors import DfidConfigError, StepError
from ..identify.excitation import band_limited_noise, check_band, fade_and_scale
from ..identify.frf import estimate_frf_mimo, frf_to_fir
from ..identify.model import LinearModel
from ..iterate.base import UpdateLaw, check_step
from ..iterate.inverse_frf import tikhonov_inverse

__all__ = ["PlainRPC", "PlainRPCIdentification", "PlainRPCResult", "RecordingRig", "default_budget_s",
           "identify_plain_rpc", "plain_rpc", "welch_segment"]

#: the pilot's response RMS over the target's dynamic RMS (-12 dB: "low level")
PILOT_LEVEL = 0.25
#: fade in/out of the pilot and the excitation [s]
FADE_S = 0.5


# --------------------------------------------------------------------------- the rig proxy

class RecordingRig:
    """A rig proxy that counts the plays and samples played and records every drive's peak against ``limits``.

    ``peak_ratio``: the largest :meth:`~dfid_fmi.iterate.DriveLimits.peak_ratio` of any drive played (<= 1:
    inside the limits), None without amplitude or bound limits. ``rig_time_s``: samples played × step.
    """

    def __init__(self, rig, limits=None):
        self.rig, self.limits = rig, limits
        self.plays, self.samples = 0, 0
        self.peak_ratio = None

    def __getattr__(self, name):
        return getattr(self.rig, name)

    @property
    def rig_time_s(self) -> float:
        return self.samples * self.rig.step_size

    def play(self, drive, *args, **kwargs):
        self.plays += 1
        self.samples += int(np.shape(drive)[0])
        if self.limits is not None and (self.limits.amplitude is not None or self.limits.bounds is not None):
            ratio = float(np.max(self.limits.peak_ratio(drive, self.rig.inputs)))
            self.peak_ratio = ratio if self.peak_ratio is None else max(self.peak_ratio, ratio)
        return self.rig.play(drive, *args, **kwargs)


# --------------------------------------------------------------------------- spectra

def welch_segment(n: int, *, min_averages: int = 8, memory: int | None = None) -> int:
    """Welch segment (even, samples) for a record of ``n`` samples, Hann, 50 % overlap.

    As long as the record affords with ``min_averages`` averages (``2n/nperseg − 1``); lengthened to
    four times ``memory`` (samples) when that is longer, as long as three averages remain.
    """
    def longest(averages):
        return max(64, (2 * n // (averages + 1)) // 2 * 2)

    nper = longest(min_averages)
    if memory is not None and 4 * memory > nper:
        nper = max(nper, min(4 * int(memory) // 2 * 2, longest(3)))
    return int(min(nper, n // 2 * 2))


def _h1(u, y, fs: float, nperseg: int):
    """MIMO H1 (F, P, M), the ordinary (F, P, M) and the multiple coherence (F, P) on the Welch grid."""
    return estimate_frf_mimo(u, y, fs, nperseg=nperseg, noverlap=nperseg // 2, window="hann")


def _memory(taps: np.ndarray, floor: float = 1e-2) -> int | None:
    """Samples after which the impulse response's envelope stays below ``floor`` of its peak and above its
    noise (the median of its last quarter × 3), searched in its first three quarters; None when it never does."""
    env = np.max(np.abs(taps.reshape(taps.shape[0], -1)), axis=1)
    n = env.size
    noise = 3.0 * float(np.median(env[3 * n // 4:]))
    level = max(floor * float(env.max()), noise)
    head = env[: 3 * n // 4]
    above = np.nonzero(head > level)[0]
    if above.size == 0 or above[-1] >= head.size - 1:
        return None
    return int(above[-1] + 1)


def _in_band(f, band):
    return (f >= band[0]) & (f <= band[1])


def _smooth_band(f, band):
    """A window inside the band: 1 up to half its upper edge, a half-cosine down to 0 at the edge (an impulse
    response through it rings for a few periods of the edge, not for seconds as through the band's brick wall)."""
    lo, hi = band
    x = np.clip((np.asarray(f) - 0.5 * hi) / (0.5 * hi), 0.0, 1.0)
    return np.where(np.asarray(f) >= lo, 0.5 + 0.5 * np.cos(np.pi * x), 0.0)


def _drive_psd(h, f_h, target_dev, fs: float, nperseg: int, band, epsilon: float, floor_db: float):
    """Per input, the PSD (F, M) of the drive the target needs, ``diag(H⁺ S_tt H⁺ᴴ)``, on the Welch grid ``f_h``."""
    p_n = target_dev.shape[1]
    nper = min(nperseg, target_dev.shape[0] // 2 * 2)
    kw = dict(fs=fs, window="hann", nperseg=nper, noverlap=nper // 2, detrend=False)
    f_t, _ = signal.welch(target_dev[:, 0], **kw)
    s_tt = np.zeros((f_t.size, p_n, p_n), dtype=complex)
    for a in range(p_n):
        for b in range(p_n):
            s_tt[:, a, b] = signal.csd(target_dev[:, a], target_dev[:, b], **kw)[1]
    inside = _in_band(f_h, band) & (f_h > 0)
    inv = np.zeros((f_h.size, h.shape[2], h.shape[1]), dtype=complex)
    inv[inside] = tikhonov_inverse(h[inside], epsilon)
    # the target's cross-spectra on the H1 grid (linear interpolation of each entry)
    s_on = np.empty((f_h.size, p_n, p_n), dtype=complex)
    for a in range(p_n):
        for b in range(p_n):
            s_on[:, a, b] = (np.interp(f_h, f_t, s_tt[:, a, b].real) + 1j * np.interp(f_h, f_t, s_tt[:, a, b].imag))
    s_dd = np.real(np.einsum("fmp,fpq,fnq->fmn", inv, s_on, np.conj(inv)).diagonal(axis1=1, axis2=2))
    s_dd = np.where(inside[:, None], np.maximum(s_dd, 0.0), 0.0)
    peak = s_dd.max(axis=0)
    floor = 10.0 ** (floor_db / 10.0) * peak
    s_dd = np.where(inside[:, None], np.maximum(s_dd, floor[None, :]), 0.0)
    return s_dd


def _random_phase(psd, f_psd, n: int, fs: float, rng) -> np.ndarray:
    """Independent random-phase noise per channel (n, M) whose spectrum follows ``psd`` (F, M) on ``f_psd``."""
    f = np.fft.rfftfreq(n, 1.0 / fs)
    amp = np.sqrt(np.maximum(np.stack([np.interp(f, f_psd, psd[:, m], left=0.0, right=0.0)
                                       for m in range(psd.shape[1])], axis=1), 0.0))
    amp[0] = 0.0                                     # zero mean
    if n % 2 == 0:
        amp[-1] = 0.0                                # no (real-only) Nyquist line
    spec = amp * np.exp(2j * np.pi * rng.random(amp.shape))
    return np.fft.irfft(spec, n=n, axis=0)


def _two_sided(bank: np.ndarray, n_fft: int) -> np.ndarray:
    """The rfft (n_fft grid) of the two-sided impulse response of ``bank`` (F, A, B), a response on the rfft grid
    of N0 = 2 (F − 1) points: its lags N0/2 .. N0 − 1 are negative lags (placed at the end of the n_fft buffer)."""
    n0 = 2 * (bank.shape[0] - 1)
    ir = np.fft.irfft(bank, n=n0, axis=0)
    half = n0 // 2
    g = np.zeros((n_fft,) + bank.shape[1:])
    g[:half] = ir[:half]
    g[n_fft - (n0 - half):] = ir[half:]
    return np.fft.rfft(g, axis=0)


def _apply(kernel_f: np.ndarray, x: np.ndarray, n_fft: int) -> np.ndarray:
    """``x`` (K, B) through a kernel spectrum (F', A, B) from :func:`_two_sided`: (K, A), no wrap-around when
    ``n_fft >= K + N0``."""
    x_f = np.fft.rfft(x, n=n_fft, axis=0)
    return np.fft.irfft(np.einsum("fab,fb->fa", kernel_f, x_f), n=n_fft, axis=0)[:x.shape[0]]


def _nee_db(err, ref) -> float:
    den = float(np.sum(ref * ref))
    return float(10.0 * np.log10(max(float(np.sum(err * err)), 1e-300) / den)) if den > 0 else float("nan")


# --------------------------------------------------------------------------- identification

@dataclass
class PlainRPCIdentification:
    """What :func:`identify_plain_rpc` measured.

    Attributes
    ----------
    model : LinearModel
        H1 of the drive-shaped excitation (taps: its impulse response; ``frf``/``coherence``: the measured H1
        and the multiple coherence on the Welch grid; ``info["band_hz"]``: the target's band).
    rig_time_s : float
        Every sample played (bursts, pilot, excitation) × the step [s].
    plays : int
    peak_ratio : float or None
        The largest drive excursion over the limits of any play (<= 1 inside), None without limits.
    info : dict
        Levels, durations, Welch segments, coherence (JSON-serializable).
    """

    model: LinearModel
    rig_time_s: float
    plays: int
    peak_ratio: float | None
    info: dict = field(default_factory=dict)


def _input_scale(rig, limits) -> np.ndarray:
    """Per input, a scale to start the level bursts from: the limits' amplitude or nearer bound, else the rig's
    declared scale (nominal or range), else 1 input unit."""
    from ..identify.auto import input_scale

    ones = np.ones((2, len(rig.inputs)))
    big = limits.peak_ratio(ones, rig.inputs) if limits is not None else np.zeros(len(rig.inputs))
    small = limits.peak_ratio(-ones, rig.inputs) if limits is not None else np.zeros(len(rig.inputs))
    ratio = np.maximum(big, small)              # 1 / (the nearer limit) per input; 0 where none binds
    return np.array([1.0 / r if r > 0 else input_scale(rig, name)[0] for r, name in zip(ratio, rig.inputs)])


def default_budget_s(rig) -> float:
    """The rig time [s] of the project's default identification of ``rig`` (``IdentificationSpec().budget_s``,
    or its per-input default when the spec leaves it to the identification)."""
    from ..spec import IdentificationSpec

    budget = IdentificationSpec().budget_s
    try:
        from ..identify.auto import identification_budget_s
    except ImportError:
        return float(budget)
    return float(identification_budget_s(len(rig.inputs), budget))


def identify_plain_rpc(rig, target, *, budget_s: float | None = None, limits=None, epsilon: float = 1e-3,
                       pilot_s: float = 10.0, pilot_level: float = PILOT_LEVEL, burst_s: float = 2.0,
                       max_bursts: int = 5, floor_db: float = -30.0, min_averages: int = 8, seed: int = 0,
                       progress: bool = False) -> PlainRPCIdentification:
    """Identify H1 the plain-RPC way (module docstring): level bursts, a white pilot, a drive-shaped excitation.

    Parameters
    ----------
    rig : Rig
    target : array_like (K, P)
        The target (absolute values; its mean is removed for its spectrum and level).
    budget_s : float, optional
        Rig time [s] for every play together (default: the project's default identification's,
        :func:`default_budget_s`: 60 s per input).
    limits : DriveLimits, optional
        Every play is projected onto them (``limits.project``), and onto the input ranges the rig declares
        (:meth:`~dfid_fmi.iterate.DriveLimits.with_declared`).
    epsilon : float
        λ of the Tikhonov inverse of the pilot's H1 (relative to its largest singular value squared in the band).
    pilot_s, pilot_level, burst_s, max_bursts
        The white pilot's length [s] and response level (× the target's dynamic RMS), the level bursts' length
        [s] and their largest number.
    floor_db : float
        Floor of each input's drive PSD below its peak inside the band.
    min_averages : int
        Welch averages the segments keep (see :func:`welch_segment`).
    seed : int
    progress : bool
        One line per stage on stderr.
    """
    from ..identify.auto import target_band_hz

    budget_s = default_budget_s(rig) if budget_s is None else float(budget_s)
    target = np.asarray(target, dtype=np.float64)
    target = target[:, None] if target.ndim == 1 else target
    if target.ndim != 2 or target.shape[1] != len(rig.outputs):
        raise DfidConfigError(f"the target of shape {target.shape} does not fit the rig's outputs {list(rig.outputs)}",
                              field="target")
    h_s = rig.step_size
    band = target_band_hz(target, h_s)
    dev_t = target - target.mean(axis=0)
    want = float(np.sqrt(np.mean(dev_t ** 2)))
    if not budget_s >= max_bursts * burst_s + pilot_s + 10.0:
        raise DfidConfigError(f"plain-rpc: a budget of {budget_s:g} s leaves no 10 s for the drive-shaped excitation "
                              f"after {max_bursts} bursts of {burst_s:g} s and a {pilot_s:g} s pilot", field="budget_s")
    from ..iterate.limits import DriveLimits

    limits = DriveLimits.with_declared(limits, rig)          # the rig's declared input ranges too, as run_dfid does
    st = _Stages(rig, RecordingRig(rig, limits), limits, np.random.default_rng(seed), band, progress)
    # 1. level bursts: from a tiny level up to the pilot's response level
    rest, pilot_rms, bursts = _level_bursts(st, pilot_level * want, burst_s, max_bursts)
    # 2. the white pilot and its H1
    pilot, f_p, h_p, coh_p, nper_p = _white_pilot(st, rest, pilot_rms, pilot_s, min_averages)
    pilot_ratio = float(np.sqrt(np.mean(pilot[1] ** 2))) / (pilot_level * want)
    # 3. the drive-shaped excitation, in the rig time left
    n_x = int(round((budget_s - st.rec.rig_time_s) / h_s))
    x, y_x = _shaped_excitation(st, rest, f_p, h_p, dev_t, want, n_x, nper_p, epsilon, floor_db)
    st.say(f"pilot response {pilot_ratio:.2f} x its level; drive-shaped excitation {n_x * h_s:.3g} s, response rms "
           f"{np.sqrt(np.mean(y_x ** 2)) / want:.2f} x the target's")
    # 4. H1 of the excitation, segments lengthened towards four memories
    info = {"band_hz": list(band), "bursts": bursts, "pilot_rms": pilot_rms.tolist(),
            "pilot_s": pilot[0].shape[0] * h_s, "pilot_nperseg": nper_p, "pilot_response_ratio": pilot_ratio,
            "excitation_s": n_x * h_s, "excitation_rms": np.sqrt(np.mean(x ** 2, axis=0)).tolist(),
            "excitation_response_ratio": float(np.sqrt(np.mean(y_x ** 2)) / want)}
    model = _final_h1(st, rest, x, y_x, min_averages, info,
                      float(np.mean(coh_p[_in_band(f_p, band) & (f_p > 0)])), epsilon, floor_db)
    rec = st.rec
    return PlainRPCIdentification(model=model, rig_time_s=rec.rig_time_s, plays=rec.plays, peak_ratio=rec.peak_ratio,
                                  info=info)


@dataclass
class _Stages:
    """What the stages of :func:`identify_plain_rpc` share: the rig, its recording wrapper, the limits, the random
    generator (drawn from in the stages' order), the band and whether to say each stage."""

    rig: object
    rec: object
    limits: object
    rng: object
    band: tuple
    progress: bool

    def project(self, u):
        limits = self.limits
        return u if limits is None or not limits.active() else limits.project(u, self.rig.inputs, self.rig.step_size)

    def say(self, text):
        if self.progress:
            print(f"plain-rpc identification: {text}", file=sys.stderr, flush=True)


def _level_bursts(st: _Stages, want_pilot: float, burst_s: float, max_bursts: int):
    """``(rest, pilot rms per input, bursts)``: white bursts from a tiny level until the response is within a factor
    2 of ``want_pilot`` (a burst the rig fails on: ten times lower)."""
    rig, h_s = st.rig, st.rig.step_size
    level = 1e-4 * _input_scale(rig, st.limits)
    rest, ratio, played, bursts = None, None, None, []
    for _ in range(max_bursts):
        x = band_limited_noise(burst_s, h_s, st.band, 1.0, seed=st.rng.integers(2 ** 31), n_channels=len(rig.inputs),
                               fade_s=min(0.25, burst_s / 4)) * level
        x = st.project(x)
        try:
            y = st.rec.play(x)
        except StepError:
            bursts.append({"level": level.tolist(), "failed": True})
            level = level / 10.0
            continue
        if rest is None:
            rest = y[0].copy()                 # the drive starts at 0 from rest: row 0 is the rest output
        got = float(np.sqrt(np.mean((y - rest) ** 2)))
        ratio, played = got / want_pilot, level
        bursts.append({"level": level.tolist(), "response_ratio": ratio})
        if 0.5 <= ratio <= 2.0:
            break
        level = level * (1e3 if ratio == 0 else float(np.clip(1.0 / ratio, 1e-4, 1e4)))
    if rest is None or not ratio:
        raise DfidConfigError("plain-rpc: the rig failed or did not respond on every level burst", field="rig")
    pilot_rms = played / ratio
    st.say(f"band {st.band[1]:.3g} Hz, {len(bursts)} level burst(s), pilot rms "
           + ", ".join(f"{r:.4g} {n}" for r, n in zip(pilot_rms, rig.inputs)))
    return rest, pilot_rms, bursts


def _white_pilot(st: _Stages, rest, pilot_rms, pilot_s: float, min_averages: int):
    """``((pilot, response re rest), f, H1, multiple coherence, segment)``: the white pilot and its H1."""
    rig, h_s = st.rig, st.rig.step_size
    pilot = band_limited_noise(pilot_s, h_s, st.band, 1.0, seed=st.rng.integers(2 ** 31), n_channels=len(rig.inputs),
                               fade_s=FADE_S) * pilot_rms
    pilot = st.project(pilot)
    y_p = st.rec.play(pilot) - rest
    nper_p = welch_segment(pilot.shape[0], min_averages=min_averages)
    f_p, h_p, _, coh_p = _h1(pilot, y_p, 1.0 / h_s, nper_p)
    return (pilot, y_p), f_p, h_p, coh_p, nper_p


def _shaped_excitation(st: _Stages, rest, f_p, h_p, dev_t, want: float, n_x: int, nper_p: int, epsilon: float,
                       floor_db: float):
    """``(x, response re rest)``: random-phase noise with the PSD of the drive the target needs through the pilot's
    H1, at the level whose predicted response RMS is the target's."""
    h_s = st.rig.step_size
    fs = 1.0 / h_s
    s_dd = _drive_psd(h_p, f_p, dev_t, fs, nper_p, st.band, epsilon, floor_db)
    x = fade_and_scale(_random_phase(s_dd, f_p, n_x, fs, st.rng), 1.0, h_s, fade_s=FADE_S)
    x *= np.sqrt(np.mean(s_dd, axis=0) / max(float(np.mean(s_dd)), 1e-300))[None, :]   # the inputs' relative levels
    n_p = sfft.next_fast_len(n_x + nper_p, real=True)
    predicted = _apply(_two_sided(h_p * _in_band(f_p, st.band)[:, None, None], n_p), x, n_p)   # the pilot's H1
    x *= want / max(float(np.sqrt(np.mean(predicted ** 2))), 1e-300)
    x = st.project(x)
    return x, st.rec.play(x) - rest


def _final_h1(st: _Stages, rest, x, y_x, min_averages: int, info: dict, pilot_coherence: float, epsilon: float,
              floor_db: float) -> LinearModel:
    """The model: H1 of the excitation, its segments lengthened towards four memories; ``info`` completed."""
    rig, band, h_s = st.rig, st.band, st.rig.step_size
    fs, n_x = 1.0 / h_s, x.shape[0]
    nper = welch_segment(n_x, min_averages=min_averages)
    f, h, ordinary, coh = _h1(x, y_x, fs, nper)
    memory = _memory(np.fft.irfft(h * _smooth_band(f, band)[:, None, None], n=nper, axis=0))
    nper_final = welch_segment(n_x, min_averages=min_averages, memory=nper if memory is None else memory)
    if nper_final != nper:
        nper = nper_final
        f, h, ordinary, coh = _h1(x, y_x, fs, nper)
    inside_all = _in_band(f, band)
    taps = frf_to_fir(f, h * inside_all[:, None, None], nper // 2, fs)   # the causal half, for predictions
    inside = inside_all & (f > 0)
    n_q = sfft.next_fast_len(n_x + nper, real=True)
    fitted = _apply(_two_sided(h * inside_all[:, None, None], n_q), x, n_q)   # H1 (two-sided) on its own record
    info.update({"nperseg": nper, "memory_samples": memory,
                 "multiple_coherence_mean": float(np.mean(coh[inside])) if inside.any() else float("nan"),
                 "pilot_multiple_coherence_mean": pilot_coherence, "epsilon": epsilon, "floor_db": floor_db})
    model = LinearModel(taps=taps, step_size=h_s, inputs=rig.inputs, outputs=rig.outputs, method="h1",
                        operating_point=rest, frequencies_hz=f, frf=h,
                        coherence=ordinary, quality={"identification": _nee_db(y_x - fitted, y_x)},
                        info={"band_hz": list(band), "plain_rpc": info})
    model.data = (x, y_x + rest)
    st.say(f"H1 with {nper} samples per segment ({(2 * n_x // nper) - 1} averages), model NEE on its record "
           f"{model.quality['identification']:.1f} dB, {st.rec.rig_time_s:.1f} s of rig time in {st.rec.plays} plays")
    return model


# --------------------------------------------------------------------------- the update law

class PlainRPC(UpdateLaw):
    """``u += β · H⁺ e`` per frequency inside the band, ``H⁺ = (HᴴH + λ σ²_max I)⁻¹ Hᴴ``, zero outside it.

    ``H`` is the model's FRF on its own rfft grid (:meth:`frf_grid`: a measured H1 on its Welch grid, else the
    taps' FRF); the inverse's two-sided impulse response (one grid length N0) is applied to the error by FFT
    convolution zero-padded to K + N0 (no wrap-around).

    Parameters
    ----------
    step : float
        β (0 < β <= 2).
    epsilon : float
        λ relative to the largest singular value squared of Ĥ over the band (default 1e-3).
    band_hz : (float, float), "model" or None
        The band corrected: ``"model"`` (default) the model's ``info["band_hz"]`` (or ``info["auto"]["band_hz"]``),
        every frequency when it has none; None: every frequency (a measured H1 is noise where it was not
        excited).
    """

    name = "plain-rpc"

    def __init__(self, step=1.0, epsilon: float = 1e-3, band_hz="model"):
        super().__init__()
        self.step = check_step(step, self.name, upper=2.0)
        if not (isinstance(epsilon, (int, float, np.floating)) and np.isfinite(epsilon) and epsilon > 0):
            raise DfidConfigError(f"plain-rpc: epsilon must be > 0, got {epsilon!r}", field="epsilon")
        self.epsilon = float(epsilon)
        self.band_hz = band_hz if band_hz in (None, "model") else check_band(band_hz)

    @staticmethod
    def frf_grid(model):
        """``(f, H)``: the model's FRF on an rfft grid of the model's step (a measured H1 on its Welch grid), or its
        taps' FRF (:meth:`~dfid_fmi.identify.LinearModel.frequency_response`) when ``model.frf`` is on no such grid."""
        f, h = model.frequencies_hz, model.frf
        if f is not None and h is not None and np.ndim(h) == 3 and np.size(f) > 2 and np.shape(h)[0] == np.size(f):
            f = np.asarray(f, dtype=np.float64)
            n0 = 2 * (f.size - 1)
            if np.allclose(f, np.fft.rfftfreq(n0, model.step_size), rtol=1e-9, atol=1e-9 * f[-1]):
                return f, np.asarray(h)
        return model.frequency_response()

    def _setup(self, model, target):
        k = target.shape[0]
        if self.band_hz == "model":
            band = (model.info.get("auto") or {}).get("band_hz") or model.info.get("band_hz")
            band = tuple(float(b) for b in band) if band else None
        else:
            band = self.band_hz
        f, h = self.frf_grid(model)                                          # (F, P, M) on N0 points
        inside = np.ones(f.size, bool) if band is None else _in_band(f, band)
        if not inside.any():
            raise DfidConfigError(f"plain-rpc: no frequency of the model's {f.size}-line grid lies in the band "
                                  f"{band} Hz", field="band_hz")
        inverse = np.zeros((f.size, h.shape[2], h.shape[1]), dtype=complex)  # (F, M, P), zero outside the band
        inverse[inside] = tikhonov_inverse(h[inside], self.epsilon)
        self.n_fft = sfft.next_fast_len(k + 2 * (f.size - 1), real=True)   # >= K + N0: no wrap-around
        self.kernel = _two_sided(inverse, self.n_fft)
        self.band_used_hz = band
        self.frame = 2 * (f.size - 1)

    def correction(self, drive, error):
        return self.step * _apply(self.kernel, np.asarray(error, dtype=np.float64), self.n_fft)

    def describe(self):
        band = getattr(self, "band_used_hz", None)
        return {**super().describe(), "beta": self.step, "epsilon": self.epsilon,
                "band_hz": self.band_hz if self.band_hz in (None, "model") else list(self.band_hz),
                "band_used_hz": None if band is None else [float(b) for b in band],
                "frame": int(getattr(self, "frame", 0)), "fft_points": int(getattr(self, "n_fft", 0))}


# --------------------------------------------------------------------------- identify and iterate

@dataclass
class PlainRPCResult:
    """Outcome of :func:`plain_rpc`: the run, the identification, β, and the tests' drive peak over the limits."""

    result: object
    identification: PlainRPCIdentification
    beta: float
    test_peak_ratio: float | None = None

    @property
    def rig_time_s(self) -> float:
        """The identification's rig time [s]."""
        return self.identification.rig_time_s

    @property
    def peak_ratio(self) -> float | None:
        """The largest drive excursion over the limits of every play, identification and tests (<= 1 inside)."""
        vals = [v for v in (self.identification.peak_ratio, self.test_peak_ratio) if v is not None]
        return max(vals) if vals else None


def plain_rpc(rig, target, *, beta: float = 1.0, limits=None, budget_s: float | None = None, max_iter: int = 15,
              threshold_db: float = -40.0, stop_rule: str = "every", threshold_on: str = "nee_dyn",
              epsilon: float = 1e-3, identification: PlainRPCIdentification | None = None, seed: int = 0,
              progress: bool = False, **run_options) -> PlainRPCResult:
    """Identify (:func:`identify_plain_rpc`, unless ``identification`` is given) and iterate with :class:`PlainRPC`.

    ``limits`` (and the rig's declared input ranges) bound every play, identification and tests; the rest goes to
    :func:`~dfid_fmi.iterate.run_dfid` (``run_options`` too).
    """
    from ..iterate.limits import DriveLimits
    from ..iterate.loop import run_dfid

    limits = DriveLimits.with_declared(limits, rig)
    ident = identification or identify_plain_rpc(rig, target, budget_s=budget_s, limits=limits, epsilon=epsilon,
                                                 seed=seed, progress=progress)
    rec = RecordingRig(rig, limits)
    res = run_dfid(rec, target, PlainRPC(step=beta, epsilon=epsilon), model=ident.model, limits=limits,
                   max_iter=max_iter, threshold_db=threshold_db, stop_rule=stop_rule, threshold_on=threshold_on,
                   progress=progress, **run_options)
    return PlainRPCResult(result=res, identification=ident, beta=float(beta), test_peak_ratio=rec.peak_ratio)
