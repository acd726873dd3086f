"""Batch playback loops that call an FMU's own C functions from numba.

The loops receive the FMU's ``fmi2SetReal`` / ``fmi2GetReal`` / ``fmi2DoStep`` (or the FMI 3.0
``fmi3SetFloat64`` / ``fmi3GetFloat64`` / ``fmi3DoStep``) as first-class function values built
from the shared library's addresses, so one compiled loop serves every FMU of a version.
Pointer and ``size_t`` arguments are passed as ``uintp``, the status return as ``int32``, which
is exactly the C calling convention of those functions on the 64-bit platforms fmpy supports.

Each loop follows the sample convention of :mod:`dfid_fmi.rig.base`: for row ``k`` set the
inputs, read the outputs, then step to ``t_k+1`` (the last row is not stepped).
It returns ``(status, k, phase)``: ``status`` 0 when every row was played, else the first
non-OK FMI status, ``k`` the row and ``phase`` 0 = set, 1 = get, 2 = step, 3 = the FMU asked
to terminate.
"""

from __future__ import annotations

import ctypes

import numba
import numba.experimental.function_type  # noqa: F401  (registers typeof for the protocol below)
import numpy as np
from numba import types

_u = types.uintp
SIG_FMI2_SETGET = types.int32(_u, _u, _u, _u)
SIG_FMI2_DOSTEP = types.int32(_u, types.float64, types.float64, types.int32)
SIG_FMI3_SETGET = types.int32(_u, _u, _u, _u, _u)
SIG_FMI3_DOSTEP = types.int32(_u, types.float64, types.float64, types.uint8, _u, _u, _u, _u)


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


@numba.njit(cache=True)
def play_fmi2(set_real, get_real, do_step, component, vr_in, vr_out, drive, out, t0, h):
    n_rows = drive.shape[0]
    n_in = np.uint64(vr_in.size)
    n_out = np.uint64(vr_out.size)
    no_set_prior = np.int32(1)
    for k in range(n_rows):
        st = set_real(component, vr_in.ctypes.data, n_in, drive[k].ctypes.data)
        if st != 0:
            return st, k, 0
        st = get_real(component, vr_out.ctypes.data, n_out, out[k].ctypes.data)
        if st != 0:
            return st, k, 1
        if k < n_rows - 1:
            st = do_step(component, t0 + k * h, h, no_set_prior)
            if st != 0:
                return st, k, 2
    return np.int32(0), n_rows, 0


@numba.njit(cache=True)
def play_fmi3(set_f64, get_f64, do_step, instance, vr_in, vr_out, drive, out, t0, h):
    n_rows = drive.shape[0]
    n_in = np.uint64(vr_in.size)
    n_out = np.uint64(vr_out.size)
    flags = np.zeros(3, dtype=np.uint8)   # eventHandlingNeeded, terminateSimulation, earlyReturn
    last_time = np.zeros(1, dtype=np.float64)
    p_event = flags.ctypes.data
    p_terminate = p_event + np.uint64(1)
    p_early = p_event + np.uint64(2)
    p_time = last_time.ctypes.data
    no_set_prior = np.uint8(1)
    for k in range(n_rows):
        st = set_f64(instance, vr_in.ctypes.data, n_in, drive[k].ctypes.data, n_in)
        if st != 0:
            return st, k, 0
        st = get_f64(instance, vr_out.ctypes.data, n_out, out[k].ctypes.data, n_out)
        if st != 0:
            return st, k, 1
        if k < n_rows - 1:
            st = do_step(instance, t0 + k * h, h, no_set_prior, p_event, p_terminate, p_early, p_time)
            if st != 0:
                return st, k, 2
            if flags[1] != 0:
                return np.int32(0), k, 3
    return np.int32(0), n_rows, 0
