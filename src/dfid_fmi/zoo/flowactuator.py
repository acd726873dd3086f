"""``flow-actuator``: a flow-limited servo-hydraulic actuator with rod-seal friction, in displacement control.

Physical meaning
----------------
A double-ended (equal-area) actuator of piston area ``A`` moves a mass ``m`` (piston, rod,
fixture) against a specimen spring ``kload``, fed by a small servo-valve: the rated flow ``Qn``
is small for the test, so the tests drive the valve into saturation (unlike the ``valve`` plant,
whose valve is sized for its targets). The critically lapped 4-way valve meters the flow by the
orifice law ``Q = kv·xs·sqrt(dp)``, ``kv = Qn/sqrt(dpn/2)`` (the square root regularised below
``dpe``): at full spool the piston speed is limited to about ``kv·sqrt(pS/2)/A`` (0.21 m/s
unloaded, less under load; up to ``kv·sqrt(pS - pT)/A`` under an overrunning load), and the
force to ``A·pS`` (10.5 kN: 21 mm on the specimen). The spool follows its command with the
time constant ``tauv``, the command clipped to the spool stroke (±1) and the spool speed to
``rmax``. The chamber pressures obey oil compressibility
``dp/dt = beta/V·(Q - A·v - Cl·(pA - pB))`` with ``V = V0 ± A·x`` (``Cl``: cross-port
leakage); stiff end stops ``kstop`` act beyond ``±stroke``. The rod seals
add Coulomb friction ``Fc·tanh(v/veps)`` (smoothed over ``veps`` at zero speed) and a little
viscous friction ``bv·v``. The controller is a proportional displacement loop with dynamic
delta-p feedback, ``cmd = Kp·(u - x) - Kdp·(dp - dpl)``, ``dpl`` the load pressure
``dp = pA - pB`` low-passed over ``taudp``. Oil-column + specimen resonance
``sqrt((2·beta·A^2/V0 + kload)/m)/(2 pi)`` ≈ 38 Hz; the loop's phase passes -90° at about
18 Hz; the friction makes the piston stick at every reversal until the load pressure has
changed by ``2·Fc/A`` (16 bar). At rest ``x = 0``, ``pA = pB = (pS + pT)/2``, the spool
centred; zero setpoint keeps it there. Setpoint and displacement in mm, the model in SI.

Channels
--------
Input ``u [mm]``: displacement setpoint (authority ±40 mm, inside the ±50 mm stroke).
Outputs ``x [mm]`` (actuator displacement, the controlled output), ``v [mm/s]`` (piston
velocity), ``dp [bar]`` (load pressure ``pA - pB``), ``spool [1]`` (spool position, -1 … 1),
``cmd [1]`` (valve command before the clip: the valve saturates where ``|cmd| > 1``),
``Ff [N]`` (seal friction force, resisting ``v``).

Parameters
----------
``m [kg]`` moving mass (80), ``A [m2]`` piston area (5.0e-4), ``V0 [m3]`` chamber + hose volume
at mid stroke (1.5e-4), ``beta [Pa]`` effective bulk modulus (1.2e9), ``pS [Pa]`` supply pressure
(2.1e7), ``pT [Pa]`` tank pressure (0), ``Qn [m3/s]`` rated valve flow (6.0e-5, 3.6 l/min),
``dpn [Pa]`` rated valve drop (7.0e6), ``dpe [Pa]`` orifice regularisation drop (1.0e5),
``Cl [m3/(s*Pa)]`` cross-port leakage (2.0e-13), ``tauv [s]`` spool time constant (0.005),
``rmax [1/s]`` spool rate limit (100), ``Kp [1/m]`` displacement gain (400), ``Kdp [1/Pa]``
delta-p gain (1.0e-7), ``taudp [s]`` delta-p washout time constant (0.05), ``kload [N/m]``
specimen stiffness (5.0e5), ``Fc [N]`` Coulomb seal friction (400), ``veps [m/s]`` zero-speed
smoothing velocity (0.002), ``bv [N*s/m]`` viscous friction (800), ``stroke [m]`` half stroke
to the end stops (0.05), ``kstop [N/m]`` end-stop stiffness (5.0e7), ``nSubSteps [1]`` RK4
sub-steps per 1 ms step (2).
"""

from __future__ import annotations

import numba
import numpy as np

from ._base import plant_kernel, with_derived, zoo_plant
from ._hydraulic import end_stop, spool_rate, valve_flows, valve_gain

__all__ = ["FLOW_ACTUATOR"]

_PARAMETERS = {
    "m": (80.0, "kg"), "A": (5.0e-4, "m2"), "V0": (1.5e-4, "m3"), "beta": (1.2e9, "Pa"), "pS": (2.1e7, "Pa"),
    "pT": (0.0, "Pa"), "Qn": (6.0e-5, "m3/s"), "dpn": (7.0e6, "Pa"), "dpe": (1.0e5, "Pa"),
    "Cl": (2.0e-13, "m3/(s*Pa)"), "tauv": (0.005, "s"), "rmax": (100.0, "1/s"), "Kp": (400.0, "1/m"),
    "Kdp": (1.0e-7, "1/Pa"), "taudp": (0.05, "s"), "kload": (5.0e5, "N/m"), "Fc": (400.0, "N"),
    "veps": (0.002, "m/s"), "bv": (800.0, "N*s/m"), "stroke": (0.05, "m"), "kstop": (5.0e7, "N/m"),
}
_KV = len(_PARAMETERS)          # the valve flow gain, derived, in p


# Not cached (nor are the other functions of the plant): _deriv calls the jitted functions of _hydraulic.py
# (see dfid_fmi.zoo._base).
@numba.njit
def _friction(v, p):
    return p[16] * np.tanh(v / p[17]) + p[18] * v


@numba.njit
def _command(x, u, p):
    return p[12] * (1e-3 * u[0] - x[0]) - p[13] * (x[2] - x[3] - x[5])


@numba.njit
def _deriv(x, u, p, dx):
    m, A, V0, beta, pS, pT, dpe, Cl = p[0], p[1], p[2], p[3], p[4], p[5], p[8], p[9]
    qa, qb = valve_flows(x[4], x[2], x[3], pS, pT, p[_KV], dpe)
    dp = x[2] - x[3]
    leak = Cl * dp
    dx[0] = x[1]
    dx[1] = (A * dp - p[15] * x[0] - _friction(x[1], p) + end_stop(x[0], p[19], p[20])) / m
    dx[2] = beta / (V0 + A * x[0]) * (qa - A * x[1] - leak)
    dx[3] = beta / (V0 - A * x[0]) * (A * x[1] - qb + leak)
    dx[4] = spool_rate(_command(x, u, p), x[4], p[10], p[11])
    dx[5] = (dp - x[5]) / p[14]


@numba.njit
def _output(x, u, p, y):
    y[0] = 1e3 * x[0]
    y[1] = 1e3 * x[1]
    y[2] = 1e-5 * (x[2] - x[3])
    y[3] = x[4]
    y[4] = _command(x, u, p)
    y[5] = _friction(x[1], p)


def _valid(q):
    """True for physical parameters (supply above tank, volumes beyond the stroke, positive gains, time constants)."""
    m, A, V0, beta, pS, pT, Qn, dpn, dpe, Cl, tauv, rmax = q[:12]
    return bool(m > 0 and A > 0 and V0 > A * q[19] and beta > 0 and pS > pT and Qn > 0 and dpn > 0 and dpe > 0
                and Cl >= 0 and tauv > 0 and rmax > 0 and q[14] > 0 and q[17] > 0 and q[19] > 0)


def _at_rest(q):
    """The state at rest: piston and spool centred, both chambers at the mean of supply and tank."""
    p0 = 0.5 * (q[4] + q[5])
    return np.array([0.0, 0.0, p0, p0, 0.0, 0.0])


_kernel = plant_kernel(_deriv, _output, _at_rest, _valid, lambda q: with_derived(q, valve_gain(q[6], q[7])))

FLOW_ACTUATOR = zoo_plant(
    "flow-actuator", _kernel, __doc__,
    inputs={"u": "mm"}, outputs={"x": "mm", "v": "mm/s", "dp": "bar", "spool": "1", "cmd": "1", "Ff": "N"},
    controlled=("x",), parameters=_PARAMETERS, n_sub=2,
    description="flow-limited servo-hydraulic actuator with seal friction: setpoint u [mm] -> displacement x [mm]",
    nonlinearity="valve flow saturation at the test level (small valve), orifice law, oil compressibility, "
                 "Coulomb + viscous seal friction",
    travel=(40.0,), drive_rms=(1.0,), response_rms={"mild": (1.2,), "active": (1.6,)},
    kinds={"mild": "broadband", "active": "broadband"}, low_hz=0.5, input_range={"u": (-40.0, 40.0)},
    linear_range={"cmd": (-1.0, 1.0)},
)
