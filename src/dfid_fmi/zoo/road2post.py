"""``road-2post``: a two-post road simulator under body-acceleration control (half car, pitch plane).

Physical meaning
----------------
A half car (the pitch plane of one side of a car) stands with its front and rear wheel on the
pads of two servo-hydraulic posts. Each post is an equal-area actuator of piston area ``A``
(moving mass ``mp``: piston, rod and pad; seal friction ``bp``) fed by a critically lapped
servo-valve: the orifice law ``Q = kv·xs·sqrt(dp)`` with ``kv = Qn/sqrt(dpn/2)`` (rated flow
``Qn`` at the valve drop ``dpn``; the square root regularised below ``dpe``), so the flow, and
the post's speed, saturates at full spool (about 2 m/s at the rest loads). The spool follows
its command with the time constant ``tauv``, its command clipped to the spool stroke (±1) and
its speed to ``rmax``. Chamber pressures obey the oil column's compressibility
``dp/dt = beta/V·(Q - A·v)`` with ``V = V0 ± A·x`` (oil column of the bare post
``sqrt(2·beta·A^2/(V0·mp))/(2 pi)`` = 60 Hz); stiff end stops (``kstop``) act beyond
``±stroke``. Each post runs an inner displacement loop on its setpoint with dynamic delta-p
feedback: ``cmd = Kp·(u - x) - Kdp·(dp - dpl)``, ``dpl`` the load pressure ``dp = pA - pB``
low-passed over ``taudp`` (so the static load pressure gives no droop); the loop's modes are
at ≈ 31 Hz (ζ ≈ 0.5) and 79 Hz (ζ ≈ 0.19), the post following its setpoint within ±15 % in
gain to 30 Hz. On each pad a tyre (stiffness ``kt``, damping ``ct``) carries the
wheel (mass ``mwf`` front, ``mwr`` rear); it pushes only: the tyre force is
``max(0, Ft0 + kt·(x - zw) + ct·(v - vw))`` while the static deflection is not used up, and zero
when the wheel has left the pad (``Ft0`` the static tyre load). The suspension between wheel and
body is a coil spring (``ksf``, ``ksr``), a damper ``rr`` times stiffer in rebound than in
compression (compression coefficients ``ccf``, ``ccr``; change-over over ``vs``, digressive above
``vk`` with slope ratio ``rh``) and quadratic bump stops (``kb``) beyond the jounce gap ``gb`` and the
rebound gap ``gr``. The body (mass ``ms``, pitch inertia ``J``; the centre of gravity ``a``
behind the front axle and ``b`` in front of the rear one) couples the two corners: corner
displacements ``z - a·theta`` (front) and ``z + b·theta`` (rear). Body bounce and pitch (coupled)
≈ 1.4 and 1.6 Hz, wheel hop ≈ 13 Hz. The controlled outputs are the body's vertical accelerations above
the front and the rear axle (acceleration control, as on a road simulator reproducing measured
body accelerations); the drives are the posts' displacement setpoints. Every displacement is
measured from the static equilibrium (the body on its static tyre and spring deflections, the
posts holding their static loads at the rest pressures ``(pS + pT)/2 ± dp0/2``), so zero drive
keeps every output at its rest value. Setpoints and displacements in mm, the model in SI.

Channels
--------
Inputs ``u_f [mm]`` and ``u_r [mm]``: front and rear post displacement setpoints (authority
±100 mm, inside the ±125 mm stroke).
Outputs ``a_f [m/s2]`` and ``a_r [m/s2]`` (body vertical acceleration above the front and the
rear axle, the controlled outputs), ``x_f [mm]`` and ``x_r [mm]`` (post displacements),
``Ft_f [N]`` and ``Ft_r [N]`` (tyre forces, total: the static load at rest, 0 while the wheel
is off the pad), ``zw_f [mm]`` and ``zw_r [mm]`` (wheel displacements), ``cmd_f [1]`` and
``cmd_r [1]`` (valve commands before the clip: the spool saturates where ``|cmd| > 1``),
``spool_f [1]`` and ``spool_r [1]`` (spool positions, -1 … 1), ``z [mm]`` (body heave at the
centre of gravity), ``theta [rad]`` (body pitch, rear up positive).

Parameters
----------
Posts (both alike): ``mp [kg]`` moving mass of piston, rod and pad (60), ``A [m2]`` piston area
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
Vehicle: ``ms [kg]`` sprung mass of the half car (650), ``J [kg*m2]`` pitch inertia (1000),
``a [m]`` front axle to centre of gravity (1.2), ``b [m]`` centre of gravity to rear axle (1.5),
``mwf [kg]`` (40) and ``mwr [kg]`` (38) wheel masses, ``ksf [N/m]`` (3.0e4) and ``ksr [N/m]``
(2.6e4) spring rates, ``ccf [N*s/m]`` (1000) and ``ccr [N*s/m]`` (900) compression damping,
``nSubSteps [1]`` RK4 sub-steps per 1 ms step (2).
"""

from __future__ import annotations

import numba
import numpy as np

from . import _roadcorner as rc
from ._base import plant_kernel, zoo_plant
# the jitted functions by their names: the player's cache key follows their source file (see dfid_fmi.zoo._base)
from ._roadcorner import (CORNER0, CORNER_PARAMS, CORNER_STATES, SHARED, G, command, corner_deriv, suspension_force,
                          tyre_force)

__all__ = ["ROAD_2POST"]

_VEHICLE = {"ms": (650.0, "kg"), "J": (1000.0, "kg*m2"), "a": (1.2, "m"), "b": (1.5, "m"), "mwf": (40.0, "kg"),
            "mwr": (38.0, "kg"), "ksf": (3.0e4, "N/m"), "ksr": (2.6e4, "N/m"), "ccf": (1000.0, "N*s/m"),
            "ccr": (900.0, "N*s/m")}
_PARAMETERS = {**SHARED, **_VEHICLE}
_V = len(SHARED)                       # index of ms in the parameter table
_CF, _CR = CORNER0, CORNER0 + CORNER_PARAMS
_BODY = CORNER0 + 2 * CORNER_PARAMS    # ms, J, a, b in p
_OF, _OR, _OB = 0, CORNER_STATES, 2 * CORNER_STATES


def _blocks(q):
    ms, a, b, mwf, mwr, ksf, ksr, ccf, ccr = (q[_V], q[_V + 2], q[_V + 3], q[_V + 4], q[_V + 5], q[_V + 6],
                                              q[_V + 7], q[_V + 8], q[_V + 9])
    front = rc.corner_block(q, mwf, ksf, ccf, ms * G * b / (a + b))
    rear = rc.corner_block(q, mwr, ksr, ccr, ms * G * a / (a + b))
    return front, rear


def _prepare(q):
    front, rear = _blocks(q)
    return rc.prepare(q, (front[0], rear[0]), q[_V:_V + 4])


def _at_rest(q):
    """The state at rest: both corners at their static loads (see ``_roadcorner.corner_block``), the body still."""
    front, rear = _blocks(q)
    return np.concatenate((front[1], rear[1], np.zeros(4)))


def _valid(q):
    return rc.valid_shared(q) and all(v > 0 for v in q[_V:_V + 6])


# Not cached (nor are _deriv and _output): they call the jitted functions of _roadcorner.py (see
# dfid_fmi.zoo._base).
@numba.njit
def _forces(x, p):
    """Suspension forces on the body (front, rear) and tyre forces (front, rear) [N]."""
    a, b = p[_BODY + 2], p[_BODY + 3]
    z, vz, th, om = x[_OB], x[_OB + 1], x[_OB + 2], x[_OB + 3]
    fsf = suspension_force(z - a * th - x[_OF + 6], vz - a * om - x[_OF + 7], p, _CF)
    fsr = suspension_force(z + b * th - x[_OR + 6], vz + b * om - x[_OR + 7], p, _CR)
    return fsf, fsr, tyre_force(x, _OF, p, _CF), tyre_force(x, _OR, p, _CR)


@numba.njit
def _deriv(x, u, p, dx):
    fsf, fsr, ftf, ftr = _forces(x, p)
    corner_deriv(x, _OF, u[0], fsf, ftf, p, _CF, dx)
    corner_deriv(x, _OR, u[1], fsr, ftr, p, _CR, dx)
    ms, J, a, b = p[_BODY], p[_BODY + 1], p[_BODY + 2], p[_BODY + 3]
    dx[_OB] = x[_OB + 1]
    dx[_OB + 1] = (fsf + fsr) / ms
    dx[_OB + 2] = x[_OB + 3]
    dx[_OB + 3] = (b * fsr - a * fsf) / J


@numba.njit
def _output(x, u, p, y):
    fsf, fsr, ftf, ftr = _forces(x, p)
    ms, J, a, b = p[_BODY], p[_BODY + 1], p[_BODY + 2], p[_BODY + 3]
    heave = (fsf + fsr) / ms
    pitch = (b * fsr - a * fsf) / J
    y[0] = heave - a * pitch
    y[1] = heave + b * pitch
    y[2] = 1e3 * x[_OF]
    y[3] = 1e3 * x[_OR]
    y[4] = ftf
    y[5] = ftr
    y[6] = 1e3 * x[_OF + 6]
    y[7] = 1e3 * x[_OR + 6]
    y[8] = command(x, _OF, u[0], p)
    y[9] = command(x, _OR, u[1], p)
    y[10] = x[_OF + 4]
    y[11] = x[_OR + 4]
    y[12] = 1e3 * x[_OB]
    y[13] = x[_OB + 2]


_kernel = plant_kernel(_deriv, _output, _at_rest, _valid, _prepare)

_DEFAULTS = np.array([v for v, _ in _PARAMETERS.values()] + [2.0])
#: static tyre loads (front, rear) [N], computed as the kernel does
_FT0 = tuple(float(blk[0][3]) for blk in _blocks(_DEFAULTS))


ROAD_2POST = zoo_plant(
    "road-2post", _kernel, __doc__,
    inputs={"u_f": "mm", "u_r": "mm"},
    outputs={"a_f": "m/s2", "a_r": "m/s2", "x_f": "mm", "x_r": "mm", "Ft_f": "N", "Ft_r": "N", "zw_f": "mm",
             "zw_r": "mm", "cmd_f": "1", "cmd_r": "1", "spool_f": "1", "spool_r": "1", "z": "mm", "theta": "rad"},
    controlled=("a_f", "a_r"), parameters=_PARAMETERS, n_sub=2,
    description="two-post road simulator (half car): post setpoints u_f, u_r [mm] -> body accelerations a_f, a_r "
                "[m/s2]",
    nonlinearity="tyre lift-off, valve flow saturation (orifice law, spool stroke/rate limit), 3:1 asymmetric "
                 "digressive dampers, bump stops",
    travel=(20.0, 20.0), drive_rms=(3.0, 3.0), response_rms={"mild": (1.4, 1.4), "active": (1.8, 1.8)},
    kinds={"mild": "road-accel", "active": "road-accel"}, low_hz=0.5, pilot_hz=(0.1, 40.0),
    rest={"Ft_f": _FT0[0], "Ft_r": _FT0[1]}, input_range={"u_f": (-100.0, 100.0), "u_r": (-100.0, 100.0)},
    linear_range={"Ft_f": (0.0, np.inf), "Ft_r": (0.0, np.inf)},
)
