"""One call from a rig to a LinearModel: excite, measure, fit, rate."""

from __future__ import annotations

import sys
import time

import numpy as np

from ..errors import DfidConfigError, ExcitationError, StepError
from ..metrics import nee_db
from .excitation import band_limited_noise
from .fir import _check_n_taps, lms_fir, ls_fir
from .frf import estimate_frf, estimate_frf_mimo, frf_to_fir, warn_low_coherence
from .linearize import numeric_linearization
from .model import LinearModel

__all__ = ["identify", "model_quality", "ExcitationError", "METHODS"]

#: The identification method names accepted by :func:`identify` (the one registry of the choices).
METHODS = ("lms", "ls", "h1", "h2", "hv", "linearize")


def model_quality(model: LinearModel, rig, drive) -> float:
    """NEE [dB] of the model's prediction against the rig's response to ``drive``.

    Both are taken as deviations from the rig's zero-drive response, so the operating point does
    not flatter the figure.
    """
    drive = np.asarray(drive, dtype=np.float64)
    drive = drive[:, None] if drive.ndim == 1 else drive
    measured = rig.play(drive) - rig.play(np.zeros_like(drive))
    return nee_db(measured - model.predict(drive, deviation=True), measured)


def _play_excitation(rig, u, rms, baseline=None):
    """(response deviation, zero-drive response); the zero-drive test is played only once per length."""
    try:
        if baseline is None or baseline.shape[0] != u.shape[0]:
            baseline = rig.play(np.zeros_like(u))
        return rig.play(u) - baseline, baseline
    except StepError as exc:
        level = f"rms {rms:g} per input" if np.ndim(rms) == 0 else f"rms {rms} for inputs"
        raise ExcitationError(
            f"the identification excitation ({level} {list(rig.inputs)}) made the rig fail "
            f"at row {exc.step} (t = {exc.time:g} s): {exc}. Lower the rms.") from exc


def identify(rig, method: str = "lms", *, excitation=None, band_hz=(0.0, 40.0), rms: float | None = None,
             duration_s: float = 60.0, seed: int = 0, n_taps: int = 1000, epochs: int = 100,
             mu_n: float = 0.5, nperseg: int = 8192, tail_s: float | None = None,
             coherence_threshold: float = 0.75, validate: bool = True, validate_s: float | None = None,
             rest=None, progress: bool = False, fresh_excitation=None) -> LinearModel:
    """Identify a linear FIR model (P x M bank) of a rig.

    Parameters
    ----------
    rig : Rig
        Any rig; with M > 1 inputs all are excited at once with uncorrelated noise (MIMO LS,
        multichannel LMS or MIMO H1).
    method : {"lms", "ls", "h1", "h2", "hv", "linearize"}
        Normalized-LMS FIR, least-squares FIR, an FRF estimate turned into an FIR, or the numeric
        small-signal pulse response (the choices are :data:`METHODS`).
    excitation : array_like, shape (K,) or (K, M), optional
        Drive to identify from. Default: band-limited noise of ``duration_s``, ``band_hz``, ``rms``
        and ``seed`` with a silent tail of ``n_taps`` samples.
    rms : float or sequence of float
        Excitation RMS per input (input units); required unless ``excitation`` is given.
    n_taps, epochs, mu_n
        FIR length and LMS settings (:func:`~dfid_fmi.identify.lms_fir`).
    nperseg : int
        Welch segment length for the FRF methods.
    coherence_threshold : float
        FRF methods warn (:class:`CoherenceWarning`) where the coherence inside the band is lower.
    validate : bool
        Also rate the model on a fresh excitation (same settings, ``seed + 1``).
    validate_s : float, optional
        Length of that fresh excitation [s] (default ``duration_s``).
    rest : array_like (P,), optional
        The rig's output at rest, when it is known to stay there under a zero drive (e.g. from
        :func:`numeric_linearization`'s ``info["at_rest"]``): the zero-drive tests are then not
        played (less rig time); by default they are.
    progress : bool
        Print progress to stderr.
    fresh_excitation : array_like, shape (K2,) or (K2, M), optional
        The fresh drive to rate the model on (``quality["fresh"]``), e.g. with an ``excitation`` given
        (which otherwise gets no fresh rating).

    Returns
    -------
    LinearModel
        With ``quality["identification"]`` (and ``quality["fresh"]``) NEE in dB. Taps (Q, P, M);
        ``learning_curve_db`` (LMS) is (epochs,) for one output and (epochs, P) for several.

    Raises
    ------
    DfidConfigError
        A setting is invalid (method, rms, band, excitation shape, n_taps ...); the message names it.
    ExcitationError
        The excitation made the rig fail.
    """
    method = _check_method(method, len(rig.inputs))
    rms_arr = _rms_per_input(rms, len(rig.inputs))
    t0 = time.perf_counter()
    info = {"method": method, "n_taps": int(n_taps), "step_size": rig.step_size}
    if method == "linearize":
        model = numeric_linearization(rig, n_taps=n_taps, amplitude=None if rms_arr is None else 1e-3 * rms_arr)
        model.info.update(info)
    else:
        make = _noise_maker(rig, rms_arr, band_hz, duration_s, n_taps, tail_s)
        u = _drive(rig, excitation, make, info, rms_arr=rms_arr, band_hz=band_hz, duration_s=duration_s,
                   seed=seed)
        fresh = None if fresh_excitation is None else _as_drive(fresh_excitation, rig.inputs, "fresh_excitation")
        if validate and excitation is None and fresh is None:
            fresh = make(seed + 1) if validate_s is None else _noise_maker(
                rig, rms_arr, band_hz, validate_s, n_taps, tail_s)(seed + 1)
        model = _identify_from_record(rig, method, u, info, n_taps=n_taps, epochs=epochs, mu_n=mu_n,
                                      nperseg=nperseg, coherence_threshold=coherence_threshold, progress=progress,
                                      fresh=fresh, rest=rest)
    model.info["wall_s"] = round(time.perf_counter() - t0, 3)
    return model


def _identify_from_record(rig, method, u, info, *, n_taps, epochs, mu_n, nperseg, coherence_threshold, progress,
                          fresh=None, rest=None) -> LinearModel:
    """Play ``u``, fit the taps by ``method`` and rate the model (also on the ``fresh`` drive, if any)."""
    _check_n_taps(n_taps, u.shape[0])
    if progress:
        rms_text = ", ".join(f"{r:.4g}" for r in np.atleast_1d(np.asarray(info["rms"], dtype=np.float64)))
        print(f"identify: playing {u.shape[0]} samples of excitation (rms {rms_text})",
              file=sys.stderr, flush=True)
    known = None if rest is None else np.broadcast_to(np.asarray(rest, dtype=np.float64), (u.shape[0], len(rig.outputs)))
    y, baseline = _play_excitation(rig, u, info["rms"], known)
    taps, extras = _fit(rig, method, u, y, n_taps=n_taps, epochs=epochs, mu_n=mu_n, nperseg=nperseg,
                        coherence_threshold=coherence_threshold, progress=progress, info=info)
    model = _rated_model(rig, method, taps, u, y, baseline, info, extras)
    if fresh is not None:
        base2 = baseline if rest is None else np.broadcast_to(baseline[0], (fresh.shape[0], baseline.shape[1]))
        y2, _ = _play_excitation(rig, fresh, info["rms"], base2)
        e2 = y2 - model.predict(fresh, deviation=True)
        model.quality["fresh"] = nee_db(e2, y2)
        model.info["fresh_per_output_db"] = [nee_db(e2[:, j], y2[:, j]) for j in range(y2.shape[1])]
    return model


def _as_drive(x, inputs, field: str) -> np.ndarray:
    """``x`` as a (K, M) float drive for a rig with ``inputs``; a wrong shape is refused naming ``field``."""
    x = np.asarray(x, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    if x.ndim != 2 or x.shape[1] != len(inputs):
        raise DfidConfigError(f"the {field} has shape {x.shape} but the rig has inputs {list(inputs)}: "
                              f"pass (K,) or (K, {len(inputs)})", field=field)
    return x


def _check_method(method, n_in: int) -> str:
    """The method name, lower case, if it is one of :data:`METHODS` and fits a rig of ``n_in`` inputs."""
    name = method.lower() if isinstance(method, str) else method
    if name not in METHODS:
        raise DfidConfigError(f"unknown identification method {method!r}; choose one of {list(METHODS)}",
                              field="method")
    if n_in > 1 and name in ("h2", "hv"):
        raise DfidConfigError(f"method {name} is single-input only; use h1 (MIMO H1), ls or lms for {n_in} inputs",
                              field="method")
    return name


def _rms_per_input(rms, n_in: int):
    """``rms`` broadcast to one positive level per input, or None."""
    if rms is None:
        return None
    try:
        levels = np.broadcast_to(np.asarray(rms, dtype=np.float64), (n_in,))
    except (TypeError, ValueError):
        raise DfidConfigError(f"rms must be one number or one per input ({n_in}), got {rms!r}", field="rms") from None
    if not np.all(np.isfinite(levels) & (levels > 0)):
        raise DfidConfigError(f"rms must be positive and finite (input units), got {rms!r}", field="rms")
    return levels


def _per_input(levels, n_in: int):
    """A JSON value for ``info``: one float for one input, a list for several."""
    return float(levels[0]) if n_in == 1 else [float(r) for r in levels]


def _noise_maker(rig, rms_arr, band_hz, duration_s, n_taps, tail_s):
    """``make(seed)``: the default excitation, band-limited noise at ``rms_arr`` per input."""
    h, n_in = rig.step_size, len(rig.inputs)

    def make(seed_):
        if rms_arr is None:
            raise DfidConfigError("pass rms (excitation RMS in input units) or an excitation array", field="rms")
        u_ = band_limited_noise(duration_s, h, band_hz, 1.0, seed=seed_, n_channels=n_in,
                                tail_s=(n_taps * h if tail_s is None else tail_s))
        return u_ * rms_arr

    return make


def _drive(rig, excitation, make, info, *, rms_arr, band_hz, duration_s, seed):
    """The identification drive (K, M): ``excitation`` if given, else ``make(seed)``; recorded in ``info``."""
    n_in = len(rig.inputs)
    if excitation is None:
        u = make(seed)
        info.update(excitation="band_limited_noise", band_hz=[float(b) for b in band_hz],
                    rms=_per_input(rms_arr, n_in), duration_s=float(duration_s), seed=int(seed))
        return u
    u = _as_drive(excitation, rig.inputs, "excitation")
    info.update(excitation="given", rms=_per_input(np.sqrt(np.mean(u ** 2, axis=0)), n_in))
    return u


def _fit(rig, method, u, y, *, n_taps, epochs, mu_n, nperseg, coherence_threshold, progress, info):
    """Taps (Q, P, M) by ``method`` and its by-products (keyword arguments of LinearModel)."""
    extras = dict(learning_curve_db=None, frequencies_hz=None, frf=None, coherence=None)
    if method == "lms":
        taps, curve = lms_fir(u, y, n_taps=n_taps, epochs=epochs, mu_n=mu_n, progress=progress)
        info.update(epochs=int(epochs), mu_n=float(mu_n))
        extras["learning_curve_db"] = curve[:, 0] if curve.shape[1] == 1 else curve
    elif method == "ls":
        taps = ls_fir(u, y, n_taps=n_taps)
    else:
        taps, frf_extras = _fit_frf(rig, method, u, y, n_taps=n_taps, nperseg=nperseg,
                                    coherence_threshold=coherence_threshold, info=info)
        extras.update(frf_extras)
    return taps, extras


def _fit_frf(rig, method, u, y, *, n_taps, nperseg, coherence_threshold, info):
    """FIR from an H1/H2/Hv estimate, warning where the coherence in the band is low."""
    fs = 1.0 / rig.step_size
    band = info.get("band_hz", (0.0, fs / 2))
    # the warning points at the caller of identify():
    # warn_low_coherence <- _fit_frf <- _fit <- _identify_from_record <- identify <- caller
    where = dict(threshold=coherence_threshold, stacklevel=6)
    if len(rig.inputs) == 1:
        f, hf, c = estimate_frf(u, y, fs, estimator=method, nperseg=nperseg)
        hf, c = hf[:, :, None], c[:, :, None]
        warn_low_coherence(f, c[:, :, 0], band, what=f"{rig.outputs} / {rig.inputs[0]}", **where)
    else:
        f, hf, c, mult = estimate_frf_mimo(u, y, fs, nperseg=nperseg)
        warn_low_coherence(f, mult, band, what=f"{rig.outputs} (multiple coherence)", **where)
        info["multiple_coherence_min_in_band"] = float(mult[(f > 0) & (f <= band[1])].min())
    taps = frf_to_fir(f, hf, n_taps, fs, band_hz=band)
    info.update(nperseg=int(nperseg), window="hann", noverlap=int(nperseg) // 2)
    return taps, dict(frequencies_hz=f, frf=hf, coherence=c)


def _rated_model(rig, method, taps, u, y, baseline, info, extras) -> LinearModel:
    """The LinearModel with its NEE on the identification record, which it keeps in ``data``."""
    rest = baseline[0]   # the output at rest (row 0 of the zero-drive test)
    model = LinearModel(taps=taps, step_size=rig.step_size, inputs=rig.inputs, outputs=rig.outputs,
                        method=method, operating_point=rest, info=info, **extras)
    predicted = model.predict(u, deviation=True)
    model.quality["identification"] = nee_db(y - predicted, y)
    info["unexplained_mean"], info["unexplained_mean_db"] = _unexplained_mean(y, predicted, taps.shape[0])
    model.data = (u, y + rest)   # the identification record (absolute response), saved with the model
    return model


def _unexplained_mean(y, predicted, n_taps: int) -> tuple[list, list]:
    """Per output, the mean of the response the linear model does not predict, mean(y − ŷ) [output units],
    and its size re the response's dynamic RMS, 20 log10(|mean(y − ŷ)| / std(y)) [dB], past the FIR's first
    ``n_taps`` rows (its start-up).

    A rectifying plant (an asymmetric damper that jacks, a pad quarter car) moves its mean under a
    zero-mean excitation, which no linear model predicts: on the zoo's rectifying plants −2 to −17 dB, on
    the half and full cars (springs with a quadratic term about the static deflection) −19 to −25 dB, on the
    zoo's other plants −35 dB and below. :class:`~dfid_fmi.iterate.AdaptiveInverseFRF` can use it
    (``mean_gate_db``).
    """
    start = min(int(n_taps), y.shape[0] // 2)
    y, miss = y[start:], (y - predicted)[start:]
    rms = np.std(y, axis=0)
    means, dbs = [], []
    for p in range(y.shape[1]):
        mean = float(np.mean(miss[:, p]))
        ratio = abs(mean) / rms[p] if rms[p] > 0 else 0.0
        means.append(mean)
        dbs.append(round(max(float(20.0 * np.log10(ratio)), -300.0), 2) if ratio > 0 else -300.0)
    return means, dbs
