"""Iterating with a rig outside dfid: a physical test controller, or any program, one test at a time.

All state lives in the folder (a :class:`~dfid_fmi.runfolder.RunFolder`), so hours or days may
pass between tests::

    dfid iterate init --target T.csv --model M.npz --out DIR     # writes DIR/drive_0000.csv
    (play it on the rig, measure the response)
    dfid iterate next DIR --response R.csv                       # logs it, writes DIR/drive_0001.csv
    ...
    dfid iterate status DIR                                      # the log so far, what comes next
    dfid iterate run DIR --rig-command "play {drive} {response}" # or let a program be the rig

Every step replays the recorded tests through the same loop, update law and log as ``dfid run``
(:class:`~dfid_fmi.rig.replay.ReplayRig`): the drive asked for next is exactly the one ``dfid
run`` would play after those tests.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from .errors import DfidAborted, DfidConfigError, ResponseNeeded, RunFolderError, StepError
from .files import atomic_save_npy, atomic_write
from .iterate import DEFAULT_LAW
from .iterate.stopping import StopRule
from .runfolder import RunFolder, digest

__all__ = ["iterate_init", "iterate_next", "iterate_status", "iterate_with_command"]

_PENDING = "pending.json"


def _drive_name(n: int, fmt: str) -> str:
    return f"drive_{n:04d}.{'drv' if fmt.startswith('drv') else 'csv'}"


def iterate_init(target, model, out_dir, *, law: str = DEFAULT_LAW, law_options=None, stop: StopRule | None = None,
                 drive0=None, drive_format: str = "csv", abort_response=None, target_shift=0,
                 overwrite: bool = False, progress: bool = True) -> dict:
    """Start an external-rig iteration in ``out_dir``: check everything, write the first drive.

    Parameters
    ----------
    target : path
        Target file (CSV with ``time`` first, or RPC III .rsp); its channels are the outputs.
    model : path
        The :class:`~dfid_fmi.identify.LinearModel` (.npz) of the rig (``dfid identify``).
    out_dir : path
        The folder that holds the iteration (refused if it holds another run).
    law, law_options : str, dict
        The update law (default :data:`~dfid_fmi.iterate.DEFAULT_LAW`, as ``dfid run``) and its options
        (as ``dfid run --method``).
    stop : StopRule, optional
        The stop rule (default: :class:`~dfid_fmi.iterate.stopping.StopRule`'s, as ``dfid run``).
    drive0 : path, optional
        First drive (default: zeros, the rig at rest).
    drive_format : {"csv", "drv", "drv-int16"}
        Format of the drive files written for the rig.
    abort_response : dict, optional
        ``{output: limit}``: a drive the model predicts to leave it is not written; a response
        leaving it ends the iteration.
    target_shift : int or dict, optional
        Samples to shift the target by before the iteration (``target[k - N]``, as ``dfid run
        --target-shift``): an integer for every channel or ``{output: N}``. The folder's ``target.csv``
        is the shifted target, the one the tests are compared with.

    Returns
    -------
    dict
        What :func:`iterate_status` returns.
    """
    from .io import DRIVE_FORMATS, read_timeseries
    from .iterate.limits import ResponseLimits
    from .spec import LawSpec

    if drive_format not in DRIVE_FORMATS:
        raise DfidConfigError(f"drive_format must be one of {list(DRIVE_FORMATS)}, got {drive_format!r}",
                              field="drive_format")
    for path, what in ((target, "target"), (model, "model")):
        if not Path(path).is_file():
            raise DfidConfigError(f"{what} file not found: {path}", field=what)
    t, d, names, m = _target_and_model(target, model, target_shift)
    from .memory import check_run_memory

    check_run_memory(d.shape[0], len(m.inputs), len(m.outputs), where=str(target), progress=progress)
    u0 = None
    if drive0 is not None:
        _, u0, _ = read_timeseries(drive0, channels=m.inputs, step_size=m.step_size)
        if u0.shape[0] != d.shape[0]:
            raise DfidConfigError(f"{drive0} has {u0.shape[0]} rows but the target has {d.shape[0]}", field="drive0")
    stop = StopRule() if stop is None else stop
    limits = ResponseLimits(abort_response or {})
    limits.check_names(names)
    law_spec = LawSpec(law, dict(law_options or {}))
    description = {"kind": "external rig", "target": str(Path(target).resolve()), "model": str(Path(model).resolve()),
                   "law": {"name": law_spec.name, "options": law_spec.options}, "stop": stop.__dict__,
                   "drive_format": drive_format, "abort_response": {k: list(v) for k, v in limits.bounds.items()},
                   "start_time": float(t[0]), "target_shift": target_shift}
    folder = RunFolder(out_dir)
    with folder.session():                      # the folder's lock; a refused init leaves no half-made folder
        folder.claim(digest(description, d, m.taps, u0 if u0 is not None else 0), description, overwrite=overwrite)
        from .io import write_timeseries_csv

        write_timeseries_csv(folder.path / "target.csv", t, d, names)
        m.save(folder.path / "model.npz")
        if u0 is not None:
            atomic_save_npy(folder.path / "drive0.npy", u0)
        return _advance(folder, None, progress=progress)


def _target_and_model(target, model, target_shift):
    """(time, target, channels, model) of an iteration, checked against each other; the target shifted."""
    from .alignment import parse_shift, shift_target
    from .identify import LinearModel
    from .io import read_timeseries, warn_time_origin
    from .runner import check_target

    t, d, names = read_timeseries(target)
    warn_time_origin(target, t)
    m = LinearModel.load(model)
    if tuple(m.outputs) != tuple(names):
        raise DfidConfigError(f"the model {model} maps to outputs {list(m.outputs)} but the target {target} has "
                              f"channels {list(names)}", field="target")
    if abs(float(t[1] - t[0]) - m.step_size) > 1e-6 * m.step_size:
        raise DfidConfigError(f"the target {target} has a time step of {t[1] - t[0]:g} s but the model's is "
                              f"{m.step_size:g} s", field="target")
    check_target(d, names, m.step_size, where=str(target))
    shifts = parse_shift(target_shift, names, d.shape[0])
    if np.any(shifts):
        d = shift_target(d, shifts)
    return t, d, names, m


def _load(folder: RunFolder):
    """(description, target, time, model, drive0) of the iteration in ``folder``."""
    from .identify import LinearModel
    from .io import read_timeseries

    run = folder.read_json("run.json")
    if run.get("spec", {}).get("kind") != "external rig":
        raise RunFolderError(f"{folder.path} holds no external-rig iteration (dfid iterate init makes one)",
                             field="folder")
    spec = run["spec"]
    t, d, _ = read_timeseries(folder.path / "target.csv")
    model = LinearModel.load(folder.path / "model.npz")
    u0 = np.load(folder.path / "drive0.npy") if (folder.path / "drive0.npy").is_file() else None
    return spec, d, t, model, u0


def _wait_for(folder: RunFolder, spec, t, model, test: int, drive, status: str) -> str:
    """Write the drive of ``test`` for the rig and mark it as waiting for its response; the drive file's name."""
    from .io import write_timeseries

    name = _drive_name(test, spec["drive_format"])
    write_timeseries(folder.path / name, t, drive, model.inputs,
                     datatype="int16" if spec["drive_format"] == "drv-int16" else "float")
    folder.tests.mkdir(exist_ok=True)
    atomic_save_npy(folder.tests / f"pending_drive_{test:04d}.npy", drive)
    pending = json.dumps({"test": test, "drive": name})
    atomic_write(folder.path / _PENDING, lambda tmp: tmp.write_text(pending))
    folder.finish(status)
    return name


def _locked(step):
    """Run ``step(folder, ...)`` holding the folder's lock (re-entrant: init and next hold it already)."""
    import functools

    @functools.wraps(step)
    def wrapper(folder: RunFolder, *args, **kwargs):
        with folder.session(create=False):
            return step(folder, *args, **kwargs)

    return wrapper


@_locked
def _advance(folder: RunFolder, rig, *, progress: bool = True, new_record: bool = False) -> dict:
    """Replay the recorded tests through the loop; write the next drive (rig None) or play on ``rig``."""
    from .iterate import run_dfid
    from .iterate.limits import ResponseLimits
    from .errors import RigCommandError
    from .rig.replay import ReplayRig
    from .runner import loop_status, run_summary, write_summary
    from .spec import LawSpec

    t0 = time.perf_counter()
    spec, target, t, model, u0 = _load(folder)
    stop = StopRule(**spec["stop"])
    done = folder.reopen()
    drives, responses = folder.recorded(done)
    replay = ReplayRig(rig, drives, responses, inputs=model.inputs, outputs=model.outputs,
                       step_size=model.step_size, start_time=float(t[0]))
    law = LawSpec(spec["law"]["name"], spec["law"]["options"]).make(model=model)
    limits = ResponseLimits(spec["abort_response"]) if spec["abort_response"] else None

    first_new = done - 1 if new_record else done        # tests before it are committed already

    def on_test(it, drive, response, best):
        if it < first_new:
            return
        folder.commit(it, drive, response, best, time=t, inputs=model.inputs, outputs=model.outputs)

    (folder.path / _PENDING).unlink(missing_ok=True)
    try:
        result = run_dfid(replay, target, law, model=model, drive0=u0, stop=stop, abort=limits,
                          log_path=folder.path / "log.csv", on_test=on_test, progress=False)
    except ResponseNeeded as need:
        _wait_for(folder, spec, t, model, need.test, need.drive, f"waiting for the response to test {need.test}")
        status = iterate_status(folder.path)
        if progress:
            print(f"play {folder.path / _drive_name(need.test, spec['drive_format'])} on the rig, then: dfid iterate "
                  f"next {folder.path} --response RESPONSE.csv (or .rsp)", file=sys.stderr)
        return status
    except (StepError, DfidAborted) as exc:
        failure = exc if isinstance(exc, RigCommandError) else exc.__cause__
        if not isinstance(failure, RigCommandError):
            raise
        # the tests before it are committed; the failed test's drive waits, as for a rig outside dfid
        name = _wait_for(folder, spec, t, model, failure.test, failure.drive,
                         f"waiting for the response to test {failure.test} (the rig command failed: {failure.status})")
        message = " ".join(str(failure).split())
        raise RigCommandError(f"{message}; the {failure.test} test(s) before it are kept: fix the command and rerun "
                              f"dfid iterate run {folder.path}, or play {folder.path / name} and dfid iterate next "
                              f"{folder.path} --response FILE",
                              test=failure.test, drive=failure.drive, status=failure.status) from None
    status, error = loop_status(result)
    summary = run_summary(result, law=spec["law"]["name"], model=model, stop=stop, status=status, error=error,
                          wall_s=time.perf_counter() - t0, target_shift=spec.get("target_shift", 0))
    result.save(folder.path)
    write_summary(folder, summary)
    status = summary["status"]
    if progress:
        print(f"done: {status}; best drive (iteration {result.best_iteration}, NEE "
              f"{result.log['nee_dyn_db'].iloc[result.best_iteration]:.2f} dB with the target mean removed) in "
              f"{folder.path / 'drive.csv'}; no further test needed", file=sys.stderr)
    return iterate_status(folder.path)


def iterate_next(out_dir, response, *, progress: bool = True, force: bool = False) -> dict:
    """Record the measured response to the pending drive, then write the next drive (or finish).

    ``force``: record a response bit-identical to an earlier test's (refused otherwise: a measured
    response never repeats to the bit, so it is the same file given twice).

    Raises
    ------
    RunFolderError
        No drive is waiting for a response (the iteration finished, or was never started), or the
        response is bit-identical to an earlier test's (without ``force``).
    TimeSeriesError
        The response file does not fit the drive: channels, step, length, NaN (nothing is recorded).
    FolderBusyError
        Another process holds the folder.
    """
    folder = RunFolder(out_dir)
    with folder.session(create=False):
        return _next(folder, response, progress, force)


def _next(folder: RunFolder, response, progress: bool, force: bool) -> dict:
    from .io import read_response

    spec, target, t, model, _ = _load(folder)
    pending = folder.read_json(_PENDING)
    if not pending:
        state = folder.read_json("state.json")
        raise RunFolderError(f"{folder.path}: no drive is waiting for a response (status: {state.get('status')})",
                             field="response")
    n = int(pending["test"])
    drive = np.load(folder.tests / f"pending_drive_{n:04d}.npy")
    y = read_response(response, model.outputs, model.step_size, drive.shape[0])
    folder.reopen()
    same = folder.same_response(y, n)
    if same is not None:
        what = (f"{response} holds exactly the response recorded for test {same} "
                f"({folder.tests / f'response_{same:04d}.npy'})")
        if not force:
            raise RunFolderError(f"{what}: a measured response never repeats to the bit (the same file given twice?); "
                                 "nothing recorded; --force records it anyway", field="response")
        print(f"dfid: warning: {what}; recorded anyway (--force)", file=sys.stderr)
    folder.record(n, drive, y)
    (folder.tests / f"pending_drive_{n:04d}.npy").unlink(missing_ok=True)
    return _advance(folder, None, progress=progress, new_record=True)


def iterate_with_command(out_dir, command: str, *, timeout_s: float | None = None, progress: bool = True) -> dict:
    """Go on with the iteration in ``out_dir``, playing every test through an external program.

    Each play may take ``timeout_s`` (default: :func:`~dfid_fmi.rig.command.default_timeout` of the
    target's duration, said on stderr). A failing command (see :class:`~dfid_fmi.rig.command.CommandRig`)
    ends the step with :class:`~dfid_fmi.rig.command.RigCommandError`: the tests before it stay recorded
    and its drive waits for a response, so ``dfid iterate run`` again, or ``dfid iterate next``, goes on.
    """
    from .rig.command import TIMEOUT_FACTOR, TIMEOUT_MARGIN_S, CommandRig

    folder = RunFolder(out_dir)
    _, _, t, model, _ = _load(folder)
    rig = CommandRig(command, model.inputs, model.outputs, model.step_size, folder.path / "rig",
                     start_time=float(t[0]), timeout_s=timeout_s, first_test=folder.reopen())
    if progress:
        duration = len(t) * model.step_size
        how = ("--timeout" if timeout_s is not None else
               f"default: {TIMEOUT_FACTOR:g} x the {duration:g} s drive + {TIMEOUT_MARGIN_S:g} s; --timeout SECONDS "
               "changes it")
        print(f"rig command timeout: {rig.timeout_for(len(t)):g} s per test ({how})", file=sys.stderr)
    return _advance(folder, rig, progress=progress)


def iterate_status(out_dir) -> dict:
    """The iteration's log, its best test and what comes next."""
    import pandas as pd

    folder = RunFolder(out_dir)
    state = folder.read_json("state.json")
    if not state:
        raise RunFolderError(f"{folder.path} holds no iteration (dfid iterate init makes one)", field="folder")
    log = pd.read_csv(folder.path / "log.csv") if (folder.path / "log.csv").is_file() else pd.DataFrame()
    pending = folder.read_json(_PENDING)
    return {"folder": str(folder.path), "status": state.get("status"), "completed_tests": state.get("completed_tests", 0),
            "best_iteration": state.get("best_iteration"), "best_nee_db": state.get("best_nee_db"),
            "next_drive": str(folder.path / pending["drive"]) if pending else None, "log": log}
