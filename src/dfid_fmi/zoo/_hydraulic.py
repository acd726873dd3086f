"""Servo-valve and actuator pieces shared by the zoo's hydraulic lab plants.

Leaf functions only (they call no jitted function of another module), so they are cached; the
plant functions that call them are not (see :mod:`dfid_fmi.zoo._base`). SI units throughout.

* :func:`orifice` -- the regularised orifice law ``sign(dp)·sqrt(|dp|)``;
* :func:`valve_flows` -- a critically lapped 4-way valve: the flows into chamber A and out of
  chamber B at a spool position (spool -1 … 1, flow gain ``kv`` per unit spool and sqrt(Pa));
* :func:`spool_rate` -- the spool's first-order response to its command, with the command
  clipped to the spool stroke (±1) and the spool speed clipped to ``rate`` [1/s];
* :func:`end_stop` -- the force of stiff piston end stops (cushions) beyond ``±stroke``.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["orifice", "valve_flows", "spool_rate", "end_stop", "valve_gain"]


@numba.njit(cache=True)
def orifice(dp, dpe):
    """``sign(dp)·sqrt(|dp|)`` [sqrt(Pa)], laminar (linear) below about ``dpe`` [Pa]."""
    return dp / np.sqrt(np.sqrt(dp * dp + dpe * dpe))


@numba.njit(cache=True)
def valve_flows(xs, pa, pb, ps, pt, kv, dpe):
    """Flow into chamber A and out of chamber B [m3/s] at spool ``xs`` (P->A, B->T for xs > 0)."""
    if xs >= 0.0:
        return kv * xs * orifice(ps - pa, dpe), kv * xs * orifice(pb - pt, dpe)
    return kv * xs * orifice(pa - pt, dpe), kv * xs * orifice(ps - pb, dpe)


@numba.njit(cache=True)
def spool_rate(cmd, xs, tauv, rate):
    """Spool speed [1/s]: towards ``cmd`` clipped to ±1 with time constant ``tauv``, at most ``rate``."""
    target = min(1.0, max(-1.0, cmd))
    return min(rate, max(-rate, (target - xs) / tauv))


@numba.njit(cache=True)
def end_stop(x, stroke, kstop):
    """Force of the piston end stops [N] (restoring, stiffness ``kstop``) beyond ``±stroke``."""
    if x > stroke:
        return -kstop * (x - stroke)
    if x < -stroke:
        return -kstop * (x + stroke)
    return 0.0


def valve_gain(qn, dpn):
    """Flow gain ``kv = Qn/sqrt(dpn/2)`` [m3/(s*sqrt(Pa))] of a valve rated ``Qn`` at a valve drop ``dpn``."""
    return qn / np.sqrt(0.5 * dpn)
