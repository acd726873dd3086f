"""The zoo's registry: :data:`ZOO` (name -> plant) and :func:`zoo_rig`, a rig playing one of them.

A module of its own so that :mod:`.targets`, which plays the plants to make their targets, imports it
without importing the package that imports :mod:`.targets`.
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

__all__ = ["ZOO", "zoo_rig"]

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
