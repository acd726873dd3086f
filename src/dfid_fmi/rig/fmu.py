"""FmuRig: play drives through an FMI 2.0 / 3.0 co-simulation FMU at close to C speed."""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath
from typing import Mapping, Sequence

import numpy as np

from ..errors import FmuKindError, FmuLoadError, StepError, VariableError
from .base import Rig, _select

__all__ = ["FmuRig", "read_fmu_description"]

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
_REAL_TYPES = ("Real", "Float64")
_PHASE = {0: "setting the inputs", 1: "reading the outputs", 2: "stepping", 3: "stepping"}


def _check_zip(path: Path) -> list[str]:
    """Reject missing, corrupt or unsafe FMU archives; return the member names."""
    if not path.exists():
        raise FmuLoadError(f"FMU file not found: {path}")
    if path.is_dir():
        return []
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            bad = zf.testzip()
    except zipfile.BadZipFile as exc:
        raise FmuLoadError(f"{path} is not an FMU: not a valid zip archive ({exc})") from exc
    except OSError as exc:
        raise FmuLoadError(f"cannot read FMU {path}: {exc}") from exc
    if bad is not None:
        raise FmuLoadError(f"{path} is corrupt: the zip entry {bad!r} fails its CRC check")
    for name in names:
        p = PurePosixPath(name.replace("\\", "/"))
        if p.is_absolute() or ".." in p.parts or (p.parts and p.parts[0].endswith(":")):
            raise FmuLoadError(f"{path} is unsafe: the zip entry {name!r} would be extracted outside "
                               "the extraction folder; refusing to extract it")
    if "modelDescription.xml" not in names:
        raise FmuLoadError(f"{path} is not an FMU: it has no modelDescription.xml at its root")
    return names


def read_fmu_description(path: str | os.PathLike):
    """Read an FMU's model description after checking the archive is sound and safe.

    Raises
    ------
    FmuLoadError
        Missing file, not a zip, CRC failure, entries escaping the folder, bad XML.
    """
    from fmpy import read_model_description

    path = Path(path)
    _check_zip(path)
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds; name the file
        raise FmuLoadError(f"cannot read the model description of {path}: {exc}") from exc


class FmuRig(Rig):
    """A test rig simulated by an FMI 2.0 or 3.0 co-simulation FMU.

    The FMU is instantiated once and initialized once; its initial state is saved with
    ``GetFMUstate`` and restored before every :meth:`play` (or, for FMUs that cannot save state,
    reset and initialized again), so each batch starts from the same state and gives bit-identical
    responses for the same drive. See :mod:`dfid_fmi.rig.base` for the sample convention.

    Parameters
    ----------
    path : path
        The ``.fmu`` file (or a folder holding an extracted FMU).
    inputs : sequence of str, optional
        Input variables forming the drive columns, in order. Default: every real input.
    outputs : sequence of str, optional
        Output variables forming the response columns, in order. Default: every real output.
    step_size : float, optional
        Communication step [s]. Default: the FMU's default experiment step size.
    start_values : mapping, optional
        Parameter (or input start) values set before initialization, by variable name.
    playback : {"fast", "fmpy"}
        ``"fast"`` (default) runs the batch in a numba loop calling the FMU's C functions
        directly; ``"fmpy"`` uses fmpy's Python wrappers (slower, for comparison).
    start_time : float, optional
        Time of row 0 [s]. Default: the default experiment's start time, else 0.

    Raises
    ------
    FmuLoadError, FmuKindError, VariableError
        With a message naming the file or variable.
    """

    def __init__(self, path: str | os.PathLike, inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None, step_size: float | None = None,
                 start_values: Mapping[str, object] | None = None, *, playback: str = "fast",
                 start_time: float | None = None):
        self.path = Path(path)
        if playback not in ("fast", "fmpy"):
            raise ValueError(f"playback must be 'fast' or 'fmpy', got {playback!r}")
        self.playback = playback
        self._fmu = None
        self._tmpdir = None
        self._state = None
        self._messages: list[str] = []
        md = read_fmu_description(self.path)
        self.model_description = md
        self.fmi_version = md.fmiVersion
        self._major = int(md.fmiVersion.split(".")[0])
        if self._major not in (2, 3):
            raise FmuKindError(f"{self.path} is an FMI {md.fmiVersion} FMU; FmuRig plays FMI 2.0 and "
                               "3.0 co-simulation FMUs")
        if md.coSimulation is None:
            kinds = [k for k, p in (("model exchange", md.modelExchange),
                                    ("scheduled execution", getattr(md, "scheduledExecution", None))) if p]
            raise FmuKindError(f"{self.path} is a {' and '.join(kinds) or 'non-co-simulation'}-only FMU; "
                               "FmuRig plays co-simulation FMUs (FMI 2.0 or 3.0). Export the model as "
                               "co-simulation (with its own solver) to use it as a rig")
        self._vars = {v.name: v for v in md.modelVariables}
        real_in = [v.name for v in md.modelVariables if v.causality == "input" and v.type in _REAL_TYPES]
        real_out = [v.name for v in md.modelVariables if v.causality == "output" and v.type in _REAL_TYPES]
        where = f"FMU {self.path.name}"
        self.inputs = _select(inputs, real_in, "input", where, {"output": real_out})
        self.outputs = _select(outputs, real_out, "output", where, {"input": real_in})
        self._vr_in = np.array([self._vars[n].valueReference for n in self.inputs], dtype=np.uint32)
        self._vr_out = np.array([self._vars[n].valueReference for n in self.outputs], dtype=np.uint32)
        de = md.defaultExperiment
        if step_size is None:
            step_size = de.stepSize if de is not None and de.stepSize is not None else None
            if step_size is None:
                raise ValueError(f"{where} declares no default step size: pass step_size (in seconds)")
        step_size = float(step_size)
        if not (np.isfinite(step_size) and step_size > 0):
            raise ValueError(f"step_size must be a positive number of seconds, got {step_size}")
        self.step_size = step_size
        if start_time is None:
            start_time = de.startTime if de is not None and de.startTime is not None else 0.0
        self.start_time = float(start_time)
        self.start_values = dict(start_values or {})
        self._start_plan = [self._plan_start_value(n, v) for n, v in self.start_values.items()]
        self._open()

    # ------------------------------------------------------------------ set-up

    def _plan_start_value(self, name, value):
        var = self._vars.get(name)
        if var is None:
            params = [v.name for v in self.model_description.modelVariables if v.causality == "parameter"]
            raise VariableError(f"FMU {self.path.name} has no variable named {name!r} to set; its "
                                f"parameters are {params}")
        if var.causality not in ("parameter", "input", "structuralParameter") or var.variability == "constant":
            raise VariableError(f"variable {name!r} of FMU {self.path.name} is a {var.causality} "
                                f"({var.variability}) and cannot be given a start value")
        try:
            if var.type in ("Real", "Float64", "Float32"):
                value = float(value)
            elif var.type in ("Integer", "Int32", "Int64", "Int16", "Int8", "UInt32", "UInt64",
                              "UInt16", "UInt8", "Enumeration"):
                if isinstance(value, str):
                    value = int(value)
                if float(value) != int(value):
                    raise ValueError("not an integer")
                value = int(value)
            elif var.type == "Boolean":
                if isinstance(value, str):
                    low = value.strip().lower()
                    if low not in ("true", "false", "1", "0"):
                        raise ValueError("not a boolean")
                    value = low in ("true", "1")
                value = bool(value)
            elif var.type == "String":
                value = str(value)
            else:
                raise VariableError(f"variable {name!r} has type {var.type}, which cannot be set here")
        except (TypeError, ValueError) as exc:
            raise VariableError(f"start value {value!r} for {name!r} ({var.type}) of FMU "
                                f"{self.path.name} is invalid: {exc}") from None
        return var, value

    def _log(self, status, message):
        self._messages.append(f"[{_STATUS.get(status, status)}] {message.decode('utf-8', 'replace')}")
        del self._messages[:-50]

    def _logger2(self, env, instance_name, status, category, message):
        self._log(status, message)

    def _logger3(self, env, status, category, message):
        self._log(status, message)

    # fmpy spells the state calls getFMUstate (FMI 2.0) and getFMUState (FMI 3.0)
    def _state_call(self, verb, *args):
        return getattr(self._fmu, verb + ("FMUstate" if self._major == 2 else "FMUState"))(*args)

    def _open(self):
        import fmpy
        from fmpy.fmi1 import FMICallException

        md = self.model_description
        if self.path.is_dir():
            unzip = str(self.path)
        else:
            self._tmpdir = tempfile.mkdtemp(prefix="dfid_fmu_")
            with zipfile.ZipFile(self.path) as zf:
                zf.extractall(self._tmpdir)
            unzip = self._tmpdir
        ident = md.coSimulation.modelIdentifier
        plat = fmpy.platform if self._major == 2 else fmpy.platform_tuple
        lib = Path(unzip, "binaries", plat, ident + fmpy.sharedLibraryExtension)
        if not lib.is_file():
            have = sorted(p.name for p in Path(unzip, "binaries").glob("*")) if Path(unzip, "binaries").is_dir() else []
            self.close()
            raise FmuLoadError(f"FMU {self.path} has no binary for this platform ({plat}); it has "
                               f"{have or 'no binaries'}. Rebuild or re-export it for {plat}")
        try:
            if self._major == 2:
                from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
                from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
                from fmpy import calloc, free

                fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident,
                                instanceName="dfid")
                self._fmu = fmu
                cb = fmi2CallbackFunctions()
                cb.logger = fmi2CallbackLoggerTYPE(self._logger2)
                cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                self._callbacks = cb
                fmu.instantiate(callbacks=cb)
            else:
                from fmpy.fmi3 import FMU3Slave

                fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident,
                                instanceName="dfid")
                self._fmu = fmu
                fmu.instantiate(logMessage=self._logger3)
            self._initialize()
            can_state = (getattr(md.coSimulation, "canGetAndSetFMUstate", False)
                         or getattr(md.coSimulation, "canGetAndSetFMUState", False))
            if can_state:
                self._state = self._state_call("get")
        except (FmuLoadError, VariableError):
            self.close()
            raise
        except Exception as exc:  # noqa: BLE001 - FMICallException and loading errors from fmpy / ctypes
            msgs = "; ".join(self._messages[-5:])
            self.close()
            what = "failed to initialize" if isinstance(exc, FMICallException) else "cannot be loaded"
            raise FmuLoadError(f"FMU {self.path} {what}: {exc}" + (f" FMU log: {msgs}" if msgs else "")) from None
        self._needs_reinit = False
        from . import _fastloop as fl

        names, sig_setget, sig_step = ((("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"), fl.SIG_FMI2_SETGET,
                                        fl.SIG_FMI2_DOSTEP) if self._major == 2 else
                                       (("fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep"), fl.SIG_FMI3_SETGET,
                                        fl.SIG_FMI3_DOSTEP))
        self._fast = tuple(fl.CFunction(fmu._functions[n], sig) for n, sig in zip(names, (sig_setget, sig_setget,
                                                                                          sig_step)))

    def _apply_start_values(self):
        fmu = self._fmu
        for var, value in self._start_plan:
            vr = [var.valueReference]
            t = var.type
            if self._major == 2:
                setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Enumeration": fmu.setInteger,
                          "Boolean": fmu.setBoolean, "String": fmu.setString}[t]
            else:
                setter = getattr(fmu, "set" + ("Int64" if t == "Enumeration" else t))
            setter(vr, [value])

    def _initialize(self):
        fmu = self._fmu
        if self._major == 2:
            fmu.setupExperiment(startTime=self.start_time)
            self._apply_start_values()
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        else:
            self._apply_start_values()
            fmu.enterInitializationMode(startTime=self.start_time)
            fmu.exitInitializationMode()

    def _restore(self):
        """Bring the FMU back to its initial state."""
        if self._needs_reinit or self._state is None:
            self._fmu.reset()
            self._initialize()
            self._needs_reinit = False
        if self._state is not None:
            self._state_call("set", self._state)

    # ------------------------------------------------------------------ playback

    def _play(self, drive: np.ndarray) -> np.ndarray:
        from fmpy.fmi1 import FMICallException

        if self._fmu is None:
            raise FmuLoadError(f"FmuRig for {self.path.name} is closed")
        self._messages.clear()
        try:
            self._restore()
        except FMICallException as exc:
            raise StepError(f"FMU {self.path.name} could not be restored to its initial state: {exc}",
                            step=0, time=self.start_time, status="error", messages=self._messages) from None
        out = np.zeros((drive.shape[0], len(self.outputs)), dtype=np.float64)
        if self.playback == "fast":
            from . import _fastloop as fl

            loop = fl.play_fmi2 if self._major == 2 else fl.play_fmi3
            status, k, phase = loop(*self._fast, np.uint64(self._fmu.component), self._vr_in, self._vr_out,
                                    drive, out, self.start_time, self.step_size)
            status, k, phase = int(status), int(k), int(phase)
            if status != 0 or phase == 3:
                self._fail(status, k, phase, out)
        else:
            self._play_fmpy(drive, out)
        return out

    def _play_fmpy(self, drive, out):
        from fmpy.fmi1 import FMICallException

        fmu = self._fmu
        vr_in, vr_out = list(map(int, self._vr_in)), list(map(int, self._vr_out))
        set_, get_ = (fmu.setReal, fmu.getReal) if self._major == 2 else (fmu.setFloat64, fmu.getFloat64)
        t0, h = self.start_time, self.step_size
        n = drive.shape[0]
        for k in range(n):
            phase = 0
            try:
                set_(vr_in, list(drive[k]))
                phase = 1
                out[k] = get_(vr_out)
                if k < n - 1:
                    phase = 2
                    if self._major == 2:
                        fmu.doStep(t0 + k * h, h)
                    else:
                        terminate = fmu.doStep(t0 + k * h, h)[1]
                        if terminate:
                            self._fail(0, k, 3, out)
            except FMICallException as exc:
                self._fail(exc.status, k, phase, out)

    def _fail(self, status, k, phase, out):
        self._needs_reinit = True
        t = self.start_time + k * self.step_size
        msgs = list(self._messages[-5:])
        if phase == 3:
            what = "the FMU asked to terminate the simulation"
            status_name = "terminate"
        else:
            status_name = _STATUS.get(status, f"illegal status {status}")
            what = f"status {status_name}"
        rows = k + 1 if phase == 2 else k
        raise StepError(
            f"FMU {self.path.name} failed at drive row {k} (t = {t:g} s) while {_PHASE[phase]}: {what}"
            + (f". FMU log: {' | '.join(msgs)}" if msgs else "")
            + f". The {rows} response row(s) before it are in .partial_response",
            step=k, time=t, status=status_name, messages=msgs, partial_response=out[:rows].copy())

    def close(self) -> None:
        """Terminate and free the FMU instance and delete its extraction folder (idempotent)."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            try:
                if self._state is not None:
                    getattr(fmu, "freeFMUstate" if self._major == 2 else "freeFMUState")(self._state)
                if getattr(fmu, "component", None):
                    try:
                        fmu.terminate()
                    except Exception:  # noqa: BLE001 - an FMU in error state may refuse
                        pass
                    fmu.freeInstance()
                else:
                    fmu.freeLibrary()
            except Exception:  # noqa: BLE001 - never fail on close
                pass
        self._state = None
        self._fast = None
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass
