"""The numba model-exchange loop against fake FMI functions (numba cfuncs): states that blow up, events.

The fake "FMU" keeps its continuous state in a float64 buffer whose address is the instance
pointer; der(x) = rate * x, so RK4 multiplies x by 1 + z + z^2/2 + z^3/6 + z^4/24 (z = rate * dt)
per sub-step and overflows after a predictable number of rows.
"""

import numpy as np
import pytest
from numba import carray, cfunc, types

from dfid_fmi.rig import _fastloop as fl
from dfid_fmi.rig.divergence import DivergenceMonitor

_P = types.CPointer(types.float64)
_I = types.CPointer(types.int32)
RATE = 1000.0


@cfunc(types.int32(types.uintp, types.float64))
def _set_time(inst, t):
    return 0


@cfunc(types.int32(_P, _P, types.uintp))
def _set_x(inst, x, n):
    for i in range(n):
        inst[i] = x[i]
    return 0


@cfunc(types.int32(_P, _P, types.uintp))
def _get_dx(inst, dx, n):
    for i in range(n):
        dx[i] = RATE * inst[i]
    return 0


@cfunc(types.int32(_P, types.int32, _I, _I))
def _completed(inst, no_set_prior, enter_event, terminate):
    enter_event[0] = 1 if inst[1] > 0.5 else 0    # state 2 (constant) asks for an event when > 0.5
    terminate[0] = 0
    return 0


@cfunc(types.int32(_P, types.uintp, types.uintp, _P))
def _set_real(inst, vr, n, values):
    return 0


@cfunc(types.int32(_P, types.uintp, types.uintp, _P))
def _get_real(inst, vr, n, values):
    out = carray(values, (n,))
    for i in range(n):
        out[i] = 0.0
    return 0


def _functions():
    sigs = (fl.SIG_SET_TIME, fl.SIG_STATES, fl.SIG_STATES, fl.SIG_FMI2_COMPLETED, fl.SIG_FMI2_SETGET,
            fl.SIG_FMI2_SETGET)
    return tuple(fl.CFunction(f.ctypes, s) for f, s in zip((_set_time, _set_x, _get_dx, _completed, _set_real,
                                                           _get_real), sigs))


def _play(x0, n_rows=400, h=0.01, n_sub=1):
    inst = np.zeros(2)
    x = np.array(x0, dtype=np.float64)
    out = np.zeros((n_rows, 1))
    status, k, phase, j = fl.play_me2(*_functions(), np.uint64(inst.ctypes.data), np.zeros(0, np.uint32),
                                      np.array([1], np.uint32), x, n_sub, np.zeros((n_rows, 0)), out, 0.0, h,
                                      DivergenceMonitor([1.0]).array)
    return int(status), int(k), int(phase), int(j), x


def _rk4_reference(x, h, n_sub, rows):
    """x after the step from each row, by the textbook RK4 in plain Python floats."""
    after, dt = [], h / n_sub
    for _ in range(rows):
        for _ in range(n_sub):
            k1 = RATE * x
            k2 = RATE * (x + 0.5 * dt * k1)
            k3 = RATE * (x + 0.5 * dt * k2)
            k4 = RATE * (x + dt * k3)
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        after.append(x)
    return after


@pytest.mark.slow
def test_state_overflow_is_reported_with_its_index():
    status, k, phase, j, x = _play([1.0, 0.0])
    assert (status, phase, j) == (0, fl.PHASE_STATE, 0) and not np.isfinite(x[0])
    with np.errstate(over="ignore", invalid="ignore"):
        ref = np.array(_rk4_reference(np.float64(1.0), 0.01, 1, 400))
    assert k == int(np.argmax(~np.isfinite(ref)))          # the row whose step overflowed
    assert 100 < k < 120


def test_event_request_stops_the_play():
    status, k, phase, j, _ = _play([1e-3, 1.0], n_rows=10)
    assert (status, k, phase) == (0, 0, fl.PHASE_EVENT)


@pytest.mark.parametrize("n_sub", [1, 3])
def test_rk4_arithmetic_is_the_textbook_one(n_sub):
    status, k, phase, j, x = _play([1.0, 0.0], n_rows=50, h=0.001, n_sub=n_sub)
    assert (status, phase) == (0, 0)
    assert x[0] == _rk4_reference(1.0, 0.001, n_sub, 49)[-1]


@cfunc(types.int32(_P, _P, types.uintp))
def _get_dx_fails_second_call(inst, dx, n):
    inst[2] += 1.0                     # call counter, past the n states the loop sets
    for i in range(n):
        dx[i] = RATE * inst[i]
    return 3 if inst[2] == 2.0 else 0


def test_a_failed_get_derivatives_is_not_overwritten_by_the_next_set_time():
    funcs = list(_functions())
    funcs[2] = fl.CFunction(_get_dx_fails_second_call.ctypes, fl.SIG_STATES)
    inst = np.zeros(3)
    out = np.zeros((10, 1))
    status, k, phase, j = fl.play_me2(*funcs, np.uint64(inst.ctypes.data), np.zeros(0, np.uint32),
                                      np.array([1], np.uint32), np.array([1e-3, 0.0]), 1, np.zeros((10, 0)), out,
                                      0.0, 0.001, DivergenceMonitor([1.0]).array)
    assert int(status) == 3 and int(k) == 0        # the error of the second evaluation, in the first step
