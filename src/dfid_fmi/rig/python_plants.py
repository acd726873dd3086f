"""Native-Python (numba) plants with the same variables and arithmetic as the bundled FMUs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

__all__ = ["PythonPlant", "PLANTS"]


@dataclass(frozen=True)
class PythonPlant:
    """A plant kernel plus the variable metadata an :class:`~dfid_fmi.PythonRig` needs.

    ``kernel(drive, params, out, h)`` plays every row of ``drive`` (K, n_inputs) into ``out``
    (K, n_outputs) with the sample convention of :mod:`dfid_fmi.rig.base` and returns
    ``(status, k)``: 0 and K on success, else a non-zero code and the failing row.
    """

    name: str
    inputs: tuple
    outputs: tuple
    #: parameter name -> (type, default); the order is the order of the kernel's params array
    parameters: dict
    default_step_size: float
    kernel: Callable
    units: dict = field(default_factory=dict)
    #: kernel status code -> explanation
    failures: dict = field(default_factory=dict)
    #: input name -> (min, max) the plant declares (its actuators' authority), like an FMU's min/max
    input_range: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- shared integrator

def _held_force_player(acc):
    """A numba function playing a drive through a mass driven by a held force.

    Returns ``play(drive, out, y, v, dt, n_sub, p) -> (status, k)``: from the state ``(y, v)``,
    for each drive row ``k`` (force ``F = drive[k, 0]``) it writes ``y``, ``v`` and
    ``acc(F, y, v, p)`` into as many of the columns of ``out[k]`` as there are (the sample
    convention of :mod:`dfid_fmi.rig.base`), then makes ``n_sub`` classical RK4 sub-steps of
    ``dt`` of ``y' = v``, ``v' = acc(F, y, v, p)`` with ``F`` held (``p``: the plant's parameter
    tuple). Status 1 and the row when the state becomes non-finite, else 0 and K. Same
    operations, in the same order, as the bundled C models, so the stand-ins match the FMUs to
    rounding. (A factory rather than a function taking ``acc``: a kernel passing a jitted
    function as a value cannot be cached by numba.)
    """

    @numba.njit(cache=True, inline="always")
    def play(drive, out, y, v, dt, n_sub, p):
        n_rows = drive.shape[0]
        n_out = out.shape[1]
        for k in range(n_rows):
            F = drive[k, 0]
            out[k, 0] = y
            if n_out > 1:
                out[k, 1] = v
            if n_out > 2:
                out[k, 2] = acc(F, y, v, p)
            if k == n_rows - 1:
                break
            yy = y
            vv = v
            for _ in range(n_sub):
                k1y = vv
                k1v = acc(F, yy, vv, p)
                k2y = vv + 0.5 * dt * k1v
                k2v = acc(F, yy + 0.5 * dt * k1y, k2y, p)
                k3y = vv + 0.5 * dt * k2v
                k3v = acc(F, yy + 0.5 * dt * k2y, k3y, p)
                k4y = vv + dt * k3v
                k4v = acc(F, yy + dt * k3y, k4y, p)
                yy = yy + dt / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
                vv = vv + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            if not (np.isfinite(yy) and np.isfinite(vv)):
                return 1, k
            y = yy
            v = vv
        return 0, n_rows

    return play


# --------------------------------------------------------------------------- suspension
# Same operations, in the same order, as models/suspension/sources/model.c.

@numba.njit(cache=True, inline="always")
def _susp_acc(F, y, v, p):
    m, b, c1, c2, c3, F_static, linear, Fs0, k0, y_start = p
    if linear:
        fs = Fs0 + k0 * (y - y_start)
    else:
        fs = ((c3 * y + c2) * y + c1) * y
    return (F_static + F - b * v - fs) / m


_susp_play = _held_force_player(_susp_acc)


@numba.njit(cache=True)
def _suspension_kernel(drive, params, out, h):
    m, b, c1, c2, c3, F_static, y_start, v_start = (params[0], params[1], params[2], params[3],
                                                    params[4], params[5], params[6], params[7])
    n_sub = int(params[8])
    linear = params[9] != 0.0
    if not (m > 0.0) or n_sub < 1 or not (h > 0.0):
        return 2, 0
    Fs0 = ((c3 * y_start + c2) * y_start + c1) * y_start
    k0 = (3.0 * c3 * y_start + 2.0 * c2) * y_start + c1
    args = (m, b, c1, c2, c3, F_static, linear, Fs0, k0, y_start)
    return _susp_play(drive, out, y_start, v_start, h / n_sub, n_sub, args)


SUSPENSION = PythonPlant(
    name="suspension",
    inputs=("F",),
    outputs=("y", "v", "a"),
    parameters={
        "m": ("Real", 200.0),
        "b": ("Real", 3000.0),
        "c1": ("Real", 9.5e4),
        "c2": ("Real", 1.2e6),
        "c3": ("Real", 1.2e7),
        "F_static": ("Real", -3250.0),
        "y_start": ("Real", -0.05),
        "v_start": ("Real", 0.0),
        "nSubSteps": ("Integer", 2),
        "linear": ("Boolean", False),
    },
    default_step_size=0.001,
    kernel=_suspension_kernel,
    units={"F": "N", "y": "m", "v": "m/s", "a": "m/s2"},
    failures={1: "the state became non-finite (the drive is too large for the plant)",
              2: "invalid parameters (m must be > 0, nSubSteps >= 1, step_size > 0)"},
)

PLANTS = {"suspension": SUSPENSION}


# --------------------------------------------------------------------------- linear state space

@numba.njit(cache=True)
def _lti_kernel(drive, ad, bd, c, d, y0, out):
    n_rows = drive.shape[0]
    nx = ad.shape[0]
    x = np.zeros(nx)
    xn = np.zeros(nx)
    for k in range(n_rows):
        u = drive[k]
        for p in range(out.shape[1]):
            acc = y0[p]
            for i in range(nx):
                acc += c[p, i] * x[i]
            for m in range(u.shape[0]):
                acc += d[p, m] * u[m]
            out[k, p] = acc
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += ad[i, j] * x[j]
            for m in range(u.shape[0]):
                acc += bd[i, m] * u[m]
            xn[i] = acc
        for i in range(nx):
            x[i] = xn[i]
    return 0, n_rows


def linear_plant(a, b, c, d=None, *, step_size: float = 0.001, inputs=None, outputs=None, offset=None,
                 name: str = "linear") -> PythonPlant:
    """A linear time-invariant plant from continuous state-space matrices (ZOH at ``step_size``).

    Follows the rig sample convention: row k reads ``y_k = C x_k + D u_k + offset`` after setting
    ``u_k``, then steps ``x_{k+1} = A_d x_k + B_d u_k``. Starts at rest (x = 0).

    Parameters
    ----------
    a, b, c, d : array_like
        Continuous-time matrices (n×n, n×M, P×n, P×M).
    step_size : float
        Sample time [s] of the zero-order-hold discretization.
    inputs, outputs : sequence of str, optional
        Channel names (default ``u1..uM``, ``y1..yP``).
    offset : sequence of float, optional
        Output at rest (the operating point), default zeros.
    """
    from scipy import signal

    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    b = np.atleast_2d(np.asarray(b, dtype=np.float64))
    c = np.atleast_2d(np.asarray(c, dtype=np.float64))
    m_n, p_n = b.shape[1], c.shape[0]
    d = np.zeros((p_n, m_n)) if d is None else np.atleast_2d(np.asarray(d, dtype=np.float64))
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), step_size, method="zoh")
    inputs = tuple(inputs or [f"u{i + 1}" for i in range(m_n)])
    outputs = tuple(outputs or [f"y{i + 1}" for i in range(p_n)])
    y0 = np.zeros(p_n) if offset is None else np.asarray(offset, dtype=np.float64).reshape(p_n)
    mats = tuple(np.ascontiguousarray(x) for x in (ad, bd, cd, dd))

    def kernel(drive, params, out, h):
        if abs(h - step_size) > 1e-12 * step_size:
            return 2, 0
        return _lti_kernel(drive, *mats, y0, out)

    return PythonPlant(name=name, inputs=inputs, outputs=outputs, parameters={}, default_step_size=step_size,
                       kernel=kernel, failures={2: f"this plant was discretized at {step_size} s only"})


# --------------------------------------------------------------------------- bump-stop suspension
# Not a polynomial: a linear spring plus a smooth bump stop that engages in compression. Used to
# check that black-box methods are not relying on the cubic spring being exactly polynomial.

@numba.njit(cache=True, inline="always")
def _bump_acc(F, y, v, p):
    m, b, k, kb, yb, w, F_static = p
    x = (yb - y) / w
    soft = x + np.log1p(np.exp(-x)) if x > 0 else np.log1p(np.exp(x))   # softplus, overflow-safe
    fs = k * y - kb * w * soft
    return (F_static + F - b * v - fs) / m


_bump_play = _held_force_player(_bump_acc)


@numba.njit(cache=True)
def _bump_kernel(drive, params, out, h):
    m, b, k, kb, yb, w, y_start, n_sub = params[0], params[1], params[2], params[3], params[4], params[5], \
        params[6], int(params[7])
    x0 = (yb - y_start) / w
    F_static = k * y_start - kb * w * (x0 + np.log1p(np.exp(-x0)) if x0 > 0 else np.log1p(np.exp(x0)))
    args = (m, b, k, kb, yb, w, F_static)
    return _bump_play(drive, out, y_start, 0.0, h / n_sub, n_sub, args)


BUMP_STOP = PythonPlant(
    name="bump-stop",
    inputs=("F",),
    outputs=("y",),
    parameters={"m": ("Real", 200.0), "b": ("Real", 3000.0), "k": ("Real", 6.5e4), "kb": ("Real", 6.0e5),
                "yb": ("Real", -0.07), "w": ("Real", 0.004), "y_start": ("Real", -0.05), "nSubSteps": ("Integer", 2)},
    default_step_size=0.001,
    kernel=_bump_kernel,
    units={"F": "N", "y": "m"},
    failures={1: "the state became non-finite (the drive is too large for the plant)"},
)

PLANTS["bump-stop"] = BUMP_STOP
