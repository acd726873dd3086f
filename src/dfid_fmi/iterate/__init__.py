"""DFID update laws and the batch loop that runs them against a rig."""

from .base import UpdateLaw
from .inverse_fir import InverseFIR, design_inverse_fir
from .inverse_frf import InverseFRF
from .limits import DriveLimits
from .loop import DfidAborted, DfidResult, run_dfid
from .model_iteration import NonlinearModelIteration
from .norm_optimal import ConjugateGradientPT, LineSearchPT, NormOptimalILC
from .refit import RefitInverse
from .pt_fxlms import PTFxLMS, max_gain_squared, pt_fxlms_batch, pt_fxlms_per_sample
from .slices import parse_slice, slice_mask

LAWS = {"pt-fxlms": PTFxLMS, "inverse-fir": InverseFIR, "inverse-frf": InverseFRF,
        "pt-linesearch": LineSearchPT, "pt-cg": ConjugateGradientPT, "norm-optimal": NormOptimalILC,
        "refit-inverse": RefitInverse, "nonlinear-model": NonlinearModelIteration}

#: laws that need the identification record (``rig`` and ``model`` passed to :func:`make_law`)
NEEDS_DATA = {"refit-inverse", "nonlinear-model"}


def make_law(method: str, step: float | None = None, *, rig=None, model=None, **kwargs) -> UpdateLaw:
    """An update law by CLI name (see ``LAWS``).

    ``refit-inverse`` and ``nonlinear-model`` also need the rig and the LinearModel: their
    identification record (kept in memory, or regenerated and played again) is refitted, and for
    ``nonlinear-model`` a polynomial NARX model is fitted on it (``narx_options`` keyword).
    Given the model, ``inverse-frf`` corrects only inside the band the model was identified in
    (unless ``band_hz`` is passed): outside it the model is not measured.
    """
    key = method.lower()
    if key not in LAWS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(LAWS)}")
    if step is not None:
        kwargs["step"] = step
    if key == "inverse-frf" and model is not None and "band_hz" not in kwargs:
        band = (model.info.get("auto") or {}).get("band_hz") or model.info.get("band_hz")
        if band:
            kwargs["band_hz"] = tuple(band)
    if key in NEEDS_DATA:
        if rig is None or model is None:
            raise ValueError(f"the {key} law needs the rig and its LinearModel")
        from ..identify.narx import identification_data, narx_for_rig

        if key == "nonlinear-model":
            kwargs.setdefault("narx", narx_for_rig(rig, model, **kwargs.pop("narx_options", {})))
        else:
            kwargs.setdefault("id_data", [identification_data(rig, model)])
    return LAWS[key](**kwargs)


__all__ = ["UpdateLaw", "PTFxLMS", "InverseFIR", "InverseFRF", "run_dfid", "DfidResult", "DfidAborted",
           "LineSearchPT", "ConjugateGradientPT", "NormOptimalILC", "RefitInverse", "NonlinearModelIteration",
           "NEEDS_DATA", "DriveLimits",
           "design_inverse_fir", "max_gain_squared", "pt_fxlms_batch", "pt_fxlms_per_sample",
           "slice_mask", "parse_slice", "LAWS", "make_law"]
