"""``shaker``: an electrodynamic shaker with a resonant fixture and specimen, under acceleration control.

Physical meaning
----------------
A random-vibration test: an electrodynamic shaker drives a fixture carrying a specimen, and the
controller's accelerometer sits on the fixture (the control point). The power amplifier is a
current (transconductance) amplifier: it makes the coil current follow ``Gi·u`` through its
current loop (time constant ``taua``), with the command clipped to its current limit
``±Imax`` (the amplifier's saturation) and the coil voltage it needs,
``R·i + L·di/dt + Bl·va`` (coil resistance, inductance and back-EMF of the armature velocity),
clipped to its voltage rail ``±Vmax`` (then the current rises only as fast as the rail allows).
The coil force ``Bl·i`` drives the armature (mass ``ma``) on its flexure suspension, which
stiffens progressively towards the stroke limit: ``ks·xa·(1 + (xa/xp)^4)`` (twice ``ks`` at
``xa = xp``, five times at the 12.7 mm stroke), damped by ``cs``. The fixture (mass ``mf``) is
bolted to the armature through the joint stiffness ``kf`` (damping ``cf``), the specimen (mass
``msp``) sits on the fixture through ``ksp`` (damping ``csp``): besides the suspension mode
(≈ 10 Hz, ζ ≈ 0.07) a specimen mode at ≈ 180 Hz, whose anti-resonance at ≈ 160 Hz (the
specimen absorbing the fixture's motion) is a notch in the control-point acceleration where the
drive must push hardest, and a fixture/armature mode at ≈ 420 Hz, both lightly damped
(ζ ≈ 0.024). The control-point acceleration is the fixture's. Gravity is carried by the
shaker's load support: displacements are measured from the centred, static armature, so zero
drive keeps every output at 0. The test content is 5–500 Hz, so the plant's step is 0.25 ms.

Channels
--------
Input ``u [V]``: amplifier input (current command ``Gi·u``; authority ±10 V, ±60 A of
command against the 30 A limit).
Outputs ``acc [m/s2]`` (control-point acceleration on the fixture, the controlled output),
``i [A]`` (coil current), ``icmd [1]`` (current command over the limit, ``Gi·u/Imax``: the
amplifier limits the current where ``|icmd| > 1``), ``vcoil [V]`` (coil voltage: the rail
limits where ``|vcoil| = Vmax``), ``xa [mm]`` (armature displacement), ``aspec [m/s2]``
(specimen acceleration).

Parameters
----------
``Gi [A/V]`` amplifier transconductance (6), ``Imax [A]`` amplifier current limit (30),
``taua [s]`` current-loop time constant (1.5e-4), ``Vmax [V]`` amplifier voltage rail (80),
``R [Ohm]`` coil resistance (0.6), ``L [H]`` coil inductance (4.0e-4), ``Bl [N/A]`` force
constant (18), ``ma [kg]`` armature mass (2.0), ``ks [N/m]`` flexure stiffness (2.5e4),
``xp [m]`` flexure progression length (0.009), ``cs [N*s/m]`` suspension damping (60),
``mf [kg]`` fixture mass (3.0), ``kf [N/m]`` armature-fixture joint stiffness (8.0e6),
``cf [N*s/m]`` joint damping (120), ``msp [kg]`` specimen mass (1.5), ``ksp [N/m]`` specimen
mount stiffness (1.5e6), ``csp [N*s/m]`` specimen mount damping (60), ``nSubSteps [1]`` RK4
sub-steps per 0.25 ms step (2).
"""

from __future__ import annotations

import numba

from ._base import plant_kernel, zoo_plant

__all__ = ["SHAKER"]

#: the shaker's communication step [s] (content to 500 Hz)
STEP_SIZE = 0.00025

_PARAMETERS = {
    "Gi": (6.0, "A/V"), "Imax": (30.0, "A"), "taua": (1.5e-4, "s"), "Vmax": (80.0, "V"), "R": (0.6, "Ohm"),
    "L": (4.0e-4, "H"), "Bl": (18.0, "N/A"), "ma": (2.0, "kg"), "ks": (2.5e4, "N/m"), "xp": (0.009, "m"),
    "cs": (60.0, "N*s/m"), "mf": (3.0, "kg"), "kf": (8.0e6, "N/m"), "cf": (120.0, "N*s/m"), "msp": (1.5, "kg"),
    "ksp": (1.5e6, "N/m"), "csp": (60.0, "N*s/m"),
}


@numba.njit(cache=True)
def _current_rate(x, u, p):
    """di/dt [A/s]: the current loop towards the limited command, at most what the voltage rail allows."""
    Gi, Imax, taua, Vmax, R, L, Bl = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    ref = min(Imax, max(-Imax, Gi * u[0]))
    rate = (ref - x[0]) / taua
    back = R * x[0] + Bl * x[2]
    return min((Vmax - back) / L, max((-Vmax - back) / L, rate))


@numba.njit(cache=True)
def _accelerations(x, p):
    """Armature, fixture and specimen accelerations [m/s2]."""
    Bl, ma, ks, xp, cs, mf, kf, cf, msp, ksp, csp = (p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13], p[14],
                                                     p[15], p[16])
    xa, va, xf, vf, xs, vs = x[1], x[2], x[3], x[4], x[5], x[6]
    r = xa / xp
    r2 = r * r
    joint = kf * (xa - xf) + cf * (va - vf)
    mount = ksp * (xf - xs) + csp * (vf - vs)
    aa = (Bl * x[0] - ks * xa * (1.0 + r2 * r2) - cs * va - joint) / ma
    return aa, (joint - mount) / mf, mount / msp


@numba.njit(cache=True)
def _deriv(x, u, p, dx):
    aa, af, asp = _accelerations(x, p)
    dx[0] = _current_rate(x, u, p)
    dx[1] = x[2]
    dx[2] = aa
    dx[3] = x[4]
    dx[4] = af
    dx[5] = x[6]
    dx[6] = asp


@numba.njit(cache=True)
def _output(x, u, p, y):
    aa, af, asp = _accelerations(x, p)
    y[0] = af
    y[1] = x[0]
    y[2] = p[0] * u[0] / p[1]
    y[3] = p[4] * x[0] + p[5] * _current_rate(x, u, p) + p[6] * x[2]
    y[4] = 1e3 * x[1]
    y[5] = asp


def _valid(q):
    """True for physical parameters (positive gains, limits, coil, masses and the progression length)."""
    return bool(all(q[i] > 0 for i in (0, 1, 2, 3, 5, 7, 9, 11, 14)) and q[4] >= 0)


_kernel = plant_kernel(_deriv, _output, 7, _valid)

SHAKER = zoo_plant(
    "shaker", _kernel, __doc__,
    inputs={"u": "V"}, outputs={"acc": "m/s2", "i": "A", "icmd": "1", "vcoil": "V", "xa": "mm", "aspec": "m/s2"},
    controlled=("acc",), parameters=_PARAMETERS, n_sub=2, step_size=STEP_SIZE,
    description="electrodynamic shaker, resonant fixture + specimen: amplifier input u [V] -> control-point "
                "acceleration acc [m/s2]",
    nonlinearity="amplifier current limit and voltage rail, progressively stiffening flexure; modes at 180 and "
                 "420 Hz",
    travel=(300.0,), drive_rms=(1.0,), response_rms={"mild": (27.0,), "active": (38.0,)},
    kinds={"mild": "shaker", "active": "shaker"}, low_hz=5.0, pilot_hz=(2.0, 600.0), input_range={"u": (-10.0, 10.0)},
    linear_range={"icmd": (-1.0, 1.0)},
)
