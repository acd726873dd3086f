"""What both identifications from the target (:mod:`.auto`, :mod:`.test_level`) share: the band, the probe's
pulse response and the memory it measures, the white level, the FIR length the record supports, the rational
model for a long memory, and the level checks.
"""

from __future__ import annotations

import sys

import numpy as np

from ..errors import DivergenceError, DfidConfigError, ExcitationError, StepError
from .excitation import band_limited_noise
from .linearize import numeric_linearization

__all__ = ["target_band_hz", "check_excitation_level", "input_scale", "LEVEL_RANGE", "identification_budget_s",
           "BUDGET_PER_INPUT_S", "PROBE_SHARE"]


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
_NPERSEG = 2048


def _welch_segment(n: int) -> int:
    """Welch segment for a record of ``n`` samples: a quarter of it (64 to :data:`_NPERSEG`), never longer than
    the record (a short target at a coarse step has records of a few dozen samples)."""
    return int(max(1, min(_NPERSEG, max(64, n // 4), n)))


def _capped(q: int, cap: int, duration_s: float, h: float, rational: bool = False) -> int:
    if q > cap:
        print(f"identify: the pulse response lasts {q * h:.3g} s but {duration_s:g} s of excitation support an FIR "
              f"of {cap * h:.3g} s at most: using {cap} taps (the model misses the tail; " +
              ("a rational model, which does not need the whole pulse response, is fitted on the same records "
               "and used if it predicts the fresh record better)" if rational else "a longer duration_s helps)"),
              file=sys.stderr, flush=True)
        return cap
    return q


def _siso(rig) -> bool:
    """One input and one output: the rational model and the pilot's coherence check are for these only."""
    return len(rig.inputs) == 1 and len(rig.outputs) == 1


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


def _cap(seconds: float, h: float, m_n: int) -> int:
    """The longest FIR ``seconds`` of excitation support: four samples per unknown (M·Q per output)."""
    return max(64, int(seconds / h) // (4 * m_n))


def _say_quality(model) -> None:
    per = model.info.get("fresh_per_output_db")
    if per is None:
        return
    text = ", ".join(f"{n} {v:.1f} dB" for n, v in zip(model.outputs, per))
    print(f"identify: the model predicts the fresh validation record to {model.quality['fresh']:.1f} dB NEE "
          f"({text})", file=sys.stderr, flush=True)
