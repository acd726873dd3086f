"""Batch playback loops that call an FMU's own C functions from numba.

The loops receive the FMU's C functions (``fmi2SetReal`` / ``fmi2GetReal`` / ``fmi2DoStep``, the
FMI 3.0 ``fmi3SetFloat64`` / ``fmi3GetFloat64`` / ``fmi3SetFloat32`` / ``fmi3GetFloat32`` /
``fmi3DoStep``, and for model exchange ``SetTime`` / ``SetContinuousStates`` / ``GetDerivatives``
/ ``CompletedIntegratorStep``) as first-class function values built from the shared library's
addresses, so one compiled loop serves every FMU of a version and kind. Pointer and ``size_t``
arguments are passed as ``uintp``, the status return as ``int32``, which is exactly the C calling
convention of those functions on the 64-bit platforms fmpy supports.

Each loop follows the sample convention of :mod:`dfid_fmi.rig.base`: for row ``k`` set the
inputs, read the outputs, then step to ``t_k+1`` (the last row is not stepped). After reading
row ``k`` the loop runs :func:`~dfid_fmi.rig.divergence.check_row` on it.

The four loops are one loop body (:func:`_player`) specialised per FMI version and kind.

Every loop returns ``(status, k, phase, j)``: ``status`` 0 when every row was played, else the
first non-OK FMI status; ``k`` the row; ``phase`` one of the ``PHASE_*`` codes below; ``j`` the
response column (phase ``PHASE_DIVERGED``) or state index (``PHASE_STATE``), else -1.

The FMI 3.0 loops stage inputs and outputs through the buffers of
:class:`~dfid_fmi.rig.variables.IoPlan` (arrays are set and got whole; Float32 values are cast at
the boundary). The model-exchange loops integrate with the classical fixed-step RK4 over
``n_sub`` sub-steps per row, the inputs held; ``CompletedIntegratorStep`` is called after each
sub-step.
"""

from __future__ import annotations

import ctypes

import numba
import numba.experimental.function_type  # noqa: F401  (registers typeof for the protocol below)
import numpy as np
from numba import types

from .divergence import check_row

PHASE_SET, PHASE_GET, PHASE_STEP, PHASE_TERMINATE, PHASE_DIVERGED, PHASE_STATE, PHASE_EVENT = range(7)

_u = types.uintp
SIG_FMI2_SETGET = types.int32(_u, _u, _u, _u)
SIG_FMI2_DOSTEP = types.int32(_u, types.float64, types.float64, types.int32)
SIG_FMI3_SETGET = types.int32(_u, _u, _u, _u, _u)
SIG_FMI3_DOSTEP = types.int32(_u, types.float64, types.float64, types.uint8, _u, _u, _u, _u)
SIG_SET_TIME = types.int32(_u, types.float64)
SIG_STATES = types.int32(_u, _u, _u)                              # (instance, double *x, size_t nx)
SIG_FMI2_COMPLETED = types.int32(_u, types.int32, _u, _u)
SIG_FMI3_COMPLETED = types.int32(_u, types.uint8, _u, _u)

#: (C name, signature) of the set/get functions of the FMI 2.0 and FMI 3.0 loops, in their argument order
FMI2_IO = (("fmi2SetReal", SIG_FMI2_SETGET), ("fmi2GetReal", SIG_FMI2_SETGET))
FMI3_IO = (("fmi3SetFloat64", SIG_FMI3_SETGET), ("fmi3GetFloat64", SIG_FMI3_SETGET),
           ("fmi3SetFloat32", SIG_FMI3_SETGET), ("fmi3GetFloat32", SIG_FMI3_SETGET))


class CFunction(types.WrapperAddressProtocol):
    """A C function pointer with a numba signature, callable from ``@njit`` code."""

    def __init__(self, cfunc, signature):
        self._cfunc = cfunc  # keep the ctypes object (and its library) alive
        self._address = ctypes.cast(cfunc, ctypes.c_void_p).value
        self._signature = signature

    def __wrapper_address__(self):
        return self._address

    def signature(self):
        return self._signature


# ---------------------------------------------------------------------- array helpers

@numba.njit(cache=True, inline="always")
def _stage_in(drive, k, buf, cols):
    for i in range(buf.size):
        c = cols[i]
        if c >= 0:
            buf[i] = drive[k, c]


@numba.njit(cache=True, inline="always")
def _unstage_out(buf, cols, out, k):
    for i in range(buf.size):
        c = cols[i]
        if c >= 0:
            out[k, c] = buf[i]


@numba.njit(cache=True, inline="always")
def _group(vrs, buf):
    """(vrs pointer, number of vrs, buffer pointer, number of values) of a staging group."""
    return vrs.ctypes.data, np.uint64(vrs.size), buf.ctypes.data, np.uint64(buf.size)


@numba.njit(cache=True, inline="always")
def _stage(work, x, coef, q):
    """Stage state ``work[4] = x + coef * k_q`` (k_q = ``work[q]``)."""
    for i in range(x.size):
        work[4, i] = x[i] + coef * work[q, i]


@numba.njit(cache=True, inline="always")
def _combine(x, dt, work):
    """The RK4 update ``x += dt/6 (k1 + 2 k2 + 2 k3 + k4)``; the first non-finite index, or -1."""
    bad = -1
    for i in range(x.size):
        x[i] = x[i] + dt / 6.0 * (work[0, i] + 2.0 * work[1, i] + 2.0 * work[2, i] + work[3, i])
        if bad < 0 and not np.isfinite(x[i]):
            bad = i
    return bad


@numba.njit(cache=True, inline="always")
def _stage_times(t_row, t_end, s, n_sub, dt):
    """(start, midpoint, end) of sub-step ``s``; the last one ends exactly at ``t_end``."""
    t = t_row + s * dt
    return t, t + 0.5 * dt, t_end if s == n_sub - 1 else t_row + (s + 1) * dt


# ---------------------------------------------------------------------- the set / get calls of a row

# Inline helpers that call the FMU's C functions take pointers and counts only. An inline helper
# taking arrays costs a reference-count update per array and call (numba copies its arguments), a
# share of the row the RK4 step notices; so the array work and the step's C calls stay in the loop.

@numba.njit(cache=True, inline="always")
def _io_fmi2(f, _f32, component, group, _group32, p_row):
    """``fmi2SetReal`` / ``fmi2GetReal`` of the row at ``p_row`` (``group``: vr pointer, count); OK when none."""
    return f(component, group[0], group[1], p_row) if group[1] > 0 else np.int32(0)


@numba.njit(cache=True, inline="always")
def _io_fmi3(f64, f32, instance, group64, group32, _p_row):
    """The FMI 3.0 Float64 then Float32 set / get of the staging groups; stops at the first non-OK status."""
    st = f64(instance, group64[0], group64[1], group64[2], group64[3]) if group64[1] > 0 else np.int32(0)
    if st == 0 and group32[1] > 0:
        st = f32(instance, group32[0], group32[1], group32[2], group32[3])
    return st


# ---------------------------------------------------------------------- the loop

def _beginning(fmi3: bool, me: bool):
    """The inline ``begin`` of :func:`_player`'s loop: what it does once, before the first row."""
    boolean = np.uint8 if fmi3 else np.int32

    @numba.njit(cache=True, inline="always")
    def begin(set_time, set_x, instance, io, state, t0):
        """Before the first row: (status, the pointer groups of the inputs and outputs, flags, their pointers)."""
        if fmi3:
            vi64, bi64, _, vi32, bi32, _, vo64, bo64, _, vo32, bo32, _ = io
            groups = _group(vi64, bi64), _group(vi32, bi32), _group(vo64, bo64), _group(vo32, bo32)
        else:
            vr_in, vr_out = io                     # (vr pointer, count); FMI 2.0 has no Float32 groups
            i64, o64 = (vr_in.ctypes.data, np.uint64(vr_in.size)), (vr_out.ctypes.data, np.uint64(vr_out.size))
            groups = i64, None, o64, None
        # co-simulation: eventHandlingNeeded, terminateSimulation, earlyReturn; ME: enterEventMode, terminate...
        flags, last_time = np.zeros(3, dtype=boolean), np.zeros(1, dtype=np.float64)
        p_event, size = flags.ctypes.data, np.uint64(flags.itemsize)
        pointers = p_event, p_event + size, p_event + np.uint64(2) * size, last_time.ctypes.data
        st = np.int32(0)
        if me:
            x = state[0]
            st = set_time(instance, t0)
            if st == 0 and x.size > 0:
                st = set_x(instance, x.ctypes.data, np.uint64(x.size))
        return st, groups, flags, pointers

    return begin


def _player(fmi3: bool, me: bool):
    """The batch loop for FMI 3.0 (else 2.0) and model exchange (else co-simulation), as an inline function.

    It takes ``(f0, f1, f2, f3, g0, g1, g2, g3, instance, io, state, drive, out, t0, h, mon)``:
    ``f`` the set/get functions (FMI 2.0: SetReal, GetReal, -, -; FMI 3.0: SetFloat64,
    GetFloat64, SetFloat32, GetFloat32), ``g`` the step functions (co-simulation: DoStep, -, -, -;
    model exchange: SetTime, SetContinuousStates, GetDerivatives, CompletedIntegratorStep; ``None``
    where there is none), ``io`` ``(vr_in, vr_out)`` (FMI 2.0) or the 12 staging arrays (FMI 3.0),
    ``state`` ``()`` or ``(x, n_sub)`` (model exchange). ``fmi3`` and ``me`` are constants of the
    closure: numba prunes the branches of the other versions and kinds before typing, so each loop
    compiles to its own code alone. The cached loops are the module-level functions calling it:
    numba cannot cache a closure over jitted functions across processes (their pickles differ).
    """
    boolean = np.uint8 if fmi3 else np.int32     # the FMI version's Boolean
    begin, io_calls = _beginning(fmi3, me), _io_fmi3 if fmi3 else _io_fmi2
    flagged = fmi3 or me                         # fmi2DoStep has no flags

    @numba.njit(cache=True, inline="always")
    def play(f0, f1, f2, f3, g0, g1, g2, g3, instance, io, state, drive, out, t0, h, mon):
        n_rows = drive.shape[0]
        st, (i64, i32, o64, o32), flags, (p_event, p_terminate, p_early, p_time) = begin(g0, g1, instance, io,
                                                                                         state, t0)
        if st != 0:
            return st, 0, PHASE_SET, -1
        if fmi3:
            _, bi64, ci64, _, bi32, ci32, _, bo64, co64, _, bo32, co32 = io
        if me:
            x, n_sub = state
            n, dt, work = np.uint64(x.size), h / n_sub, np.zeros((5, x.size))     # k1 .. k4, stage state
            p_x, p_k, step = x.ctypes.data, work.ctypes.data, np.uint64(8 * x.size)
        for k in range(n_rows):
            if fmi3:
                _stage_in(drive, k, bi64, ci64)
                _stage_in(drive, k, bi32, ci32)
            st = io_calls(f0, f2, instance, i64, i32, drive[k].ctypes.data)
            if st != 0:
                return st, k, PHASE_SET, -1
            st = io_calls(f1, f3, instance, o64, o32, out[k].ctypes.data)
            if st != 0:
                return st, k, PHASE_GET, -1
            if fmi3:
                _unstage_out(bo64, co64, out, k)
                _unstage_out(bo32, co32, out, k)
            j = check_row(out, drive, k, mon)
            if j >= 0:
                return np.int32(0), k, PHASE_DIVERGED, j
            if k == n_rows - 1:
                break
            if me:
                for s in range(n_sub):
                    t, t_mid, t_next = _stage_times(t0 + k * h, t0 + (k + 1) * h, s, n_sub, dt)
                    for q in range(4):
                        if q > 0:
                            _stage(work, x, dt if q == 3 else 0.5 * dt, q - 1)
                            if st == 0 and q != 2:       # a failed GetDerivatives must not be overwritten
                                st = g0(instance, t_next if q == 3 else t_mid)
                            if st == 0 and n > 0:
                                st = g1(instance, p_k + np.uint64(4) * step, n)
                        if st == 0 and n > 0:
                            st = g2(instance, p_k + np.uint64(q) * step, n)
                    bad = _combine(x, dt, work)
                    if st == 0 and n > 0:
                        st = g1(instance, p_x, n)
                    if st == 0 and bad >= 0:
                        return np.int32(0), k, PHASE_STATE, bad
                    if st == 0:
                        st = g3(instance, boolean(1), p_event, p_terminate)
                    if st != 0 or flags[0] != 0 or flags[1] != 0:
                        break
            elif fmi3:
                st = g0(instance, t0 + k * h, h, np.uint8(1), p_event, p_terminate, p_early, p_time)
            else:
                st = g0(instance, t0 + k * h, h, np.int32(1))      # noSetFMUStatePriorToCurrentPoint
            if st != 0:
                return st, k, PHASE_STEP, -1
            if flagged and (flags[1] != 0 or (me and flags[0] != 0)):
                return np.int32(0), k, PHASE_TERMINATE if flags[1] != 0 else PHASE_EVENT, -1
        return np.int32(0), n_rows, 0, -1

    return play


_cs2, _cs3, _me2, _me3 = _player(False, False), _player(True, False), _player(False, True), _player(True, True)


@numba.njit(cache=True)
def play_fmi2(set_real, get_real, do_step, component, vr_in, vr_out, drive, out, t0, h, mon):
    return _cs2(set_real, get_real, None, None, do_step, None, None, None, component, (vr_in, vr_out), (),
                drive, out, t0, h, mon)


@numba.njit(cache=True)
def play_fmi3(set64, get64, set32, get32, do_step, instance, io, drive, out, t0, h, mon):
    return _cs3(set64, get64, set32, get32, do_step, None, None, None, instance, io, (), drive, out, t0, h, mon)


@numba.njit(cache=True)
def play_me2(set_time, set_x, get_dx, completed, set_real, get_real, component, vr_in, vr_out,
             x, n_sub, drive, out, t0, h, mon):
    return _me2(set_real, get_real, None, None, set_time, set_x, get_dx, completed, component, (vr_in, vr_out),
                (x, n_sub), drive, out, t0, h, mon)


@numba.njit(cache=True)
def play_me3(set_time, set_x, get_dx, completed, set64, get64, set32, get32, instance, io,
             x, n_sub, drive, out, t0, h, mon):
    return _me3(set64, get64, set32, get32, set_time, set_x, get_dx, completed, instance, io, (x, n_sub),
                drive, out, t0, h, mon)
