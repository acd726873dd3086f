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

from ..errors import DfidConfigError
from ..rig.python import PythonRig
from ._base import ZooPlant
from .beam import COUPLED_2X2
from .bumpstop import BUMP_STOP
from .damper import ASYM_DAMPER
from .delay import DELAY
from .flowactuator import FLOW_ACTUATOR
from .friction import FRICTION
from .hysteresis import BOUC_WEN
from .quartercar import QUARTER_CAR_PAD
from .road2post import ROAD_2POST
from .road4post import ROAD_4POST
from .servohydraulic import VALVE
from .shaker import SHAKER
from .structure import LIGHTLY_DAMPED
from .targets import SPECTRA, TARGET_KINDS, ZooTargets, zoo_targets

__all__ = ["ZOO", "ZooPlant", "ZooTargets", "zoo_rig", "zoo_targets", "TARGET_KINDS", "SPECTRA"]

#: registry name -> zoo plant
ZOO: dict[str, ZooPlant] = {zp.name: zp for zp in (LIGHTLY_DAMPED, DELAY, BUMP_STOP, ASYM_DAMPER, BOUC_WEN,
                                                   FRICTION, VALVE, QUARTER_CAR_PAD, COUPLED_2X2,
                                                   ROAD_2POST, ROAD_4POST, FLOW_ACTUATOR, SHAKER)}


def zoo_rig(name: str, outputs=None, *, step_size: float | None = None, **overrides) -> PythonRig:
    """A :class:`~dfid_fmi.PythonRig` playing a zoo plant.

    Parameters
    ----------
    name : str
        A key of :data:`ZOO`.
    outputs : sequence of str or "all", optional
        Response channels (default: the plant's controlled outputs, the channels of its targets;
        ``"all"``: every output, diagnostics included).
    step_size : float, optional
        Communication step [s] (default: the plant's own, ``ZOO[name].step_size``, the step its
        targets are made at: 1 ms, 0.25 ms for the shaker).
    **overrides
        Parameter values by name, in the units of ``ZOO[name].plant.units``.

    Returns
    -------
    PythonRig
    """
    if name not in ZOO:
        raise DfidConfigError(f"unknown zoo plant {name!r}; available: {sorted(ZOO)}", field="name")
    zp = ZOO[name]
    if outputs is None:
        outputs = zp.outputs
    elif isinstance(outputs, str) and outputs == "all":
        outputs = zp.plant.outputs
    return PythonRig(zp.plant, outputs=outputs, step_size=step_size, start_values=overrides)
