"""``road-4post``: a four-post road simulator under spindle-displacement control (full car).

Physical meaning
----------------
A car stands with its four wheels on the pads of four servo-hydraulic posts (front left, front
right, rear left, rear right). Every corner is the corner of :mod:`dfid_fmi.zoo.road2post`:
an equal-area post of piston area ``A`` (moving mass ``mp``, seal friction ``bp``, stiff end
stops ``kstop`` beyond ``±stroke``) fed by a critically lapped servo-valve with the orifice law
``Q = kv·xs·sqrt(dp)``, ``kv = Qn/sqrt(dpn/2)`` (regularised below ``dpe``; the flow, and the
post's speed, saturates at full spool), the spool following its command with the time constant
``tauv``, the command clipped to the spool stroke (±1) and the spool speed to ``rmax``; oil
compressibility ``dp/dt = beta/V·(Q - A·v)``, ``V = V0 ± A·x``; an inner displacement loop
``cmd = Kp·(u - x) - Kdp·(dp - dpl)`` with the load pressure's washout ``dpl`` (time constant
``taudp``). On each pad a tyre (``kt``, ``ct``) that only pushes (``max(0, Ft0 + kt·(x - zw) +
ct·(v - vw))`` while the static deflection is not used up, zero when the wheel has left the
pad), the wheel (``mwf`` front, ``mwr`` rear), and the suspension: coil spring (``ksf``,
``ksr``), damper ``rr`` times stiffer in rebound than in compression (``ccf``, ``ccr``;
change-over over ``vs``, digressive above ``vk``, slope ratio ``rh``), quadratic bump stops
(``kb``) beyond the jounce gap ``gb`` and the rebound gap ``gr``, and an anti-roll bar per axle
(``karbf``, ``karbr``: a force ``karb·(dL - dR)`` against the difference of the left and right
deflections). The body (mass ``ms``, pitch inertia ``Jp``, roll inertia ``Jr``; centre of
gravity ``a`` behind the front axle, ``b`` in front of the rear one, track ``tw``) heaves,
pitches and rolls: the corner displacements are ``z + xi·theta + yi·phi`` with ``xi = -a``
(front) or ``b`` (rear) and ``yi = tw/2`` (left) or ``-tw/2`` (right). Body bounce ≈ 1.4 Hz,
pitch ≈ 1.6 Hz, roll ≈ 2.4 Hz, wheel hop ≈ 13 Hz. The controlled outputs are the four spindle
(wheel centre) displacements, the drives the posts' displacement setpoints: the spindles follow
their posts below the wheel hop, lag and swing above it, and leave them where a wheel lifts off.
Every displacement is measured from the static equilibrium (the body on its static tyre and
spring deflections, the posts holding their static loads at the rest pressures
``(pS + pT)/2 ± dp0/2``), so zero drive keeps every output at its rest value. Setpoints and
displacements in mm, the model in SI.

Channels
--------
Inputs ``u_fl [mm]``, ``u_fr [mm]``, ``u_rl [mm]``, ``u_rr [mm]``: post displacement setpoints
(front left, front right, rear left, rear right; authority ±100 mm, inside the ±125 mm stroke).
Outputs ``zw_fl [mm]``, ``zw_fr [mm]``, ``zw_rl [mm]``, ``zw_rr [mm]`` (spindle displacements,
the controlled outputs), ``x_fl [mm]``, ``x_fr [mm]``, ``x_rl [mm]``, ``x_rr [mm]`` (post
displacements), ``Ft_fl [N]``, ``Ft_fr [N]``, ``Ft_rl [N]``, ``Ft_rr [N]`` (tyre forces, total:
the static load at rest, 0 while the wheel is off the pad), ``cmd_fl [1]``, ``cmd_fr [1]``,
``cmd_rl [1]``, ``cmd_rr [1]`` (valve commands before the clip: the spool saturates where
``|cmd| > 1``), ``spool_fl [1]``, ``spool_fr [1]``, ``spool_rl [1]``, ``spool_rr [1]`` (spool
positions, -1 … 1), ``z [mm]`` (body heave at the centre of gravity), ``theta [rad]`` (pitch,
rear up positive), ``phi [rad]`` (roll, left up positive).

Parameters
----------
Posts (all alike): ``mp [kg]`` moving mass of piston, rod and pad (60), ``A [m2]`` piston area
(1.2e-3), ``V0 [m3]`` chamber + hose volume at mid stroke (4.0e-4), ``beta [Pa]`` effective bulk
modulus (1.2e9), ``pS [Pa]`` supply pressure (2.1e7), ``pT [Pa]`` tank pressure (0),
``Qn [m3/s]`` rated valve flow (1.5e-3, 90 l/min), ``dpn [Pa]`` rated valve drop (7.0e6),
``dpe [Pa]`` orifice regularisation drop (1.0e5), ``tauv [s]`` spool time constant (0.003),
``rmax [1/s]`` spool rate limit (150), ``Kp [1/m]`` displacement gain (80), ``Kdp [1/Pa]``
delta-p gain (3.0e-8), ``taudp [s]`` delta-p washout time constant (0.05), ``bp [N*s/m]`` seal
friction (2000), ``stroke [m]`` half stroke to the end stops (0.125), ``kstop [N/m]`` end-stop
stiffness (5.0e7).
Tyres and suspension: ``kt [N/m]`` tyre stiffness (2.5e5), ``ct [N*s/m]`` tyre damping (150),
``rr [1]`` rebound/compression damping ratio (3), ``vs [m/s]`` damper change-over velocity
(0.02), ``vk [m/s]`` damper blow-off knee (0.25), ``rh [1]`` high-/low-speed damping slope
ratio (0.4), ``kb [N/m2]`` bump-stop coefficient (2.0e7: 2 kN at 10 mm), ``gb [m]`` jounce gap
(0.04), ``gr [m]`` rebound gap (0.06).
Vehicle: ``ms [kg]`` sprung mass (1300), ``Jp [kg*m2]`` pitch inertia (2000), ``Jr [kg*m2]``
roll inertia (450), ``a [m]`` front axle to centre of gravity (1.2), ``b [m]`` centre of
gravity to rear axle (1.5), ``tw [m]`` track width (1.55), ``mwf [kg]`` (40) and ``mwr [kg]``
(38) wheel masses, ``ksf [N/m]`` (3.0e4) and ``ksr [N/m]`` (2.6e4) spring rates per wheel,
``ccf [N*s/m]`` (1000) and ``ccr [N*s/m]`` (900) compression damping per wheel, ``karbf [N/m]``
(1.5e4) and ``karbr [N/m]`` (5000) anti-roll bar rates, ``nSubSteps [1]`` RK4 sub-steps per
1 ms step (2).
"""

from __future__ import annotations

import numba
import numpy as np

from . import _roadcorner as rc
from ._base import plant_kernel, zoo_plant
# the jitted functions by their names: the player's cache key follows their source file (see dfid_fmi.zoo._base)
from ._roadcorner import (CORNER0, CORNER_PARAMS, CORNER_STATES, SHARED, G, command, corner_deriv, suspension_force,
                          tyre_force)

__all__ = ["ROAD_4POST"]

_CORNERS = ("fl", "fr", "rl", "rr")
_VEHICLE = {"ms": (1300.0, "kg"), "Jp": (2000.0, "kg*m2"), "Jr": (450.0, "kg*m2"), "a": (1.2, "m"),
            "b": (1.5, "m"), "tw": (1.55, "m"), "mwf": (40.0, "kg"), "mwr": (38.0, "kg"), "ksf": (3.0e4, "N/m"),
            "ksr": (2.6e4, "N/m"), "ccf": (1000.0, "N*s/m"), "ccr": (900.0, "N*s/m"), "karbf": (1.5e4, "N/m"),
            "karbr": (5000.0, "N/m")}
_PARAMETERS = {**SHARED, **_VEHICLE}
_V = len(SHARED)                       # index of ms in the parameter table
_BODY = CORNER0 + 4 * CORNER_PARAMS    # ms, Jp, Jr, a, b, tw, karbf, karbr in p
_OB = 4 * CORNER_STATES                # z, vz, theta, omega_theta, phi, omega_phi


def _blocks(q):
    ms, a, b, mwf, mwr, ksf, ksr, ccf, ccr = (q[_V], q[_V + 3], q[_V + 4], q[_V + 6], q[_V + 7], q[_V + 8],
                                              q[_V + 9], q[_V + 10], q[_V + 11])
    front = rc.corner_block(q, mwf, ksf, ccf, 0.5 * ms * G * b / (a + b))
    rear = rc.corner_block(q, mwr, ksr, ccr, 0.5 * ms * G * a / (a + b))
    return front, front, rear, rear


def _prepare(q):
    body = np.array([q[_V], q[_V + 1], q[_V + 2], q[_V + 3], q[_V + 4], q[_V + 5], q[_V + 12], q[_V + 13]])
    return rc.prepare(q, [blk[0] for blk in _blocks(q)], body)


def _at_rest(q):
    """The state at rest: the four corners at their static loads (``_roadcorner.corner_block``), the body still."""
    return np.concatenate([blk[1] for blk in _blocks(q)] + [np.zeros(6)])


def _valid(q):
    return rc.valid_shared(q) and all(v > 0 for v in q[_V:_V + 8])


# Not cached (nor are _deriv and _output): they call the jitted functions of _roadcorner.py (see
# dfid_fmi.zoo._base).
@numba.njit
def _forces(x, p, fs, ft):
    """Suspension forces on the body (upwards, anti-roll bars included) and tyre forces [N], per corner."""
    a, b, half = p[_BODY + 3], p[_BODY + 4], 0.5 * p[_BODY + 5]
    z, vz, th, om, ph, oph = x[_OB], x[_OB + 1], x[_OB + 2], x[_OB + 3], x[_OB + 4], x[_OB + 5]
    d = np.empty(4)
    for i in range(4):
        xi = -a if i < 2 else b
        yi = half if i % 2 == 0 else -half
        o, c = i * CORNER_STATES, CORNER0 + i * CORNER_PARAMS
        d[i] = z + xi * th + yi * ph - x[o + 6]
        fs[i] = suspension_force(d[i], vz + xi * om + yi * oph - x[o + 7], p, c)
        ft[i] = tyre_force(x, o, p, c)
    front = p[_BODY + 6] * (d[0] - d[1])
    rear = p[_BODY + 7] * (d[2] - d[3])
    fs[0] -= front
    fs[1] += front
    fs[2] -= rear
    fs[3] += rear


@numba.njit
def _body(fs, p):
    """Heave, pitch and roll accelerations of the body from the corner forces."""
    ms, Jp, Jr, a, b, half = p[_BODY], p[_BODY + 1], p[_BODY + 2], p[_BODY + 3], p[_BODY + 4], 0.5 * p[_BODY + 5]
    heave = (fs[0] + fs[1] + fs[2] + fs[3]) / ms
    pitch = (b * (fs[2] + fs[3]) - a * (fs[0] + fs[1])) / Jp
    roll = half * (fs[0] - fs[1] + fs[2] - fs[3]) / Jr
    return heave, pitch, roll


@numba.njit
def _deriv(x, u, p, dx):
    fs, ft = np.empty(4), np.empty(4)
    _forces(x, p, fs, ft)
    for i in range(4):
        corner_deriv(x, i * CORNER_STATES, u[i], fs[i], ft[i], p, CORNER0 + i * CORNER_PARAMS, dx)
    heave, pitch, roll = _body(fs, p)
    dx[_OB] = x[_OB + 1]
    dx[_OB + 1] = heave
    dx[_OB + 2] = x[_OB + 3]
    dx[_OB + 3] = pitch
    dx[_OB + 4] = x[_OB + 5]
    dx[_OB + 5] = roll


@numba.njit
def _output(x, u, p, y):
    fs, ft = np.empty(4), np.empty(4)
    _forces(x, p, fs, ft)
    for i in range(4):
        o = i * CORNER_STATES
        y[i] = 1e3 * x[o + 6]
        y[4 + i] = 1e3 * x[o]
        y[8 + i] = ft[i]
        y[12 + i] = command(x, o, u[i], p)
        y[16 + i] = x[o + 4]
    y[20] = 1e3 * x[_OB]
    y[21] = x[_OB + 2]
    y[22] = x[_OB + 4]


_kernel = plant_kernel(_deriv, _output, _at_rest, _valid, _prepare)

_DEFAULTS = np.array([v for v, _ in _PARAMETERS.values()] + [2.0])
#: static tyre loads per corner [N], computed as the kernel does
_FT0 = tuple(float(blk[0][3]) for blk in _blocks(_DEFAULTS))

_OUTPUTS = {**{f"zw_{c}": "mm" for c in _CORNERS}, **{f"x_{c}": "mm" for c in _CORNERS},
            **{f"Ft_{c}": "N" for c in _CORNERS}, **{f"cmd_{c}": "1" for c in _CORNERS},
            **{f"spool_{c}": "1" for c in _CORNERS}, "z": "mm", "theta": "rad", "phi": "rad"}

ROAD_4POST = zoo_plant(
    "road-4post", _kernel, __doc__,
    inputs={f"u_{c}": "mm" for c in _CORNERS}, outputs=_OUTPUTS,
    controlled=tuple(f"zw_{c}" for c in _CORNERS), parameters=_PARAMETERS, n_sub=2,
    description="four-post road simulator (full car): post setpoints u_fl … u_rr [mm] -> spindle displacements "
                "zw_fl … zw_rr [mm]",
    nonlinearity="tyre lift-off, valve flow saturation (orifice law, spool stroke/rate limit), 3:1 asymmetric "
                 "digressive dampers, bump stops; heave/pitch/roll and anti-roll bar coupling",
    travel=(100.0,) * 4, drive_rms=(3.0,) * 4, response_rms={"mild": (6.0,) * 4, "active": (8.5,) * 4},
    kinds={"mild": "road", "active": "road"}, low_hz=0.5, pilot_hz=(0.1, 40.0),
    rest={f"Ft_{c}": f for c, f in zip(_CORNERS, _FT0)}, input_range={f"u_{c}": (-100.0, 100.0) for c in _CORNERS},
    linear_range={f"Ft_{c}": (0.0, np.inf) for c in _CORNERS},
)
