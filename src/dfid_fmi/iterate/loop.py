"""The batch loop: play, compare, log, correct — one iteration per physical test."""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..files import defer_interrupt, raise_held_interrupt
from ..errors import DfidAborted, DfidConfigError, DfidInterrupted, StepError
from .base import UpdateLaw
from .log import (INITIAL, PREDICTED_LIMIT, RESPONSE_LIMIT, ROLLBACK, STALLED, STEP_HALVED, STOP_EVENTS, UNREACHABLE,
                  IterationLog, write_log)
from .limits import DriveLimits
from .slices import slice_mask
from .stopping import Rollback, StopRule

__all__ = ["run_dfid", "DfidResult", "Best", "ramp_levels"]


class Best(NamedTuple):
    """The best test so far: what a rollback returns to and a run folder keeps as ``drive.csv``."""

    nee_db: float
    iteration: int
    drive: np.ndarray
    response: np.ndarray


@dataclass
class DfidResult:
    """Outcome of :func:`run_dfid`.

    Attributes
    ----------
    drive : ndarray (K, M)
        The best drive found (lowest NEE); never worse than any drive played.
    response : ndarray (K, P)
        The rig's response to ``drive``.
    target : ndarray (K, P)
    log : pandas.DataFrame
        One row per iteration (iteration 0 = the initial drive): see :func:`run_dfid`.
    best_iteration : int
    converged : bool
        The NEE threshold was reached.
    iterations_to_threshold : int or None
        First iteration whose NEE is at or below the threshold.
    last_drive : ndarray (K, M)
        The drive played last (may be worse than ``drive`` after a rollback).
    responses : list of ndarray
        Every iteration's response, when ``keep_responses=True``.
    """

    drive: np.ndarray
    response: np.ndarray
    target: np.ndarray
    log: object
    best_iteration: int
    converged: bool
    iterations_to_threshold: int | None
    last_drive: np.ndarray
    inputs: tuple = ()
    outputs: tuple = ()
    step_size: float = 1.0
    start_time: float = 0.0
    threshold_db: float = StopRule.threshold_db
    law: dict = field(default_factory=dict)
    responses: list = field(default_factory=list)
    drives: list = field(default_factory=list)
    events: list = field(default_factory=list)
    stop_message: str = ""

    @property
    def time(self) -> np.ndarray:
        return self.start_time + self.step_size * np.arange(self.target.shape[0])

    @property
    def stop_event(self) -> str | None:
        """Why the run ended early, if it did: ``"stalled"`` or ``"unreachable within the drive limits"``."""
        for names in reversed(self.events):
            for name in reversed(names):
                if name in STOP_EVENTS:
                    return name
        return None

    @property
    def best_nee_db(self) -> float:
        """The paper's NEE [dB] of the best iteration (the one whose drive is ``drive``)."""
        return float(self.log["nee_db"].iloc[self.best_iteration])

    def to_pandas(self):
        """The iteration log."""
        return self.log

    def save(self, folder) -> Path:
        """Write ``log.csv``, ``drive.csv`` and ``response.csv`` (``time`` column first)."""
        from ..io import write_timeseries_csv

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_log(self.log, folder / "log.csv")
        write_timeseries_csv(folder / "drive.csv", self.time, self.drive, self.inputs)
        write_timeseries_csv(folder / "response.csv", self.time, self.response, self.outputs)
        return folder

    def plot(self, fig=None):
        """Figure: drive, response vs target, error, NEE per iteration with the threshold."""
        import matplotlib.pyplot as plt

        if fig is None:
            fig = plt.figure(figsize=(10, 9), constrained_layout=True)
        ax = fig.subplots(4, 1)
        t = self.time
        for j, name in enumerate(self.inputs):
            ax[0].plot(t, self.drive[:, j], lw=0.8, label=name)
        ax[0].set_ylabel("drive")
        for j, name in enumerate(self.outputs):
            ax[1].plot(t, self.target[:, j], lw=0.8, color="k", label=f"target {name}")
            ax[1].plot(t, self.response[:, j], lw=0.8, ls="--", label=f"response {name}")
            ax[2].plot(t, self.target[:, j] - self.response[:, j], lw=0.8, label=f"error {name}")
        ax[1].set_ylabel("response")
        ax[2].set_ylabel("error")
        ax[2].set_xlabel("time [s]")
        ax[3].plot(self.log["iteration"], self.log["nee_db"], "o-", label="NEE")
        ax[3].plot(self.log["iteration"], self.log["nee_dyn_db"], "s-", ms=3, label="NEE (target mean removed)")
        ax[3].axhline(self.threshold_db, color="r", ls="--", label=f"{self.threshold_db:g} dB")
        ax[3].set_xlabel("iteration (physical test)")
        ax[3].set_ylabel("NEE [dB]")
        for a in ax:
            a.grid(True, alpha=0.3)
            a.legend(loc="upper right", fontsize=8)
        ax[0].set_title(f"DFID with {self.law.get('law', '?')}: best NEE {self.best_nee_db:.1f} dB "
                        f"at iteration {self.best_iteration}")
        return fig



def _as_target(rig, target) -> np.ndarray:
    target = np.asarray(target, dtype=np.float64)
    target = target[:, None] if target.ndim == 1 else target
    if target.ndim != 2 or target.shape[1] != len(rig.outputs):
        raise DfidConfigError(f"the target has {target.shape[1] if target.ndim == 2 else '?'} column(s) but the rig "
                              f"has outputs {list(rig.outputs)}", field="target")
    if not np.all(np.isfinite(target)):
        row = int(np.argmax(~np.all(np.isfinite(target), axis=1)))
        raise DfidConfigError(f"the target holds NaN/inf (first at row {row})", field="target")
    if not np.any(target):
        raise DfidConfigError("the target is all zeros: NEE is undefined", field="target")
    return target


def _as_drive0(drive0, k: int, m: int) -> np.ndarray:
    drive = np.zeros((k, m)) if drive0 is None else np.array(drive0, dtype=np.float64, copy=True)
    if drive.ndim == 1 and m == 1:
        drive = drive[:, None]
    if drive.shape != (k, m):
        raise DfidConfigError(f"drive0 must have shape ({k}, {m}) like the target and the rig's inputs, "
                              f"got {np.shape(drive0)}", field="drive0")
    if not np.all(np.isfinite(drive)):
        raise DfidConfigError("drive0 holds NaN/inf", field="drive0")
    return drive


def _as_weights(channel_weights, outputs) -> np.ndarray:
    p = len(outputs)
    weights = np.ones(p) if channel_weights is None else np.asarray(channel_weights, dtype=np.float64).reshape(-1)
    if weights.shape != (p,) or np.any(~np.isfinite(weights)) or np.any(weights < 0) or not np.any(weights > 0):
        raise DfidConfigError(f"channel_weights must be {p} non-negative numbers (one per output {list(outputs)}), "
                              f"got {channel_weights}", field="channel_weights")
    return weights


def ramp_levels(ramp) -> list:
    """``(start_db, step_db)`` -> the levels [dB] up to 0, e.g. (-12, 3) -> [-12, -9, -6, -3, 0]."""
    if ramp is None:
        return []
    try:
        start, step = (float(v) for v in ramp)
    except (TypeError, ValueError):
        raise DfidConfigError(f"ramp must be (start_db, step_db), got {ramp!r}", field="ramp") from None
    if not (np.isfinite(start) and np.isfinite(step) and start < 0 < step):
        raise DfidConfigError(f"ramp must start below 0 dB and rise by a positive step, got {ramp!r}", field="ramp")
    n = int(np.ceil(-start / step - 1e-9))
    return [start + i * step for i in range(n)] + [0.0]


def check_model(model, rig) -> None:
    """Refuse a model of other channels or another step than the rig's (:class:`~dfid_fmi.errors.DfidConfigError`)."""
    if model is None:
        return
    if tuple(model.inputs) != tuple(rig.inputs) or tuple(model.outputs) != tuple(rig.outputs):
        raise DfidConfigError(f"the model maps {list(model.inputs)} -> {list(model.outputs)} but the rig has "
                              f"{list(rig.inputs)} -> {list(rig.outputs)}", field="model")
    if abs(model.step_size - rig.step_size) > 1e-12 * rig.step_size:
        raise DfidConfigError(f"the model's step {model.step_size} s differs from the rig's {rig.step_size} s",
                              field="model")


class _Kept:
    """Every test's drive and response, in memory or spilled to ``.npy`` files."""

    def __init__(self, keep: bool, folder=None):
        self.keep = keep
        self.folder = None if folder is None else Path(folder)
        if self.folder is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
        self.drives, self.responses = [], []

    def add(self, it, drive, response):
        if not self.keep:
            return
        if self.folder is None:
            self.responses.append(response.copy())
            self.drives.append(drive.copy())
            return
        for kind, arr, store in (("response", response, self.responses), ("drive", drive, self.drives)):
            path = self.folder / f"{kind}_{it:04d}.npy"
            np.save(path, arr)
            store.append(np.load(path, mmap_mode="r"))


class _RunState:
    """The state of one DFID run (the workspace): the rig drives it, one physical test at a time."""

    def __init__(self, rig, target, law, drive, *, stop, rollback, mask, limits, log, kept, progress,
                 abort=None, model=None, on_test=None, levels_db=None):
        self.rig, self.target, self.law = rig, target, law
        self.full_target = target
        self.levels_db = list(levels_db or [])          # the ramp-up still to come (the current level first)
        self.level_changed = False
        self.abort, self.model, self.on_test = abort, model, on_test
        self.stop_message = ""
        self.last = None            # (drive, response) of the last test
        self.stop, self.rollback, self.mask, self.limits = stop, rollback, mask, limits
        self.log, self.kept, self.progress = log, kept, progress
        self.drive, self.clip_info = self.project(drive)
        self.best: Best | None = None
        self.step_used = 0.0
        self.events = [INITIAL]
        self.it = 0
        self.t_start = time.perf_counter()

    def project(self, u):
        """The drive projected onto the limits, and (fraction, rms) of the change per input."""
        if self.limits is None:
            return u, None
        v = self.limits.project(u, self.rig.inputs, self.rig.step_size)
        return v, ((v != u).mean(axis=0), np.sqrt(np.mean((v - u) ** 2, axis=0)))

    def play(self):
        """One physical test of the current drive; logged. Returns the error ``d − y``."""
        t0 = time.perf_counter()
        try:
            response = self.rig.play(self.drive)
        except StepError as exc:
            if self.best is None:
                raise
            result = self.result()
            self.log.write()
            raise DfidAborted(f"the rig failed at iteration {self.it}: {exc}; the best drive so far (iteration "
                              f"{self.best.iteration}, NEE {self.best.nee_db:.2f} dB) is in .result", result) from exc
        error = self.target - response
        e2 = np.sum(error * error, axis=0)
        nee = self.log.nee_db(e2)
        if self.rollback.triggered(nee, None if self.best is None else self.best.nee_db):
            self.events.append(ROLLBACK)
        self.log.add(self.it, self.drive, response, error, e2, step=self.step_used,
                     wall_s=time.perf_counter() - t0, events=self.events, clip_info=self.clip_info)
        self.kept.add(self.it, self.drive, response)
        if self.best is None or nee < self.best.nee_db:
            self.best = Best(nee, self.it, self.drive, response.copy())   # the loop never changes a drive in place
        self.last = (self.drive, response)
        if self.abort is not None:
            hit = self.abort.violation(response, self.rig.outputs, self._time())
            if hit:
                self._end(RESPONSE_LIMIT, f"test {self.it} exceeded an abort limit: {hit}")
        self._say_row()
        with defer_interrupt():        # the log row and the test's files: one step, whole or not at all
            self.log.write()
            if self.on_test is not None:
                self.on_test(self.it, self.drive, response, self.best)
        return error

    def _time(self):
        return self.rig.time(self.target.shape[0])

    def _end(self, event, message):
        """End the run after the last logged test, with a stop event and its reason."""
        self.log.add_event(event)
        self.stop_message = message
        if self.progress:
            print(f"  stopping: {message}", file=sys.stderr, flush=True)

    def _predicted_violation(self, drive):
        """The model's prediction of the response to ``drive`` (from the last test) against the abort limits."""
        if self.abort is None or self.model is None or self.last is None:
            return None
        u_last, y_last = self.last
        predicted = y_last + self.model.predict(drive - u_last, deviation=True)
        return self.abort.violation(predicted, self.rig.outputs, self._time())

    def _say_row(self):
        if self.progress:
            r = self.log.last
            print(f"  iteration {self.it:3d}  NEE {r['nee_db']:8.2f} dB  (dyn {r['nee_dyn_db']:8.2f} dB)  "
                  f"step {self.step_used:.3g}  {';'.join(self.log.events[-1])}  "
                  f"[{time.perf_counter() - self.t_start:.1f} s]", file=sys.stderr, flush=True)

    def level_target(self, level_db: float) -> np.ndarray:
        """The target at a ramp level: its excursion from the rig's rest output (the model's operating
        point, which the zero drive gives) scaled; without a model, its excursion from its mean."""
        rest = (np.asarray(self.model.operating_point, dtype=np.float64) if self.model is not None
                else self.full_target.mean(axis=0))
        return rest + 10.0 ** (level_db / 20.0) * (self.full_target - rest)

    def enter_level(self, level_db: float) -> None:
        """Judge and correct against the target at this level from the next test on."""
        self.target = self.level_target(level_db)
        self.log.retarget(self.target, level_db)
        self.law.setup(self.model, self.target, self.mask)

    def _next_level(self) -> None:
        """The level passed: scale the drive by the level step (exact for a linear plant) for the next."""
        old, new = self.levels_db[0], self.levels_db[1]
        self.levels_db.pop(0)
        self.drive, self.clip_info = self.project(self.drive * 10.0 ** ((new - old) / 20.0))
        self.enter_level(new)
        self.best = None                              # a drive of a lower level is no solution of this one
        self.law.scale = 1.0
        self.level_changed = True
        if self.progress:
            print(f"  level {old:g} dB passed: drive scaled to {new:g} dB", file=sys.stderr, flush=True)

    def finished(self) -> bool:
        """Threshold (at full level), max_iter, patience or an abort limit reached (the stop event logged)."""
        if self.stop_message:
            return True
        passed = self.stop.passed(self.log.last, self.log.outputs, self.log.weights)
        if passed and len(self.levels_db) > 1 and self.it < self.stop.max_iter:
            self._next_level()
            return False
        if passed or self.it >= self.stop.max_iter:
            return True
        if not self.stop.stalled(self.log.nee_history()):
            return False
        recent = self.log.rows[-self.stop.patience:]
        binding = self.clip_info is not None and any(r.get(f"clipped[{n}]", 0) > 0 for r in recent
                                                     for n in self.rig.inputs)
        self.log.add_event(UNREACHABLE if binding else STALLED)
        if self.progress:
            print(f"  stopping: no improvement of {self.stop.min_improvement_db} dB in {self.stop.patience} "
                  "iterations" + (" while the drive limits bind: the target is not reachable within them"
                                  if binding else " (a noise floor?)"), file=sys.stderr, flush=True)
        return True

    def step(self, error) -> bool:
        """Make the next drive from the last test (rolling back first if it called for it).

        Returns False when the step has been halved below ``min_scale`` (event ``stalled``).
        """
        t1 = time.perf_counter()
        self.events = []
        if self.level_changed:                         # the scaled drive is the next test
            self.level_changed = False
            self.events = [f"level {self.levels_db[0]:g} dB"]
            self.it += 1
            return True
        if ROLLBACK in self.log.events[-1]:
            self.law.scale *= 0.5
            if self.law.scale < self.rollback.min_scale:
                self.log.add_event(STALLED)
                return False
            self.law.rejected(self.drive, error)
            self.drive = self.best.drive.copy()
            error = self.target - self.best.response
            self.events = [STEP_HALVED]
        elif self.law.scale < 1.0 and self.law.scale_recovers:
            self.law.scale = min(1.0, 2.0 * self.law.scale)
        delta = self.law.correction(self.drive, error)
        if np.shape(delta) != self.drive.shape:
            raise RuntimeError(f"the {self.law.name} law returned a correction of shape {np.shape(delta)}, "
                               f"not {self.drive.shape}")
        if not np.all(np.isfinite(delta)):
            raise FloatingPointError(f"the {self.law.name} law produced a non-finite correction at iteration {self.it}")
        self.step_used = self.law.effective_step
        scale = self.law.scale
        if self.mask is None:
            drive = np.multiply(delta, scale)          # one new array (rig-sized records: no temporaries)
            drive += self.drive
            del delta
        else:
            drive = np.where(self.mask > 0, self.drive + scale * (self.mask * delta), self.drive)
        drive, clip_info = self.project(drive)
        hit = self._predicted_violation(drive)
        if hit:
            self._end(PREDICTED_LIMIT, f"the drive for test {self.it + 1} was not played: the model predicts {hit}")
            return False
        self.drive, self.clip_info = drive, clip_info
        self.log.last["wall_s"] += time.perf_counter() - t1
        self.it += 1
        return True

    def result(self) -> DfidResult:
        _, bi, bd, br = self.best
        frame = self.log.frame()
        passed = [r["iteration"] for r in self.log.rows if r.get("level_db", 0.0) == 0.0
                  and self.stop.passed(r, self.log.outputs, self.log.weights)]
        return DfidResult(drive=bd.copy() if bd is self.drive else bd, response=br, target=self.target, log=frame, best_iteration=bi,
                          converged=bool(passed), iterations_to_threshold=(passed[0] if passed else None),
                          last_drive=self.drive, inputs=tuple(self.rig.inputs), outputs=tuple(self.rig.outputs),
                          step_size=self.rig.step_size, start_time=self.rig.start_time,
                          threshold_db=self.stop.threshold_db, law=self.law.describe(),
                          responses=self.kept.responses, drives=self.kept.drives,
                          events=[list(e) for e in self.log.events], stop_message=self.stop_message)


#: run_dfid's keywords of one release ago: the StopRule and Rollback fields they set
_STOP_KEYWORDS = {"threshold_db": "threshold_db", "threshold_on": "threshold_on", "stop_rule": "rule",
                  "max_iter": "max_iter", "damage_band": "damage_band", "patience": "patience",
                  "min_improvement_db": "min_improvement_db"}
_ROLLBACK_KEYWORDS = {"rollback_margin_db": "margin_db", "min_scale": "min_scale"}


def _rules(stop, rollback, legacy: dict) -> tuple[StopRule, Rollback]:
    """The stop rule and rollback, from ``stop``/``rollback`` or from the deprecated keywords of their fields."""
    unknown = sorted(set(legacy) - set(_STOP_KEYWORDS) - set(_ROLLBACK_KEYWORDS))
    if unknown:
        raise TypeError(f"run_dfid() got an unexpected keyword argument {unknown[0]!r}")
    if legacy:
        warnings.warn(f"run_dfid({', '.join(f'{k}=' for k in legacy)}...) is deprecated: pass stop=StopRule(...) and "
                      "rollback=Rollback(...) (dfid_fmi.iterate.stopping)", DeprecationWarning, stacklevel=3)
    if stop is None:
        stop = StopRule(**{_STOP_KEYWORDS[k]: v for k, v in legacy.items() if k in _STOP_KEYWORDS})
    if rollback is None:
        rollback = Rollback(**{_ROLLBACK_KEYWORDS[k]: v for k, v in legacy.items() if k in _ROLLBACK_KEYWORDS})
    return stop, rollback


def run_dfid(rig, target, law: UpdateLaw, *, model=None, drive0=None, stop: StopRule | None = None,
             rollback: Rollback | None = None, slices=None, slice_taper_s: float = 0.2, channel_weights=None,
             limits=None, damage_exponent: float | None = 5.0, keep_responses: bool = False, keep_dir=None,
             log_path=None, progress=None, abort=None, on_test=None, ramp=None, srs_damping: float | None = None,
             **deprecated) -> DfidResult:
    """Iterate a drive on a rig until the response matches the target.

    Each iteration is one physical test: play the drive, compute ``e = d − y``, log, stop when the
    stop rule passes or at ``max_iter``, otherwise ask the law for a correction and apply it (inside
    the time slices only, if given). Iteration 0 plays ``drive0`` (zeros: the operating point).

    Parameters
    ----------
    rig : Rig
        The plant (FmuRig, PythonRig, ...).
    target : array_like (K, P) or (K,)
        Desired response, one column per rig output, rows at the rig's instants ``t_k``.
    law : UpdateLaw
        PTFxLMS, InverseFIR, InverseFRF, ... (``make_law`` builds any by name).
    model : LinearModel
        The linear model the law runs on.
    drive0 : array_like (K, M), optional
        Initial drive.
    stop : StopRule, optional
        When the loop stops (default ``StopRule()``); its ``patience`` defaults to 5 when ``limits`` are given.
    rollback : Rollback, optional
        When a test made things worse (default ``Rollback()``).
    slices : sequence of (t0, t1), optional
        Adapt only inside these intervals [s] (half-cosine edges of ``slice_taper_s``); outside
        them the drive stays bit-identical.
    channel_weights : sequence of float, optional
        Output weights w_p of the total NEE ``Σ_p w_p Σe_p² / Σ_p w_p Σd_p²`` (default 1 each).
    limits : DriveLimits, optional
        Actuator authority: every drive is projected onto it before it is played. The input ranges the rig
        declares (``rig.input_range``: an FMU's ``min``/``max``) are added for the inputs it does not bound.
    damage_exponent : float or None
        Basquin exponent of the logged pseudo-damage ratio (None: not computed).
    keep_responses, keep_dir
        Keep every test's drive and response in the result (spilled to ``.npy`` in ``keep_dir``).
    log_path : path, optional
        Rewrite this CSV after every test, so the log survives a crash.
    progress : bool, optional
        One line per iteration on stderr (default: when stderr is a terminal).
    abort : ResponseLimits, optional
        A test whose response leaves these limits ends the run (logged, event ``response limit``);
        a drive whose response the model predicts to leave them is not played.
    ramp : (float, float), optional
        Level ramp-up ``(start_db, step_db)``, e.g. ``(-12, 3)``: iterate on the target's dynamic
        excursion from rest scaled to ``start_db``; each time the stop rule passes at a level, the
        drive is scaled by the level step (exact for a linear plant) and the next level played,
        up to 0 dB, where the stop rule ends the run. Every row logs its ``level_db``; the best
        drive and ``iterations_to_threshold`` are those of the full level.
    srs_damping : float, optional
        Also log the shock-response-spectrum error at this damping ratio (e.g. 0.05).
    on_test : callable, optional
        ``on_test(iteration, drive, response, best)`` after every logged test, with ``best`` the
        :class:`Best` test so far: where a run folder puts each test on disk before the next one is played.
    **deprecated
        The previous release's keywords for the fields of ``stop`` and ``rollback`` (``max_iter``,
        ``threshold_db``, ``rollback_margin_db``, ...): a DeprecationWarning; ignored beside ``stop`` / ``rollback``.

    Returns
    -------
    DfidResult
        ``log`` columns (see :class:`~dfid_fmi.iterate.log.IterationLog`): iteration, nee_db,
        nee_dyn_db, per-channel errors, drive rms/peak, clipping, step, wall_s, event.

    Raises
    ------
    DfidAborted
        The rig failed; ``.result`` holds the result up to the last good test.
    DfidInterrupted
        Ctrl-C (KeyboardInterrupt); ``.result`` holds the result up to the last completed test
        (None before the first).
    """
    stop, rollback = _rules(stop, rollback, deprecated)
    return _iterate(_start(rig, target, law, model, drive0, stop, rollback, slices, slice_taper_s, channel_weights,
                           limits, damage_exponent, keep_responses, keep_dir, log_path, progress, abort, on_test, ramp,
                           srs_damping))


def _start(rig, target, law, model, drive0, stop, rollback, slices, slice_taper_s, channel_weights, limits,
           damage_exponent, keep_responses, keep_dir, log_path, progress, abort, on_test, ramp, srs_damping) -> _RunState:
    """The checked inputs of a run, its log, and the law set up: the run before its first test."""
    target = _as_target(rig, target)
    if stop.damage_band is not None and damage_exponent is None:
        raise DfidConfigError("damage_band needs damage_exponent", field="damage_band")
    limits = DriveLimits.with_declared(limits if limits is not None and limits.active() else None, rig)
    mask = None if not slices else slice_mask(target.shape[0], rig.step_size, slices, taper_s=slice_taper_s,
                                              start_time=rig.start_time)[:, None]
    log = IterationLog(target, rig.inputs, rig.outputs, weights=_as_weights(channel_weights, rig.outputs),
                       damage_exponent=damage_exponent, path=log_path, step_size=rig.step_size,
                       srs_damping=srs_damping)
    check_model(model, rig)
    law.scale = 1.0
    law.setup(model, target, mask)
    run = _RunState(rig, target, law, _as_drive0(drive0, target.shape[0], len(rig.inputs)),
               stop=stop if limits is None else stop.with_default_patience(5), rollback=rollback, mask=mask,
               limits=limits, log=log, kept=_Kept(keep_responses, keep_dir if keep_responses else None),
               progress=sys.stderr.isatty() if progress is None else progress, abort=abort, model=model,
               on_test=on_test, levels_db=ramp_levels(ramp))
    if run.levels_db:
        run.enter_level(run.levels_db[0])
    if abort is not None:
        abort.check_names(rig.outputs)
    return run


def _iterate(run: _RunState) -> DfidResult:
    """Play, judge and correct until the run ends; its result (also on Ctrl-C, in the exception)."""
    try:
        while True:
            error = run.play()
            raise_held_interrupt()      # a Ctrl-C the console held back (it landed in numba code) ends the run here
            if run.finished() or not run.step(error):
                break
    except KeyboardInterrupt:
        if run.best is None:
            raise DfidInterrupted("interrupted before the first test was completed", None) from None
        run.log.write()
        raise DfidInterrupted(f"interrupted after iteration {len(run.log.rows) - 1}; "
                              f"best drive: iteration {run.best.iteration}, NEE {run.best.nee_db:.2f} dB",
                              run.result()) from None
    run.log.write()
    return run.result()
