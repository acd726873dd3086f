"""How a run specification runs: the rig, the model, the loop, and every file of its run folder.

:func:`execute` runs one :class:`~dfid_fmi.spec.RunSpec` into a
:class:`~dfid_fmi.runfolder.RunFolder` (``dfid run``, campaign cases, ``dfid paper``);
:func:`open_rig`, :func:`load_target` and :func:`identify_model` are its steps a campaign or a
benchmark also takes alone. :func:`loop_status` and :func:`run_summary` are the one status
vocabulary and the one ``summary.json`` writer, shared with ``dfid iterate``
(:mod:`dfid_fmi.external`), so every run folder's summary has the same keys.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import DfidConfigError
from .iterate.log import PREDICTED_LIMIT, RESPONSE_LIMIT
from .rig.replay import ReplayRig
from .spec import (GIVEN_LEVEL_BAND_HZ, GIVEN_LEVEL_DURATION_S, GIVEN_LEVEL_N_TAPS, IdentificationSpec, PlantSpec,
                   RunSpec, TargetSpec)

__all__ = ["execute", "RunOutcome", "open_rig", "load_target", "identify_model", "with_noise", "check_target",
           "loop_status", "run_summary", "summary_law", "write_summary", "write_json"]


def _fail(field_: str, message: str):
    raise DfidConfigError(f"{field_}: {message}", field=field_)


# --------------------------------------------------------------------------- the run's steps

def open_rig(plant: PlantSpec, *, check_repeatability: bool = True):
    """An :class:`~dfid_fmi.rig.FmuRig` for a plant spec (a context manager; drive limits are the loop's).

    ``check_repeatability=False`` leaves the probe to the caller (:meth:`~dfid_fmi.rig.FmuRig.check_repeatability`)."""
    from .rig import FmuRig

    kwargs = {"step_size": plant.step_size} if plant.step_size is not None else {}
    return FmuRig(plant.path, inputs=plant.inputs, outputs=plant.outputs, start_values=plant.start or None,
                  check_repeatability=check_repeatability, **kwargs)


def load_target(spec: TargetSpec, rig) -> np.ndarray:
    """The target (K, P) on the rig's time grid, one column per rig output."""
    from .targets import load_target_csv, preset_target

    if spec.file is not None:
        _, d = load_target_csv(spec.file, rig.outputs, rig.step_size, resample=spec.resample)
        return d
    return np.hstack([preset_target(spec.preset, spec.duration_s, rig.step_size, seed=spec.seed + j, **spec.options)
                      for j in range(len(rig.outputs))])


def identify_model(spec: IdentificationSpec, rig, target, *, progress: bool = True, limits=None):
    """The :class:`~dfid_fmi.identify.LinearModel` a spec asks for, on ``rig`` for ``target``.

    A target-derived identification plays nothing beyond ``limits`` (a :class:`~dfid_fmi.iterate.DriveLimits`)
    and the input ranges the rig declares."""
    from .identify import identify
    from .identify.auto import model_for_target

    if spec.from_target:
        return model_for_target(rig, target, method=spec.method, duration_s=spec.duration_s, seed=spec.seed,
                                n_taps=spec.n_taps, progress=progress, budget_s=spec.budget_s, limits=limits,
                                excitation=spec.excitation)
    return identify(rig, spec.method, rms=spec.rms, band_hz=spec.band_hz or GIVEN_LEVEL_BAND_HZ,
                    duration_s=GIVEN_LEVEL_DURATION_S if spec.duration_s is None else spec.duration_s,
                    n_taps=spec.n_taps or GIVEN_LEVEL_N_TAPS, epochs=spec.epochs, mu_n=spec.mu_n, nperseg=spec.nperseg,
                    seed=spec.seed, progress=progress)


@dataclass
class RunOutcome:
    """What :func:`execute` returns: the summary written to ``summary.json``, the result and the model."""

    summary: dict
    result: object
    model: object

    @property
    def status(self) -> str:
        return self.summary["status"]


def execute(spec: RunSpec, out_dir, *, rig=None, model=None, target=None, law=None, drive0=None,
            keep_responses: bool = False, progress: bool = True, resume: bool = False,
            overwrite: bool = False) -> RunOutcome:
    """Run one spec and write every output file into ``out_dir`` (a :class:`~dfid_fmi.runfolder.RunFolder`).

    Before anything is played the folder is checked (writable, room for the planned files, not
    holding another run) and so is the target (finite, plausible, long enough, with dynamic
    content). Every completed test is then on disk before the next is played: ``tests/``, the
    log, the best drive so far, ``state.json``. At the end: ``response.csv``, ``target.csv``,
    ``drive.drv`` (with the FMU's units, when ``drive_format`` asks) and ``summary.json``. A rig
    failure mid-run keeps everything played before it (status ``aborted``); Ctrl-C too (status
    ``interrupted``, then :class:`~dfid_fmi.errors.DfidInterrupted` is raised again).

    Parameters
    ----------
    spec : RunSpec
    out_dir : path
    rig, model, target, law : optional
        Ready objects to use instead of opening / identifying / loading / building them from the
        spec (a campaign shares models between cases; ``dfid paper`` shares rigs, models and
        inverse designs between runs).
    drive0 : ndarray (K, M), optional
        Initial drive (default: ``spec.drive0``'s file, else zeros).
    keep_responses : bool
        Keep every test's drive and response in ``outcome.result``.
    progress : bool
        Progress lines on stderr.
    resume : bool
        Continue the run in ``out_dir`` from its last completed test: the recorded tests are
        replayed (not played again) and the run goes on exactly as if never interrupted.
    overwrite : bool
        Empty ``out_dir`` of another run's files first (else such a folder is refused).

    Raises
    ------
    FolderBusyError
        Another process is writing (or reading) ``out_dir``: its lock names the process.
    """
    from .runfolder import RunFolder

    folder = RunFolder(out_dir)
    with folder.session():          # the folder's lock for the whole run; a refused run leaves no half-made folder
        return _execute(spec, folder, rig=rig, model=model, target=target, law=law, drive0=drive0,
                        keep_responses=keep_responses, progress=progress, resume=resume, overwrite=overwrite)


def _execute(spec, folder, *, rig, model, target, law, drive0, keep_responses, progress, resume, overwrite):
    import contextlib
    import time

    out = folder.path
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        probe = rig is None       # the FMU's repeatability probe plays after the input files are checked
        if probe:
            from .progress import slow_step

            with slow_step(f"run: opening {spec.plant.path.name}", enabled=progress):
                rig = stack.enter_context(open_rig(spec.plant, check_repeatability=False))
        if target is None:
            target = load_target(spec.target, rig)
        check_target(target, rig.outputs, rig.step_size, where=spec.target.file or f"preset {spec.target.preset}")
        from .memory import check_run_memory

        check_run_memory(target.shape[0], len(rig.inputs), len(rig.outputs), progress=progress,
                         where=str(spec.target.file or f"preset {spec.target.preset}"),
                         kept_tests=spec.stop.max_iter + 1 if keep_responses else 0)
        shifts = spec.target_shifts(rig.outputs, target.shape[0])
        if np.any(shifts):
            from .alignment import shift_target

            target = shift_target(target, shifts)
        if drive0 is None and spec.drive0 is not None:
            drive0 = _read_drive0(spec.drive0, rig, target.shape[0])
        given = _given_model(spec, rig) if model is None and not resume else None
        if probe:
            with slow_step(f"run: checking that {spec.plant.path.name} plays repeatably", enabled=progress):
                rig.check_repeatability()
        done = folder.claim(_fingerprint(spec, target, drive0, model, law), spec.to_dict(), resume=resume,
                            overwrite=overwrite)
        folder.check_space(_planned_bytes(spec, target, rig))
        _write_target(out, rig, target)
        rig = with_noise(spec, rig, target)
        if model is None and done:
            model = folder.saved_model()
        if model is None:
            model = given if given is not None else _model_for(spec, rig, target, progress)
        model.save(out / "model.npz")
        law = law or spec.law.make(rig=rig, model=model)
        if hasattr(law, "progress"):   # a law with slow offline steps says them (lure-model)
            law.progress = progress
        play_rig = rig
        if done:
            drives, responses = folder.recorded(done)
            play_rig = ReplayRig(rig, drives, responses, plays_after=folder.state.get("rig_plays"))
            if progress:
                print(f"resuming {out}: replaying {done} recorded test(s), then playing from test {done} on",
                      file=sys.stderr, flush=True)
        lag = {}
        result, status, error = _iterate(spec, play_rig, target, law, model, drive0, folder, keep_responses,
                                         progress, counter=rig, lag=lag)
    _write_outputs(spec, result, out)
    summary = run_summary(result, law=spec.law.name, model=model, stop=spec.stop, status=status, error=error,
                          wall_s=time.perf_counter() - t0, fmu=spec.plant.path, ramp=spec.ramp,
                          target_shift=spec.target_shift, target_lag=lag, replayed=play_rig)
    write_summary(folder, summary)
    outcome = RunOutcome(summary=summary, result=result, model=model)
    if status == "interrupted":
        from .errors import DfidInterrupted

        raise DfidInterrupted(f"{error}; best drive in {out / 'drive.csv'} — dfid run --resume {out} continues",
                              outcome)
    return outcome


def check_target(target, outputs, step_size: float, *, where: str = "the target") -> None:
    """Refuse a target no run can replay: too short, implausible values, or no dynamic content.

    Raises
    ------
    DfidConfigError
        Naming the file (``where``) and the channel.
    """
    target = np.asarray(target, dtype=np.float64)
    if target.ndim != 2 or target.shape[0] < _MIN_TARGET_ROWS:
        _fail("target", f"{where}: {target.shape[0] if target.ndim else 0} row(s); a DFID target needs at least "
                        f"{_MIN_TARGET_ROWS} samples ({_MIN_TARGET_ROWS * step_size:g} s at {step_size:g} s)")
    for j, name in enumerate(outputs):
        col = target[:, j]
        if not np.all(np.isfinite(col)):
            _fail("target", f"{where}: channel {name!r} holds NaN/inf (first at row {int(np.argmax(~np.isfinite(col)))})")
        peak = float(np.max(np.abs(col)))
        if peak > _MAX_PLAUSIBLE:
            _fail("target", f"{where}: channel {name!r} reaches {peak:.3g}, not a plausible measurement in any unit")
        dyn = float(np.std(col))
        if not dyn > 1e-9 * max(abs(float(np.mean(col))), 1e-300):
            _fail("target", f"{where}: channel {name!r} has no dynamic content (constant {float(np.mean(col)):.6g}): "
                            "there is nothing to replay")


_MIN_TARGET_ROWS = 64
_MAX_PLAUSIBLE = 1e12


def _read_drive0(path, rig, k: int) -> np.ndarray:
    from .io import read_timeseries

    _, data, _ = read_timeseries(path, channels=rig.inputs, step_size=rig.step_size)
    if data.shape[0] != k:
        _fail("drive0", f"{path} has {data.shape[0]} rows but the target has {k}")
    return data


def _fingerprint(spec, target, drive0, model, law) -> str:
    """Digest of what determines a run: its spec, the FMU and model files, the target, drive0, a given model/law."""
    from .runfolder import digest

    parts = [spec.to_dict(), spec.plant.path, target]
    if spec.model is not None:
        parts.append(Path(spec.model))
    if drive0 is not None:
        parts.append(np.asarray(drive0, dtype=np.float64))
    if model is not None:
        parts += [np.asarray(model.taps), np.asarray(model.operating_point)]
    if law is not None:
        parts.append(law.describe())
    return digest(*parts)


def _planned_bytes(spec, target, rig) -> int:
    """Bytes a run may write: every test's drive and response, the CSVs, the model, with a margin."""
    k = target.shape[0]
    m, p = len(rig.inputs), len(rig.outputs)
    per_test = k * (m + p) * 8
    csv = k * (m + p + 2) * 26 * 2
    return int(1.5 * ((spec.stop.max_iter + 1) * per_test + csv) + 1e6)


def _write_target(out, rig, target) -> None:
    from .progress import slow_step
    from .io import write_timeseries_csv

    with slow_step(f"writing {out / 'target.csv'} ({target.shape[0]:,} rows)"):   # a long target takes a while
        write_timeseries_csv(out / "target.csv", rig.time(target.shape[0]), target, rig.outputs)


def with_noise(spec: RunSpec, rig, target):
    """The rig with the spec's seeded sensor noise (``noise_db`` re the target's dynamic RMS), or the rig."""
    if spec.noise_db is None:
        return rig
    from .rig import NoisyRig

    ref = np.sqrt(np.mean((target - target.mean(axis=0)) ** 2, axis=0))
    return NoisyRig(rig, snr_db=spec.noise_db, reference_rms=ref, seed=spec.noise_seed)


def _given_model(spec, rig):
    """The model file the spec names (``--model``), loaded and checked against the rig; None without one."""
    if spec.model is None:
        return None
    from .identify import LinearModel
    from .iterate.loop import check_model

    model = LinearModel.load(spec.model)
    check_model(model, rig)
    return model


def _model_for(spec, rig, target, progress):
    if spec.model is not None:
        return _given_model(spec, rig)
    from .progress import slow_step

    with slow_step("identify: identifying the rig's linear model from the target (--model FILE skips it)",
                   enabled=progress):
        model = identify_model(spec.identification, rig, target, progress=progress, limits=spec.plant.drive_limits())
    fresh = model.quality.get("fresh")
    if progress and fresh is not None and fresh > -10.0:
        from .progress import say

        say(f"identify: the linear model predicts fresh data to only {fresh:.1f} dB NEE ({_why_poor(model)}): "
              f"the {spec.law.name} law will lean on "
              "the tests it plays" + (" (its secant update refines the model after every test)"
                                      if spec.law.name == "adaptive-frf" else
                                      " (it tries a Lur'e model of the nonlinearity first, and its secant stage "
                                      "refines the linear model after every test)" if spec.law.name == "lure-model"
                                      else "; adaptive-frf, which refines the model after every test, usually needs "
                                      "fewer") + "; expect more tests than on a well-modelled plant")
    if progress:
        _say_rectifying(spec, model)
    return model


def _why_poor(model) -> str:
    """Why a linear model predicts fresh data poorly, as far as the identification checked: a plant is called
    far from linear only when the FIR covers the measured memory or a rational model did no better."""
    auto = model.info.get("auto") or {}
    memory, rational = auto.get("memory") or {}, auto.get("rational")
    if memory and not memory.get("fir_covers_memory", True) and rational is None:
        return (f"its FIR of {memory['fir_s']:.3g} s is shorter than the plant's memory"
                + (f" of about {memory['memory_s']:.3g} s" if memory.get("memory_s") else "")
                + ": the plant may still be linear; a longer identification (budget_s, duration_s) helps")
    checked = (" and a rational model did no better" if rational is not None else
               " and its FIR covers the plant's measured memory" if memory else "")
    return (f"the plant is far from linear at this level, or the excitation does not reach it{checked}")


#: |mean(y − ŷ)| re the response's RMS [dB] above which the identification's message names an output
_RECTIFYING_DB = -26.0


def _say_rectifying(spec, model) -> None:
    """Name the outputs whose mean under the excitation the linear model does not explain (a rectifying plant)."""
    unexplained = model.info.get("unexplained_mean_db") or []
    gate = spec.law.options.get("mean_gate_db") if spec.law.name == "adaptive-frf" else None
    shown = [(name, db) for name, db in zip(model.outputs, unexplained) if db > (_RECTIFYING_DB if gate is None else gate)]
    if not shown:
        return
    where = ", ".join(f"{name} by {db:.1f} dB re its RMS" for name, db in shown)
    what = ("adaptive-frf's first step leaves the target's mean there to the tests where the target's mean lies "
            "in the direction the plant pushes it (mean_gate_db)" if gate is not None else
            "a first step that corrects the target's mean through the model's static gain may overshoot it "
            "(adaptive-frf's mean_gate_db leaves it to the tests; see README)")
    if spec.law.name == "lure-model":
        what = ("lure-model's Lur'e model makes such a mean from the motion, and it is used when it predicts the "
                "identification record 10 dB better than the linear model; otherwise " + what)
    from .progress import say

    say(f"identify: under the excitation the response's mean is off the linear model's prediction on {where}: "
        f"the plant likely rectifies (an asymmetric damper, jacking) and makes part of its mean from the motion; "
        f"{what}")


#: the response of the test a lag is estimated from has at least this dynamic RMS re the target's
_LAG_MIN_LEVEL = 0.1


def _check_lag(target, response, outputs, test: int, lag: dict, progress: bool) -> None:
    """Estimate the target's lag from the first test with a dynamic response (into ``lag``); say it on stderr."""
    from .alignment import estimate_lag

    dyn = lambda x: float(np.sqrt(np.mean((x - x.mean(axis=0)) ** 2)))   # noqa: E731
    if dyn(response) < _LAG_MIN_LEVEL * dyn(target):
        return                               # the rig at rest (a zero first drive): nothing to time
    found = estimate_lag(target, response, outputs)
    lag.update(test=test, overall=found["overall"], message=found["message"],
               channels={name: c["lag"] for name, c in found["channels"].items()},
               nee_db={name: c["nee_db"] for name, c in found["channels"].items()})
    if progress and found["message"]:
        print(f"alignment (test {test}): {found['message']}", file=sys.stderr, flush=True)


def _iterate(spec, rig, target, law, model, drive0, folder, keep_responses, progress, counter=None, lag=None):
    from .errors import DfidAborted, DfidInterrupted
    from .iterate import run_dfid

    time_ = rig.time(target.shape[0])

    done = folder.state.get("completed_tests", 0)
    lag = {} if lag is None else lag

    def on_test(it, drive, response, best):
        if not lag:
            _check_lag(target, response, rig.outputs, it, lag, progress)
        if it < done:
            return                           # a replayed test: on disk and in the state already
        folder.commit(it, drive, response, best, time=time_, inputs=rig.inputs, outputs=rig.outputs,
                      plays=getattr(counter, "plays", None))

    try:
        result = run_dfid(rig, target, law, model=model, drive0=drive0, stop=spec.stop, rollback=spec.rollback,
                          slices=list(spec.slices) or None, limits=spec.plant.drive_limits(),
                          damage_exponent=spec.damage_exponent, keep_responses=keep_responses,
                          log_path=folder.path / "log.csv", progress=progress, abort=spec.response_limits(),
                          on_test=on_test, ramp=spec.ramp, srs_damping=spec.srs_damping)
    except DfidInterrupted as exc:
        if exc.result is None:
            folder.finish("interrupted")
            raise DfidInterrupted(f"{exc} — nothing to keep; dfid run --resume {folder.path} starts it again",
                                  None) from None
        return exc.result, "interrupted", str(exc)
    except DfidAborted as exc:
        return exc.result, "aborted", str(exc)
    return (result, *loop_status(result))


def loop_status(result) -> tuple[str, str]:
    """``(status, error)`` of a loop that ran to its end: ``converged``, ``not converged``, or ``aborted``
    (a response limit hit or predicted), with the loop's stop message as the error (the stop event is
    added to the status by :func:`run_summary`)."""
    if result.stop_message:
        aborted = result.stop_event in (RESPONSE_LIMIT, PREDICTED_LIMIT)
        return ("aborted" if aborted else "not converged"), result.stop_message
    return ("converged" if result.converged else "not converged"), ""


def _write_outputs(spec, result, out):
    from .rpc import write_rpc

    result.save(out)                                   # target.csv was written before the first test
    if spec.drive_format != "csv":
        units = spec.plant.units()
        write_rpc(out / "drive.drv", result.time, result.drive, result.inputs, [units.get(n, "") for n in result.inputs],
                  datatype="int16" if spec.drive_format == "drv-int16" else "float")


def run_summary(result, *, law: str, model, stop, status: str, error: str, wall_s: float, fmu=None, ramp=None,
                target_shift=0, target_lag=None, replayed=None) -> dict:
    """What ``summary.json`` holds, for ``dfid run`` and ``dfid iterate`` alike (the same keys).

    ``law`` is the update law's name and ``law_settings`` what the law says of itself
    (:meth:`~dfid_fmi.iterate.UpdateLaw.describe`); ``model.method`` is the identification method.
    ``fmu`` is None for a rig outside dfid; ``replayed`` the :class:`~dfid_fmi.rig.replay.ReplayRig`
    of a resumed ``dfid run`` (its first tests came from the record, not the rig).
    """
    if result.stop_event:
        status = f"{status}; {result.stop_event}"
    best = result.best_iteration
    summary = {"status": status, "error": error, "law": law, "law_settings": result.law,
               "fmu": None if fmu is None else str(fmu), "inputs": list(result.inputs),
               "outputs": list(result.outputs), "iterations_played": int(len(result.log) - 1),
               "iterations_to_threshold": result.iterations_to_threshold,
               "threshold_db": stop.threshold_db, "threshold_on": stop.threshold_on,
               "best_iteration": best, "best_nee_db": result.best_nee_db,
               "best_nee_dyn_db": float(result.log["nee_dyn_db"].iloc[best]),
               "model": {"method": model.method, "n_taps": model.n_taps, "quality": model.quality},
               "wall_s": round(wall_s, 2), "target_shift": target_shift, "target_lag": target_lag or None}
    if ramp is not None:
        summary["ramp"] = list(ramp)
        summary["best_level_db"] = float(result.log["level_db"].iloc[best])
    rule = stop.acceptance
    if rule is not None:
        row = result.log.iloc[best].to_dict()
        summary["acceptance"] = {"rule": rule.text, "mode": stop.accept_mode, "accepted": rule.passed(row, result.outputs),
                                 "binding": rule.binding(row, result.outputs),
                                 "criteria": rule.summary(row, result.outputs)}
    if isinstance(replayed, ReplayRig):
        summary["resume"] = {"recorded_tests": len(replayed.drives), "replayed_tests": int(replayed.replayed)}
    return summary


def summary_law(summary: dict) -> str | None:
    """The update law's name in a ``summary.json``, also of a folder written before ``law`` named it
    (then ``method`` held the name and ``law`` the law's settings)."""
    law = summary.get("law")
    if isinstance(law, str):
        return law
    return summary.get("method") or (law or {}).get("law")


def write_summary(folder, summary: dict) -> None:
    """Write ``summary.json`` and record the run's end with its status (:meth:`~dfid_fmi.runfolder.RunFolder.finish`)."""
    write_json(folder.path / "summary.json", summary)
    folder.finish(summary["status"])


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON atomically (a temporary file renamed over ``path``)."""
    import json

    from .files import atomic_write

    text = json.dumps(data, indent=2, default=float)
    atomic_write(path, lambda tmp: tmp.write_text(text))
