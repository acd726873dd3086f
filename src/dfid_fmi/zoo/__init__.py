"""A zoo of held-out plants for benchmarking DFID on plants the project was never tuned on.

Every plant is a numba kernel (classical RK4 sub-steps at its communication step: 1 ms, 0.25 ms
for the shaker) wrapped in a :class:`~dfid_fmi.rig.python_plants.PythonPlant`, starts at rest
at its operating point (zero drive keeps it there) and documents the physical meaning and the
units of every channel and parameter (the family module's docstring, also in
:attr:`ZooPlant.doc`, and ``plant.units``). :func:`zoo_targets` gives, per plant, a target per
kind of :attr:`ZooPlant.kinds`, each the response to a known drive, so an exact solution
exists: for the first nine a ``paper-like`` (≈99 % of the energy below 4 Hz) and a
``broadband`` (content to 15–20 Hz) target; the lab plants after them (harsher: the actuators'
authority declared in ``plant.input_range``, and their drives within it) a ``mild`` target,
where their main nonlinearity just starts, and an ``active`` one, where it acts on 0.5–3 % of
the samples (:meth:`ZooPlant.activity`; road spectrum 0.5–25 Hz on the road simulators,
broadband on the actuator, 5–500 Hz on the shaker).

=================  ========================================================  =============
name               meaning (input → controlled output)                        nonlinearity
=================  ========================================================  =============
lightly-damped     2-DOF structure on a shaker, F [N] → x2 [m]               none (ζ1 0.02)
delay              remote servo, 20 ms transport delay, u [mm] → x [mm]      none (delay)
bump-stop          body corner, exponential end stops, F [N] → y [m]         end stops
asym-damper        suspension, 3:1 rebound/compression damper, F → y [m]     rectifying
bouc-wen           mass on an elastomer mount, F [N] → x [m]                 hysteresis
friction           PD-servoed carriage, u [mm] → x [mm]                      Coulomb+Stribeck
valve              servo-hydraulic actuator, u [mm] → x [mm]                 valve saturation
quarter-car-pad    quarter car on a pad, zr [m] → deflection [m]             stop + damper
coupled-2x2        beam on two actuators, F1, F2 [N] → y1, y2 [m]            cubic springs
road-2post         half car on two servo-hydraulic posts, post setpoints      tyre lift-off,
                   u_f, u_r [mm] → body accelerations a_f, a_r [m/s2]         valve, dampers
road-4post         full car on four posts, u_fl … u_rr [mm] → spindle         tyre lift-off,
                   displacements zw_fl … zw_rr [mm]                           valve, dampers
flow-actuator      small-valve actuator with seal friction, u [mm] → x [mm]  valve saturation
shaker             electrodynamic shaker, fixture + specimen modes,           current limit
                   u [V] → control-point acc [m/s2] (0.25 ms step)
=================  ========================================================  =============
"""

from __future__ import annotations

from ._base import ZooPlant
from .registry import ZOO, zoo_rig
from .targets import SPECTRA, TARGET_KINDS, ZooTargets, zoo_targets

__all__ = ["ZOO", "ZooPlant", "ZooTargets", "zoo_rig", "zoo_targets", "TARGET_KINDS", "SPECTRA"]
