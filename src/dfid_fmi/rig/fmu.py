"""FmuRig: play drives through any FMI 2.0 / 3.0 FMU at close to C speed.

* Co-simulation FMUs step with their own solver; model-exchange FMUs are integrated with a
  fixed-step RK4 at ``step_size / me_substeps`` (:mod:`dfid_fmi.rig.me`).
* Channels are the Float64 / Float32 (Real) inputs and outputs; each element of an FMI 3.0
  array is a channel ``name[i]`` / ``name[i,j]`` (:mod:`dfid_fmi.rig.variables`).
* The batch runs in a numba loop calling the FMU's C functions through their addresses
  (:mod:`dfid_fmi.rig._fastloop`), or, with ``playback="fmpy"``, through fmpy's wrappers.
* Every play starts from the state saved after initialization (or, for FMUs that cannot save
  their state, after a reset and a new initialization; or from a new instance when neither brings
  the FMU back): the same drive gives the same response bit for bit. That is checked with a short
  probe drive when the FMU is opened (:mod:`dfid_fmi.rig.repeat`). A failing step raises :class:`~dfid_fmi.errors.StepError`, a diverging response
  :class:`~dfid_fmi.errors.DivergenceError` (:mod:`dfid_fmi.rig.divergence`), both with the rows
  computed before it in ``.partial_response``.

Everything that differs between FMI versions and kinds lives in one adapter each
(:mod:`dfid_fmi.rig.adapters`, :mod:`dfid_fmi.rig.me`), chosen once by :func:`fmi_adapter` when
the FMU is opened; :class:`FmuRig` itself is version- and kind-free.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import DfidConfigError, DivergenceError, FmuLoadError, NotRepeatableError, StepError, VariableError
from . import _fastloop as fl
from .adapter_choice import fmi_adapter
from .adapters import INTERFACES, Fmi2Adapter, Fmi3Adapter, FmiAdapter
from .archive import extract_fmu, read_fmu_description
from .base import Rig, as_seconds
from .divergence import DIVERGENCE_FACTOR, GROWTH_FACTOR, DivergenceMonitor, likely_cause, oscillates
from .me import check_me_substeps
from .repeat import RESET_MODES, difference_text, first_difference, probe_drive
from .stepsize import declared_step, resolve_step_size
from .variables import IoPlan, VariableTable

__all__ = ["FmuRig", "read_fmu_description", "FmiAdapter", "Fmi2Adapter", "Fmi3Adapter", "fmi_adapter"]

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
_PHASE = {fl.PHASE_SET: "setting the inputs", fl.PHASE_GET: "reading the outputs", fl.PHASE_STEP: "stepping",
          fl.PHASE_TERMINATE: "stepping", fl.PHASE_EVENT: "stepping"}


class FmuRig(Rig):
    """A test rig simulated by an FMI 2.0 or 3.0 FMU (co-simulation or model exchange).

    The FMU is instantiated once and initialized once; its initial state is saved with
    ``GetFMUstate`` and restored before every :meth:`play` (or, for FMUs that cannot save state,
    reset and initialized again), so each batch starts from the same state and gives bit-identical
    responses for the same drive. When it is opened, the rig checks that with a short probe drive
    played twice; an FMU whose restore or reset does not bring it back is re-created for every
    play instead (said once on stderr), and one that never repeats is refused
    (:mod:`dfid_fmi.rig.repeat`). See :mod:`dfid_fmi.rig.base` for the sample convention.

    Parameters
    ----------
    path : path
        The ``.fmu`` file (or a folder holding an extracted FMU).
    inputs : sequence of str, optional
        Input channels forming the drive columns, in order: scalar names, array elements
        ``u[1]`` / ``A[1,2]`` (1-based, row-major), or an array's name for all its elements.
        Default: every Float64/Float32 (Real) input. An FMU without such inputs (or
        ``inputs=[]``) plays drives of shape (K, 0), or ``play(n_samples=K)``.
    outputs : sequence of str, optional
        Output channels forming the response columns, in order (named like the inputs).
        Default: every Float64/Float32 (Real) output.
    step_size : float, optional
        Communication step [s] (model exchange: the drive's step). Default: the FMU's default
        experiment step size; an FMU without one needs it (``--step-size SECONDS`` on the
        command line). A step that disagrees with what the FMU declares warns
        (:class:`~dfid_fmi.errors.StepSizeWarning`, see :mod:`dfid_fmi.rig.stepsize`).
    start_values : mapping, optional
        Parameter (or input start) values set before initialization, by variable name; an array
        takes a sequence or a text ``"1,2,3,4"`` in row-major order, of its shape's length.
        Structural parameters are set first, in configuration mode, and size the arrays.
    playback : {"fast", "fmpy"}
        ``"fast"`` (default) runs the batch in a numba loop calling the FMU's C functions
        directly; ``"fmpy"`` uses fmpy's Python wrappers (slower, for comparison; same result).
    start_time : float, optional
        Time of row 0 [s]. Default: the default experiment's start time, else 0.
    interface : {"auto", "cs", "me"}
        Which FMI interface to play: "auto" (default) takes co-simulation when the FMU has it,
        else model exchange.
    me_substeps : int, optional
        Model exchange only (ignored for co-simulation): RK4 sub-steps per step (default
        :data:`~dfid_fmi.rig.me.DEFAULT_ME_SUBSTEPS` = 4).
    check_divergence : bool
        Stop a play whose response diverges with :class:`~dfid_fmi.errors.DivergenceError`
        (default True; the rule is in :mod:`dfid_fmi.rig.divergence`). A model-exchange state that
        becomes NaN/inf always stops the play (the integration cannot go on).
    check_repeatability : bool
        Play the probe drive of :mod:`dfid_fmi.rig.repeat` twice when opening (default True) and
        fall back to a reset or a new instance per play when the second play differs. With False
        the FMU's declaration (``canGetAndSetFMUstate``) alone picks the mode.

    Attributes
    ----------
    inputs, outputs : tuple of str
        The channel names (array elements as ``u[1]``, ``A[1,2]``).
    kind : str
        "cs" or "me".
    me_substeps : int or None
        RK4 sub-steps per step (model exchange).
    units : dict
        ``{channel: unit}`` as declared.
    reset_mode : {"state", "reset", "reinstantiate"}
        How every play brings the FMU back to its initial state (:mod:`dfid_fmi.rig.repeat`):
        restore the saved FMU state, reset and initialize again, or free the instance and create
        a new one.
    repeatability_checked : bool
        Whether the probe confirmed that ``reset_mode`` repeats the first play bit for bit (False
        when the check was switched off, or the probe drive itself made the FMU fail).

    Raises
    ------
    FmuLoadError, FmuKindError, VariableError, DfidConfigError
        With a message naming the file, variable or parameter.
    NotRepeatableError
        The FMU does not repeat the probe's response even from a new instance.
    """

    def __init__(self, path: str | os.PathLike, inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None, step_size: float | None = None,
                 start_values: Mapping[str, object] | None = None, *, playback: str = "fast",
                 start_time: float | None = None, interface: str = "auto", me_substeps: int | None = None,
                 check_divergence: bool = True, check_repeatability: bool = True):
        self.path = Path(path)
        self._fmi = None
        self._tmpdir = None
        self._state = None
        self._messages: list[str] = []
        self._unzip = None
        #: how every play brings the FMU back: "state", "reset" or "reinstantiate" (see dfid_fmi.rig.repeat)
        self.reset_mode = "reset"
        #: whether the probe of dfid_fmi.rig.repeat confirmed reset_mode
        self.repeatability_checked = False
        self._check_options(playback, interface, me_substeps)
        self.playback = playback
        md = read_fmu_description(self.path)
        self.model_description = md
        self.fmi_version = md.fmiVersion
        self._fmi = fmi_adapter(md, self.path, self._log, interface=interface, me_substeps=me_substeps)
        #: "cs" (co-simulation) or "me" (model exchange, integrated with RK4)
        self.kind = self._fmi.kind
        #: RK4 sub-steps per step (model exchange), else None
        self.me_substeps = getattr(self._fmi, "n_sub", None)
        where = f"FMU {self.path.name}"
        self.start_values = dict(start_values or {})
        self._table = VariableTable(md, where, self.start_values)
        self._vars = self._table.by_name
        self._in = self._table.select(inputs, "input", allow_empty=True)
        self._out = self._table.select(outputs, "output")
        self.inputs = tuple(c.name for c in self._in)
        self.outputs = tuple(c.name for c in self._out)
        self.step_size = resolve_step_size(md, self.kind, step_size, where, self.me_substeps or 1)
        de = md.defaultExperiment
        if start_time is None:
            start_time = de.startTime if de is not None and de.startTime is not None else 0.0
        self.start_time = as_seconds(start_time, "start_time")
        self._start_plan = self._table.start_plan(self.start_values)
        self._io = IoPlan.build(self._in, self._out, self._table)
        self._monitor = DivergenceMonitor([c.nominal for c in self._out], enabled=check_divergence)
        self._open(check_repeatability)

    @property
    def units(self) -> dict[str, str]:
        """``{channel: unit}`` of the inputs and outputs as the FMU declares them ('' when none)."""
        def unit(c):
            u = getattr(c.variable, "unit", None)
            declared = getattr(c.variable, "declaredType", None)
            return u or (getattr(declared, "unit", None) if declared is not None else None) or ""
        return {c.name: unit(c) for c in self._in + self._out}

    @property
    def input_range(self) -> dict[str, tuple[float, float]]:
        """``{input: (min, max)}`` for the inputs that declare ``min`` or ``max`` (on the variable or its type)."""
        out = {}
        for c in self._in:
            bounds = []
            for attr, default in (("min", -np.inf), ("max", np.inf)):
                value = getattr(c.variable, attr, None)
                declared = getattr(c.variable, "declaredType", None)
                if value in (None, "") and declared is not None:
                    value = getattr(declared, attr, None)
                try:
                    value = float(value) if value not in (None, "") else default
                except (TypeError, ValueError):
                    value = default
                bounds.append(value if np.isfinite(value) else default)
            if np.isfinite(bounds).any():
                out[c.name] = (bounds[0], bounds[1])
        return out

    # ------------------------------------------------------------------ set-up

    @staticmethod
    def _check_options(playback, interface, me_substeps) -> None:
        if playback not in ("fast", "fmpy"):
            raise DfidConfigError(f"playback must be 'fast' or 'fmpy', got {playback!r}", field="playback")
        if interface not in INTERFACES:
            raise DfidConfigError(f"interface must be one of {list(INTERFACES)}, got {interface!r}",
                                  field="interface")
        if me_substeps is not None:
            check_me_substeps(me_substeps)

    def _log(self, status, message):
        self._messages.append(f"[{_STATUS.get(status, status)}] {message.decode('utf-8', 'replace')}")
        del self._messages[:-50]

    def _open(self, check_repeatability: bool = True):
        import fmpy

        md = self.model_description
        unzip, self._tmpdir = extract_fmu(self.path)
        ident = self._fmi.interface.modelIdentifier
        plat = self._fmi.platform
        lib = Path(unzip, "binaries", plat, ident + fmpy.sharedLibraryExtension)
        if not lib.is_file():
            binaries = Path(unzip, "binaries")
            have = sorted(p.name for p in binaries.glob("*")) if binaries.is_dir() else []
            self.close()
            raise FmuLoadError(f"FMU {self.path} has no binary for this platform ({plat}); it has "
                               f"{have or 'no binaries'}. Rebuild or re-export it for {plat}")
        self._unzip = unzip
        with self._closed_on_failure():
            self._fmi.load(unzip, ident, md.guid)
            self._fmi.initialize(self.start_time, self._start_plan)
            self._read_unselected_inputs()
            if self._fmi.can_save_state:
                self._state = self._fmi.get_state()
            self.reset_mode = "state" if self._state is not None else "reset"
            self._needs_reinit = False
            if check_repeatability:
                self._check_repeatability()

    @contextlib.contextmanager
    def _closed_on_failure(self):
        """Loading, initializing or probing failed: the rig is closed and the error names the FMU."""
        from fmpy.fmi1 import FMICallException

        cwd = os.getcwd()
        try:
            yield
        except (FmuLoadError, VariableError):
            self.close()
            raise
        except Exception as exc:  # noqa: BLE001 - FMICallException and loading errors from fmpy / ctypes
            # fmpy changes into the binary's folder to load it and does not change back when loading
            # fails; close() then deletes that folder and would leave the process in no directory
            os.chdir(cwd)
            msgs = "; ".join(self._messages[-5:])
            self.close()
            what = "failed to initialize" if isinstance(exc, FMICallException) else "cannot be loaded"
            raise FmuLoadError(f"FMU {self.path} {what}: {exc}" + (f" FMU log: {msgs}" if msgs else "")) from None

    def check_repeatability(self) -> None:
        """The probe that ``check_repeatability=True`` plays when opening (see the class), played now.

        For a caller that checks its other inputs before spending the probe's plays: ``dfid run``
        opens the rig with ``check_repeatability=False``, checks its input files, then calls this.
        A refused FMU closes the rig (:class:`~dfid_fmi.errors.NotRepeatableError`)."""
        with self._closed_on_failure():
            self._check_repeatability()

    def _read_unselected_inputs(self) -> None:
        """Array input elements that are not channels keep the value the FMU has after initialization."""
        for group in (self._io.in64, self._io.in32):
            if not group.complete:
                group.buf[:] = self._fmi.get_values(group.dtype, group.vrs.tolist(), group.buf.size)

    def _restore(self):
        """Bring the FMU back to its initial state, the way :attr:`reset_mode` says."""
        mode = self.reset_mode
        if mode == "reinstantiate":
            self._recreate()
        elif mode == "reset" or self._needs_reinit:
            self._fmi.reset()
            self._fmi.initialize(self.start_time, self._start_plan)
        self._needs_reinit = False
        if mode == "state":
            self._fmi.set_state(self._state)
        self._fmi.prepare_play()

    def _recreate(self):
        """Free the instance and create a new one from the unpacked folder, set up and initialized.

        fmpy's ``freeInstance`` also unloads the shared library and an fmpy FMU object keeps its one
        library handle, so the adapter makes a new fmpy object (a new load of the library) and binds
        the fast loop's C functions to it again.
        """
        from fmpy.fmi1 import FMICallException

        self._fmi.close()
        try:
            self._fmi.load(self._unzip, self._fmi.interface.modelIdentifier, self.model_description.guid)
            self._fmi.initialize(self.start_time, self._start_plan)
        except FMICallException:
            raise
        except Exception as exc:  # noqa: BLE001 - loading errors from fmpy / ctypes
            raise FmuLoadError(f"FMU {self.path.name} could not be instantiated again: {exc}") from None

    # ------------------------------------------------------------------ repeatability

    def _probe_play(self, drive: np.ndarray, restore: bool) -> tuple[np.ndarray, tuple[int, str] | None]:
        """One play of the probe drive (after :meth:`_restore` when ``restore``).

        Returns the response and None, or, when the FMU failed, the row and what failed.
        """
        from fmpy.fmi1 import FMICallException

        out = np.zeros((drive.shape[0], len(self.outputs)), dtype=np.float64)
        quiet = DivergenceMonitor(self._monitor.nominal, enabled=False)
        play = self._fmi.play_fast if self.playback == "fast" else self._fmi.play_fmpy
        try:
            if restore:
                self._restore()
            else:
                self._fmi.prepare_play()
        except FMICallException as exc:
            self._needs_reinit = True
            return out, (0, f"bringing it back to its initial state failed: {exc}")
        status, k, phase, _ = play(self._io, drive, out, self.start_time, self.step_size, quiet)
        if status != 0 or phase != 0:
            self._needs_reinit = True
            return out, (k, f"play 2 failed at sample {k}, t = {self.start_time + k * self.step_size:g} s")
        return out, None

    def _probe(self) -> np.ndarray:
        """The probe drive of :func:`~dfid_fmi.rig.repeat.probe_drive` for this rig's inputs."""
        centers = np.zeros(len(self._in))
        for group in (self._io.in64, self._io.in32):
            if group.vrs.size:
                try:
                    values = np.asarray(self._fmi.get_values(group.dtype, group.vrs.tolist(), group.buf.size),
                                        dtype=np.float64)
                except Exception:  # noqa: BLE001 - an FMU that does not answer for its inputs: probe around 0
                    continue
                sel = group.cols >= 0
                centers[group.cols[sel]] = values[sel]
        declared = self.input_range
        ranges = [declared.get(c.name, (-np.inf, np.inf)) for c in self._in]
        return probe_drive(centers, ranges, [c.nominal for c in self._in])

    def _check_repeatability(self) -> None:
        """Play the probe from the fresh instance, then after each way back until one repeats it bit for bit."""
        drive = self._probe()
        first, failed = self._probe_play(drive, restore=False)
        if failed is not None:      # the probe itself makes the FMU fail: nothing to compare
            return
        modes = RESET_MODES[RESET_MODES.index(self.reset_mode):]
        tried = []
        for mode in modes:
            self.reset_mode = mode
            again, failed = self._probe_play(drive, restore=True)
            if failed is None:
                where = first_difference(first, again)
                if where is None:
                    break
                what = "play 2 differed from play 1 at " + difference_text(first, again, where, self.outputs,
                                                                          self.start_time, self.step_size)
            else:
                where, what = (failed[0], None), failed[1]
            tried.append((mode, what, where, first, again))
        else:
            self._refuse(tried[-1])
        self.repeatability_checked = True
        if self.reset_mode != "state" and self._state is not None:
            self._fmi.free_state(self._state)
            self._state = None
        if tried:
            self._say_fallback(tried)

    def _say_fallback(self, tried) -> None:
        failed = [mode for mode, *_ in tried]
        how = {"state": "setting its saved FMU state", "reset": "its reset"}
        subject = " nor ".join(how[m] for m in failed)
        verb = "restores" if len(failed) > 1 else "does not restore"
        subject = f"neither {subject}" if len(failed) > 1 else subject
        then = {"reset": "every play resets and initializes it instead",
                "reinstantiate": "every play re-creates the instance"}[self.reset_mode]
        print(f"FMU {self.path.name}: {subject} {verb} its state ({tried[0][1]}); {then}", file=sys.stderr,
              flush=True)

    def _refuse(self, last) -> None:
        _, what, (k, j), first, again = last
        t = self.start_time + k * self.step_size
        channel = self.outputs[j] if j is not None else None
        values = (float(first[k, j]), float(again[k, j])) if j is not None else ()
        raise NotRepeatableError(
            f"FMU {self.path.name} does not give the same response to the same drive twice, even from a new "
            f"instance ({what}): it cannot be used as a rig", step=k, time=t, channel=channel, values=values)

    # ------------------------------------------------------------------ playback

    def _play(self, drive: np.ndarray) -> np.ndarray:
        from fmpy.fmi1 import FMICallException

        if self._fmi.slave is None:
            raise FmuLoadError(f"FmuRig for {self.path.name} is closed")
        self._messages.clear()
        try:
            self._restore()
        except FMICallException as exc:
            self._needs_reinit = True
            raise StepError(f"FMU {self.path.name} could not be restored to its initial state: {exc}",
                            step=0, time=self.start_time, status="error", messages=self._messages) from None
        out = np.zeros((drive.shape[0], len(self.outputs)), dtype=np.float64)
        play = self._fmi.play_fast if self.playback == "fast" else self._fmi.play_fmpy
        status, k, phase, j = play(self._io, drive, out, self.start_time, self.step_size, self._monitor)
        if status != 0 or phase != 0:
            self._fail(status, k, phase, j, out, drive)
        return out

    def _fail(self, status, k, phase, j, out, drive):
        self._needs_reinit = True
        if phase in (fl.PHASE_DIVERGED, fl.PHASE_STATE):
            raise self._divergence(k, phase, j, out, drive)
        t = self.start_time + k * self.step_size
        msgs = list(self._messages[-5:])
        if phase == fl.PHASE_TERMINATE:
            what, status_name = "the FMU asked to terminate the simulation", "terminate"
        elif phase == fl.PHASE_EVENT:
            what, status_name = ("the FMU asked for event mode (CompletedIntegratorStep), which FmuRig's "
                                 "fixed-step RK4 does not handle"), "event"
        else:
            status_name = _STATUS.get(status, f"illegal status {status}")
            what = f"status {status_name}"
        rows = k + 1 if phase in (fl.PHASE_STEP, fl.PHASE_TERMINATE, fl.PHASE_EVENT) else k
        raise StepError(
            f"FMU {self.path.name} failed at drive row {k} (t = {t:g} s) while {_PHASE[phase]}: {what}"
            + (f". FMU log: {' | '.join(msgs)}" if msgs else "")
            + f". The {rows} response row(s) before it are in .partial_response",
            step=k, time=t, status=status_name, messages=msgs, partial_response=out[:rows].copy())

    def _divergence(self, k, phase, j, out, drive) -> DivergenceError:
        """The :class:`DivergenceError` of a response (``PHASE_DIVERGED``) or state (``PHASE_STATE``)."""
        t = self.start_time + k * self.step_size
        mon = self._monitor
        msgs = list(self._messages[-5:])
        if phase == fl.PHASE_STATE:
            name, value, rows = self._fmi.state_names()[j], float(self._fmi.x[j]), k + 1
            what = f"the continuous state {name!r} became {value} while integrating from t = {t:g} s"
        else:
            name, value, rows = self.outputs[j], float(out[k, j]), k
            what = f"output {name!r} is {value}"
            if np.isfinite(value):
                scale = max(abs(mon.rest[j]), mon.nominal[j]) + mon.drive_peak
                what = (f"output {name!r} = {value:.6g} is more than {DIVERGENCE_FACTOR:.0e} times its scale "
                        f"(|row-0 value| or nominal, plus the drive's peak: {scale:.6g}) and grew more than "
                        f"{GROWTH_FACTOR:.0e}-fold since row {1 << (max(k // 2, 1).bit_length() - 1)}")
        if k == 0 and phase == fl.PHASE_DIVERGED:
            cause = "the FMU's initial output is not finite: check its parameters and start values"
        else:
            cause = self._cause(k, phase, j, out, drive)
        return DivergenceError(
            f"FMU {self.path.name} diverged at drive row {k} (t = {t:g} s): {what}. {cause}. The {rows} "
            "response row(s) before it are in .partial_response",
            step=k, time=t, channel=name, value=value, messages=msgs, partial_response=out[:rows].copy())

    def _cause(self, k, phase, j, out, drive) -> str:
        """The likely cause: replayed with half the (sub-)step, does the divergence shrink?"""
        finer = None
        if phase == fl.PHASE_DIVERGED:
            finer = self._finer_deviation(k, j, drive)
        if finer is not None:
            ratio = abs(out[k, j] - self._monitor.rest[j]) / max(finer, 1e-300)
            solver_first = ratio > 10.0
            evidence = f" (with half the {'sub-' if self.kind == 'me' else ''}step the deviation at that row is " \
                       f"{ratio:.2g} times smaller)" if solver_first else ""
        else:
            solver_first = phase == fl.PHASE_STATE or k < 8 or oscillates(out[:k + 1], j, self._monitor.rest[j])
            evidence = ""
        return likely_cause(self._solver_hint() + evidence, self._parameter_hint(), solver_first)

    def _finer_deviation(self, k, j, drive) -> float | None:
        """|response − rest| of column ``j`` at row ``k`` replayed with half the step (None if that fails)."""
        from fmpy.fmi1 import FMICallException

        if self.kind == "me":
            fine, h, row, n_sub = drive[:k + 1], self.step_size, k, self.me_substeps
        else:
            fine, h, row, n_sub = np.repeat(drive[:k + 1], 2, axis=0)[:2 * k + 1], self.step_size / 2, 2 * k, None
        probe = np.zeros((fine.shape[0], len(self.outputs)))
        quiet = DivergenceMonitor(self._monitor.nominal, enabled=False)
        try:
            self._restore()
            if n_sub is not None:
                self._fmi.n_sub = 2 * n_sub
            status, _, phase, _ = self._fmi.play_fast(self._io, np.ascontiguousarray(fine), probe,
                                                      self.start_time, h, quiet)
        except FMICallException:
            return None
        finally:
            self._needs_reinit = True
            if n_sub is not None:
                self._fmi.n_sub = n_sub
        value = probe[row, j]
        if status != 0 or phase != 0 or not np.isfinite(value):
            return None
        return float(abs(value - self._monitor.rest[j]))

    def _solver_hint(self) -> str:
        h = self.step_size
        if self.kind == "me":
            return (f"FmuRig's RK4 is unstable at the sub-step {h / self.me_substeps:g} s (step {h:g} s / "
                    f"me_substeps {self.me_substeps}): try a larger me_substeps or a smaller --step-size")
        default = declared_step(self.model_description)
        extra = f" (the FMU's default step is {default:g} s)" if default is not None and default < h else ""
        return f"the FMU's solver is unstable at step {h:g} s: try a smaller --step-size (step_size){extra}"

    def _parameter_hint(self) -> str:
        if self.start_values:
            return f"the plant is unstable with the parameters given (start values {self.start_values})"
        return "the plant is unstable with its parameters (check them, or set start_values)"

    def close(self) -> None:
        """Terminate and free the FMU instance and delete its extraction folder (idempotent)."""
        if self._fmi is not None:
            self._fmi.close(self._state)
        self._state = None
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass
