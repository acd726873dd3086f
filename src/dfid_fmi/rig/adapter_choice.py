"""Which adapter plays an FMU: :func:`fmi_adapter` picks the co-simulation adapter of :mod:`.adapters` or the
model-exchange one of :mod:`.me` from the model description (a module of its own so that neither of those
imports the other back).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import FmuKindError
from .adapters import CS_ADAPTERS, FmiAdapter
from .me import me_adapter

__all__ = ["fmi_adapter"]


def _kinds_text(md) -> str:
    kinds = [k for k, p in (("co-simulation", md.coSimulation), ("model exchange", md.modelExchange),
                            ("scheduled execution", getattr(md, "scheduledExecution", None))) if p]
    return " and ".join(kinds) or "no known interface"


def fmi_adapter(md, path: Path, log, *, interface: str = "auto", **options) -> FmiAdapter:
    """The adapter for the FMI version and kind of model description ``md`` (of FMU ``path``).

    Parameters
    ----------
    interface : {"auto", "cs", "me"}
        Which interface to play: "auto" takes co-simulation when the FMU has it, else model
        exchange.
    options
        Passed to a model-exchange adapter (``me_substeps``).

    Raises
    ------
    FmuKindError
        FMI 1.0 (or an unknown version), no usable interface (scheduled execution only, or the
        interface asked for is missing), or a model-exchange FMU with event indicators.
    """
    major = md.fmiVersion.split(".")[0]
    if major not in ("2", "3"):
        raise FmuKindError(f"{path} is an FMI {md.fmiVersion} FMU; FmuRig plays FMI 2.0 and 3.0 FMUs")
    if interface == "auto":
        interface = "cs" if md.coSimulation is not None else "me" if md.modelExchange is not None else None
    part = {"cs": md.coSimulation, "me": md.modelExchange, None: None}[interface]
    if part is None:
        wanted = {"cs": "co-simulation", "me": "model exchange", None: "co-simulation or model exchange"}[interface]
        raise FmuKindError(f"{path} is a {_kinds_text(md)} FMU without {wanted}; FmuRig plays FMI 2.0 and "
                           "3.0 co-simulation and model-exchange FMUs. Export the model as co-simulation or "
                           "model exchange to use it as a rig")
    if interface == "cs":
        return CS_ADAPTERS[int(major)](log, md=md, path=path)
    return me_adapter(int(major), md, path, log, **options)
