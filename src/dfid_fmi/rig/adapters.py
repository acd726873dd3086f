"""One adapter per FMI version (and kind) for :class:`~dfid_fmi.rig.fmu.FmuRig`.

Everything that differs between FMI 2.0 and FMI 3.0 (fmpy's class, the logger callback, the
spelling of the state, setter and initialization calls, configuration mode, the C functions and
numba loop of the fast playback) lives in one adapter per version: :class:`Fmi2Adapter` and
:class:`Fmi3Adapter` for co-simulation, :class:`~dfid_fmi.rig.me.Fmi2MEAdapter` and
:class:`~dfid_fmi.rig.me.Fmi3MEAdapter` for model exchange. :func:`~dfid_fmi.rig.adapter_choice.fmi_adapter` picks one when
the FMU is opened; :class:`FmuRig` itself is version- and kind-free.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _fastloop as fl

__all__ = ["FmiAdapter", "Fmi2Adapter", "Fmi3Adapter", "INTERFACES", "CS_ADAPTERS"]

#: values of FmuRig's ``interface`` option
INTERFACES = ("auto", "cs", "me")


class FmiAdapter:
    """The calls :class:`FmuRig` makes on an fmpy FMU instance, for one FMI version and kind.

    An adapter owns the fmpy instance (:attr:`slave`, ``None`` until :meth:`load` and after
    :meth:`close`) and translates version-free requests (initialize, save/restore the state,
    set/get values, step, run the numba batch loop or the fmpy loop) into that version's calls.
    Subclasses supply what differs: the fmpy class and logger callback (``_new_slave``), the C
    functions and numba loop of the fast playback (``_fast_kit``, ``_io_args``),
    :meth:`initialize`, :meth:`set_start_value`, the fmpy getters (:meth:`get_values`) and the
    step of the fmpy loop (``_fmpy_step``). Use :func:`~dfid_fmi.rig.adapter_choice.fmi_adapter` to get the adapter for a
    model description.

    Parameters
    ----------
    log : callable
        ``log(status, message)`` with the FMI status (int) and the message (bytes); called by
        the FMU's logger callback.
    md : fmpy ModelDescription, optional
        The FMU's model description (needed by everything but :attr:`platform` and :meth:`close`).
    path : path, optional
        The FMU, for messages.
    """

    #: FMI major version
    major: int = 0
    #: "cs" (co-simulation) or "me" (model exchange)
    kind: str = "cs"
    #: fmpy's name of each call that is the same in every version but for its spelling
    _SLAVE_CALLS: dict[str, str] = {}
    #: the fmpy attribute naming this version's ``binaries/`` sub-folder
    _PLATFORM: str = ""

    def __init__(self, log, md=None, path=None):
        self._log = log
        self.md = md
        self.path = Path(path) if path is not None else None
        self.slave = None
        self._fast = None
        self._fast_loop = None

    # -- supplied per version / kind ----------------------------------------------------------

    def _new_slave(self, unzip: str, model_identifier: str, guid: str) -> None:
        """Create the fmpy instance, assign it to :attr:`slave`, then instantiate it."""
        raise NotImplementedError

    def _fast_kit(self):
        """``(loop, ((c_name, numba_signature), ...))`` of the fast playback."""
        raise NotImplementedError

    def _io_args(self, io) -> tuple:
        """The loop's arguments after the instance for :class:`~dfid_fmi.rig.variables.IoPlan` ``io``."""
        raise NotImplementedError

    def initialize(self, start_time: float, start_plan) -> None:
        """Set up the experiment, apply ``start_plan`` [(variable, value)], initialize."""
        raise NotImplementedError

    def set_start_value(self, var, value) -> None:
        """Set one variable of any type (before initialization); a list for an array."""
        raise NotImplementedError

    def get_values(self, dtype, vrs, n_values: int) -> list:
        """fmpy's get of ``vrs`` (``n_values`` values in all) as Float64 / Float32 (FMI 2.0: Real)."""
        raise NotImplementedError

    def _fmpy_step(self, t: float, t_next: float, h: float) -> tuple[int, int]:
        """Advance one row through fmpy: ``(phase, index)``, phase 0 when done."""
        raise NotImplementedError

    # -- the same for every version -----------------------------------------------------------

    @property
    def interface(self):
        """The model description's part for this kind (``coSimulation`` / ``modelExchange``)."""
        return self.md.coSimulation if self.kind == "cs" else self.md.modelExchange

    @property
    def can_save_state(self) -> bool:
        """Whether the FMU declares it can get and set its state."""
        part = self.interface
        return bool(getattr(part, "canGetAndSetFMUstate", False) or getattr(part, "canGetAndSetFMUState", False))

    @property
    def where(self) -> str:
        return f"FMU {self.path.name}" if self.path is not None else "the FMU"

    @property
    def platform(self) -> str:
        """Name of the ``binaries/`` sub-folder holding this platform's shared library."""
        import fmpy

        return getattr(fmpy, self._PLATFORM)

    def _slave_call(self, request: str):
        return getattr(self.slave, self._SLAVE_CALLS[request])

    def load(self, unzip: str, model_identifier: str, guid: str) -> None:
        """Load the shared library, instantiate the FMU and bind the fast-loop C functions."""
        self._new_slave(unzip, model_identifier, guid)
        loop, functions = self._fast_kit()
        # ``dll`` is fmpy's public ctypes handle of the shared library: the C entry points are
        # looked up on it (fmpy keeps its own references only in the private ``_functions``)
        dll = self.slave.dll
        self._fast = tuple(fl.CFunction(getattr(dll, name), sig) for name, sig in functions)
        self._fast_loop = loop

    def reset(self) -> None:
        """Reset the instance to its just-instantiated state (``fmi2Reset`` / ``fmi3Reset``)."""
        self.slave.reset()

    def get_state(self):
        """Save the FMU state (``GetFMUstate``) and return its handle."""
        return self._slave_call("get_state")()

    def set_state(self, state) -> None:
        """Restore a saved FMU state."""
        self._slave_call("set_state")(state)

    def free_state(self, state) -> None:
        """Free a saved FMU state."""
        self._slave_call("free_state")(state)

    def prepare_play(self) -> None:
        """Called after the FMU was restored and before each play (model exchange: read the states)."""

    def _component(self):
        # ``component`` is fmpy's public instance pointer (fmi2Component / fmi3Instance)
        return np.uint64(self.slave.component)

    def _state_args(self) -> tuple:
        """The loop's arguments after the inputs and outputs (model exchange: the states and RK4 sub-steps)."""
        return ()

    def play_fast(self, io, drive, out, t0: float, h: float, monitor) -> tuple[int, int, int, int]:
        """Run the numba batch loop over ``drive`` into ``out``; ``(status, row, phase, index)``."""
        status, k, phase, j = self._fast_loop(*self._fast, self._component(), *self._io_args(io),
                                              *self._state_args(), drive, out, t0, h, monitor.array)
        return int(status), int(k), int(phase), int(j)

    def play_fmpy(self, io, drive, out, t0: float, h: float, monitor) -> tuple[int, int, int, int]:
        """The batch through fmpy's Python wrappers (slow; for comparison); same result as :meth:`play_fast`."""
        from fmpy.fmi1 import FMICallException

        n = drive.shape[0]
        self._fmpy_begin(t0)
        for k in range(n):
            phase = fl.PHASE_SET
            try:
                self._fmpy_set_inputs(io, drive, k)
                phase = fl.PHASE_GET
                self._fmpy_get_outputs(io, out, k)
                j = monitor.check(out, drive, k)
                if j >= 0:
                    return 0, k, fl.PHASE_DIVERGED, j
                if k < n - 1:
                    phase = fl.PHASE_STEP
                    phase, j = self._fmpy_step(t0 + k * h, t0 + (k + 1) * h, h)
                    if phase != 0:
                        return 0, k, phase, j
            except FMICallException as exc:
                return int(exc.status), k, phase, -1
        return 0, n, 0, -1

    def _fmpy_begin(self, t0: float) -> None:
        """Before the first row of an fmpy-loop play."""

    def _fmpy_set_inputs(self, io, drive, k) -> None:
        for group, setter in ((io.in64, self._setter(np.float64)), (io.in32, self._setter(np.float32))):
            if group.vrs.size:
                sel = group.cols >= 0
                group.buf[sel] = drive[k, group.cols[sel]]
                setter(group.vrs.tolist(), group.buf.tolist())

    def _fmpy_get_outputs(self, io, out, k) -> None:
        for group in (io.out64, io.out32):
            if group.vrs.size:
                values = np.asarray(self.get_values(group.dtype, group.vrs.tolist(), group.buf.size))
                sel = group.cols >= 0
                out[k, group.cols[sel]] = values[sel]

    def _setter(self, dtype):
        return self._slave_call("set_float64" if dtype == np.float64 else "set_float32")

    def close(self, state=None) -> None:
        """Free ``state`` (if given), terminate and free the instance; idempotent, never raises."""
        slave = self.slave
        if slave is None:
            return
        try:
            if state is not None:
                self.free_state(state)
            if getattr(slave, "component", None):
                try:
                    slave.terminate()
                except Exception:  # noqa: BLE001 - an FMU in error state may refuse
                    pass
                slave.freeInstance()
            else:  # the library was loaded but never instantiated
                slave.freeLibrary()
        except Exception:  # noqa: BLE001 - never fail on close
            pass
        finally:
            self.slave = None
            self._fast = None


class Fmi2Adapter(FmiAdapter):
    """FMI 2.0 co-simulation through :class:`fmpy.fmi2.FMU2Slave`."""

    major = 2
    _SLAVE_CALLS = {"get_state": "getFMUstate", "set_state": "setFMUstate", "free_state": "freeFMUstate",
                    "set_float64": "setReal", "get_float64": "getReal", "set_float32": "setReal"}
    _PLATFORM = "platform"  # e.g. linux64
    _FMPY_CLASS = "FMU2Slave"

    def _new_slave(self, unzip, model_identifier, guid):
        import fmpy.fmi2 as f2
        from fmpy import calloc, free

        self.slave = getattr(f2, self._FMPY_CLASS)(guid=guid, unzipDirectory=unzip,
                                                  modelIdentifier=model_identifier, instanceName="dfid")
        cb = f2.fmi2CallbackFunctions()
        cb.logger = f2.fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = f2.fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = f2.fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keep the ctypes callbacks alive as long as the instance
        self.slave.instantiate(callbacks=cb)

    def _logger(self, env, instance_name, status, category, message):
        self._log(status, message)

    def _fast_kit(self):
        return fl.play_fmi2, fl.FMI2_IO + (("fmi2DoStep", fl.SIG_FMI2_DOSTEP),)

    def _io_args(self, io):
        return io.in64.vrs, io.out64.vrs

    def initialize(self, start_time, start_plan):
        self.slave.setupExperiment(startTime=start_time)
        for var, value in start_plan:
            self.set_start_value(var, value)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def set_start_value(self, var, value):
        s = self.slave
        setter = {"Real": s.setReal, "Integer": s.setInteger, "Enumeration": s.setInteger,
                  "Boolean": s.setBoolean, "String": s.setString}[var.type]
        setter([var.valueReference], [value])

    def get_values(self, dtype, vrs, n_values):
        return self.slave.getReal(vrs)

    def do_step(self, t, h):
        """One communication step from ``t`` through fmpy; True when the FMU asks to terminate."""
        self.slave.doStep(t, h)
        return False

    def _fmpy_step(self, t, t_next, h):
        return (fl.PHASE_TERMINATE, -1) if self.do_step(t, h) else (0, -1)


class Fmi3Adapter(FmiAdapter):
    """FMI 3.0 co-simulation through :class:`fmpy.fmi3.FMU3Slave`.

    Structural parameters of the start plan are set in configuration mode
    (``fmi3EnterConfigurationMode`` / ``fmi3ExitConfigurationMode``) before anything else.
    """

    major = 3
    _SLAVE_CALLS = {"get_state": "getFMUState", "set_state": "setFMUState", "free_state": "freeFMUState",
                    "set_float64": "setFloat64", "get_float64": "getFloat64", "set_float32": "setFloat32"}
    _PLATFORM = "platform_tuple"  # e.g. x86_64-linux

    def _new_slave(self, unzip, model_identifier, guid):
        from fmpy.fmi3 import FMU3Slave

        self.slave = FMU3Slave(guid=guid, unzipDirectory=unzip, modelIdentifier=model_identifier,
                               instanceName="dfid")
        self.slave.instantiate(logMessage=self._logger)

    def _logger(self, env, status, category, message):
        self._log(status, message)

    def _fast_kit(self):
        return fl.play_fmi3, fl.FMI3_IO + (("fmi3DoStep", fl.SIG_FMI3_DOSTEP),)

    def _io_args(self, io):
        return (io.arrays(),)

    def apply_start_plan(self, start_plan) -> None:
        """Set the structural parameters in configuration mode, then the other start values."""
        structural = [(v, x) for v, x in start_plan if v.causality == "structuralParameter"]
        if structural:
            self.slave.enterConfigurationMode()
            for var, value in structural:
                self.set_start_value(var, value)
            self.slave.exitConfigurationMode()
        for var, value in start_plan:
            if var.causality != "structuralParameter":
                self.set_start_value(var, value)

    def initialize(self, start_time, start_plan):
        self.apply_start_plan(start_plan)
        self.slave.enterInitializationMode(startTime=start_time)
        self.slave.exitInitializationMode()

    def set_start_value(self, var, value):
        t = var.type
        values = list(value) if isinstance(value, list) else [value]
        getattr(self.slave, "set" + ("Int64" if t == "Enumeration" else t))([var.valueReference], values)

    def get_values(self, dtype, vrs, n_values):
        getter = self.slave.getFloat64 if dtype == np.float64 else self.slave.getFloat32
        return getter(vrs, n_values)

    def do_step(self, t, h):
        """One communication step from ``t`` through fmpy; True when the FMU asks to terminate."""
        return bool(self.slave.doStep(t, h)[1])  # (event, terminateSimulation, earlyReturn, last time)

    def _fmpy_step(self, t, t_next, h):
        return (fl.PHASE_TERMINATE, -1) if self.do_step(t, h) else (0, -1)


#: the co-simulation adapter per FMI major version
CS_ADAPTERS = {2: Fmi2Adapter, 3: Fmi3Adapter}
