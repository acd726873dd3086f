"""One corner of a road simulator: a servo-hydraulic post, the tyre on its pad, the wheel and its suspension.

Shared by :mod:`dfid_fmi.zoo.road2post` and :mod:`dfid_fmi.zoo.road4post` (their docstrings give
the physics, the channels and the parameters). A corner has 8 states from offset ``o`` of the
state vector: post displacement and velocity ``xp, vp`` [m, m/s], chamber pressures
``pA, pB`` [Pa], spool ``xs`` [1], low-passed load pressure ``dpl`` [Pa] (the delta-p washout),
wheel displacement and velocity ``zw, vw`` [m, m/s]. Displacements are measured from the static
equilibrium; every force is written as its change from the static value, so the static loads
cancel exactly and zero drive keeps the plant at rest bit for bit.

Parameter array ``p`` of the kernels (built by the plant's ``prepare``): the :data:`SHARED`
parameters at indices 0–25, the valve flow gain ``kv`` at :data:`KV`, then one block of
:data:`CORNER_PARAMS` per corner from :data:`CORNER0` -- ``mw`` (wheel mass), ``ks`` (spring
rate), ``cc`` (compression damping), ``Ft0`` (static tyre load), ``dp0`` (static load
pressure of the post) -- then the body's parameters.

The functions call :mod:`dfid_fmi.zoo._hydraulic`, so they are not cached (see
:mod:`dfid_fmi.zoo._base`).
"""

from __future__ import annotations

import numba
import numpy as np

from ._hydraulic import end_stop, spool_rate, valve_flows, valve_gain

#: gravity [m/s2]
G = 9.81
#: states per corner
CORNER_STATES = 8
#: name -> (default, unit) of the post, tyre and suspension parameters every corner shares (indices 0–25)
SHARED = {
    "mp": (60.0, "kg"), "A": (1.2e-3, "m2"), "V0": (4.0e-4, "m3"), "beta": (1.2e9, "Pa"), "pS": (2.1e7, "Pa"),
    "pT": (0.0, "Pa"), "Qn": (1.5e-3, "m3/s"), "dpn": (7.0e6, "Pa"), "dpe": (1.0e5, "Pa"), "tauv": (0.003, "s"),
    "rmax": (150.0, "1/s"), "Kp": (80.0, "1/m"), "Kdp": (3.0e-8, "1/Pa"), "taudp": (0.05, "s"),
    "bp": (2000.0, "N*s/m"), "stroke": (0.125, "m"), "kstop": (5.0e7, "N/m"), "kt": (2.5e5, "N/m"),
    "ct": (150.0, "N*s/m"), "rr": (3.0, "1"), "vs": (0.02, "m/s"), "vk": (0.25, "m/s"), "rh": (0.4, "1"),
    "kb": (2.0e7, "N/m2"), "gb": (0.04, "m"), "gr": (0.06, "m"),
}
KV = len(SHARED)
CORNER0 = KV + 1
CORNER_PARAMS = 5


def valid_shared(q) -> bool:
    """True for physical shared parameters (masses, volumes, gains, time constants, gaps)."""
    mp, A, V0, beta, pS, pT, Qn, dpn, dpe, tauv, rmax = q[:11]
    taudp, stroke, kt, rr, vs, vk, gb, gr = q[13], q[15], q[17], q[19], q[20], q[21], q[24], q[25]
    return bool(mp > 0 and A > 0 and V0 > A * stroke and beta > 0 and pS > pT and Qn > 0 and dpn > 0 and dpe > 0
                and tauv > 0 and rmax > 0 and taudp > 0 and stroke > 0 and kt > 0 and rr > 0 and vs > 0 and vk > 0
                and gb > 0 and gr > 0)


def corner_block(q, mw, ks, cc, static_spring_load):
    """The corner's block of ``p`` (see the module docstring) and its state at rest (8 values).

    ``static_spring_load`` [N] is the share of the body's weight the corner's spring carries. The
    post's pistons hold the tyre load plus the post's own moving mass (``mp·G``) at a load
    pressure ``dp0``, the chambers at ``(pS + pT)/2 ± dp0/2``; the washout state rests at ``dp0``.
    """
    mp, A, pS, pT = q[0], q[1], q[4], q[5]
    ft0 = static_spring_load + mw * G
    mid = 0.5 * (pS + pT)
    half = 0.5 * (ft0 + mp * G) / A
    pa0, pb0 = mid + half, mid - half
    dp0 = pa0 - pb0
    return np.array([mw, ks, cc, ft0, dp0]), np.array([0.0, 0.0, pa0, pb0, 0.0, dp0, 0.0, 0.0])


def prepare(q, blocks, body):
    """``p``: the shared parameters, ``kv``, the corner blocks and the body's parameters."""
    return np.concatenate((q[:KV], [valve_gain(q[6], q[7])], *blocks, body))


@numba.njit
def tyre_force(x, o, p, c):
    """Tyre force on the wheel [N] (total, >= 0): zero when the wheel has left the pad."""
    ft0 = p[c + 3]
    spring = p[17] * (x[o] - x[o + 6])
    if spring <= -ft0:          # the static deflection is used up: the wheel is off the pad
        return 0.0
    return max(0.0, ft0 + spring + p[18] * (x[o + 1] - x[o + 7]))


@numba.njit
def suspension_force(d, v, p, c):
    """Spring, damper and bump-stop force on the body [N], upwards, change from static.

    ``d`` is the deflection (body corner minus wheel, extension positive), ``v`` its rate. The
    damper is ``rr`` times stiffer in rebound (``v > 0``) than in compression (change-over over
    ``vs``) and digressive above ``vk`` (slope ratio ``rh``); the bump stops act beyond the jounce
    gap ``gb`` and the rebound gap ``gr``, quadratic in the depth.
    """
    rr, vs, vk, rh, kb, gb, gr = p[19], p[20], p[21], p[22], p[23], p[24], p[25]
    ks, cc = p[c + 1], p[c + 2]
    c_v = cc * (1.0 + (rr - 1.0) * 0.5 * (1.0 + np.tanh(v / vs)))
    r = v / vk
    damper = c_v * v * (rh + (1.0 - rh) / np.sqrt(1.0 + r * r))
    f = -ks * d - damper
    if d < -gb:
        f += kb * (d + gb) * (d + gb)
    elif d > gr:
        f -= kb * (d - gr) * (d - gr)
    return f


@numba.njit
def command(x, o, u_mm, p):
    """Valve command before the clip [1]: displacement error and the dynamic load pressure."""
    return p[11] * (1e-3 * u_mm - x[o]) - p[12] * (x[o + 2] - x[o + 3] - x[o + 5])


@numba.njit
def corner_deriv(x, o, u_mm, fs, ft, p, c, dx):
    """Derivatives of the corner's 8 states, given its suspension force ``fs`` and tyre force ``ft``."""
    mp, A, V0, beta, pS, pT, dpe, tauv, rmax = p[0], p[1], p[2], p[3], p[4], p[5], p[8], p[9], p[10]
    xp, vp, pa, pb, xs = x[o], x[o + 1], x[o + 2], x[o + 3], x[o + 4]
    qa, qb = valve_flows(xs, pa, pb, pS, pT, p[KV], dpe)
    dp = pa - pb
    dx[o] = vp
    dx[o + 1] = (A * (dp - p[c + 4]) - (ft - p[c + 3]) - p[14] * vp + end_stop(xp, p[15], p[16])) / mp
    dx[o + 2] = beta / (V0 + A * xp) * (qa - A * vp)
    dx[o + 3] = beta / (V0 - A * xp) * (A * vp - qb)
    dx[o + 4] = spool_rate(command(x, o, u_mm, p), xs, tauv, rmax)
    dx[o + 5] = (dp - x[o + 5]) / p[13]
    dx[o + 6] = x[o + 7]
    dx[o + 7] = ((ft - p[c + 3]) - fs) / p[c]
