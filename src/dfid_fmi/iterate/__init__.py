"""DFID update laws and the batch loop that runs them against a rig."""

from .base import UpdateLaw
from .inverse_fir import InverseFIR, design_inverse_fir
from .inverse_frf import InverseFRF
from .loop import DfidAborted, DfidResult, run_dfid
from .pt_fxlms import PTFxLMS, max_gain_squared, pt_fxlms_batch, pt_fxlms_per_sample
from .slices import parse_slice, slice_mask

LAWS = {"pt-fxlms": PTFxLMS, "inverse-fir": InverseFIR, "inverse-frf": InverseFRF}


def make_law(method: str, step: float | None = None, **kwargs) -> UpdateLaw:
    """An update law by CLI name (``pt-fxlms``, ``inverse-fir``, ``inverse-frf``)."""
    key = method.lower()
    if key not in LAWS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(LAWS)}")
    if step is not None:
        kwargs["step"] = step
    return LAWS[key](**kwargs)


__all__ = ["UpdateLaw", "PTFxLMS", "InverseFIR", "InverseFRF", "run_dfid", "DfidResult", "DfidAborted",
           "design_inverse_fir", "max_gain_squared", "pt_fxlms_batch", "pt_fxlms_per_sample",
           "slice_mask", "parse_slice", "LAWS", "make_law"]
