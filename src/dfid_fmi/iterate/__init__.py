"""DFID update laws and the batch loop that runs them against a rig."""

from ..errors import DfidAborted, DfidConfigError
from .adaptive_frf import AdaptiveInverseFRF
from .base import UpdateLaw, check_step
from .inverse_fir import InverseFIR, design_inverse_fir
from .inverse_frf import InverseFRF
from .limits import DriveLimits
from .loop import DfidResult, run_dfid
from .lure_model import LureModelIteration
from .model_iteration import NonlinearModelIteration
from .norm_optimal import ConjugateGradientPT, LineSearchPT, NormOptimalILC
from .refit import RefitInverse
from .pt_fxlms import PTFxLMS, max_gain_squared, pt_fxlms_batch, pt_fxlms_per_sample
from .slices import parse_slice, slice_mask

#: the update-law registry: CLI ``--method`` and campaign ``law`` names -> classes
LAWS = {cls.name: cls for cls in (PTFxLMS, InverseFIR, InverseFRF, LineSearchPT, ConjugateGradientPT, NormOptimalILC,
                                  RefitInverse, NonlinearModelIteration, AdaptiveInverseFRF, LureModelIteration)}


#: the law `dfid run` and campaigns use when none is named: the fewest physical tests on the zoo of
#: held-out plants (benchmarks/bench_zoo.py); it is adaptive-frf, test for test, wherever its Lur'e model
#: has no stage (a good linear model, no identification record, ...); PT-Fx-LMS stays the law of `dfid paper`
DEFAULT_LAW = "lure-model"


def law_class(method: str) -> type[UpdateLaw]:
    """The update-law class registered under ``method`` (see ``LAWS``)."""
    key = str(method).lower()
    if key not in LAWS:
        raise DfidConfigError(f"unknown update law {method!r}; laws: {sorted(LAWS)}", field="law")
    return LAWS[key]


def make_law(method: str, step: float | None = None, *, rig=None, model=None, **options) -> UpdateLaw:
    """An update law by its registered name, from settings (see :meth:`UpdateLaw.options`).

    Laws that need more than settings take it from ``rig`` and ``model`` through their
    :meth:`UpdateLaw.from_options` (``refit-inverse``, ``nonlinear-model`` and ``lure-model``: the
    identification record; ``nonlinear-model`` also fits its NARX model there, ``narx_options`` keyword).
    """
    if step is not None:
        options["step"] = step
    return law_class(method).from_options(options, rig=rig, model=model)


__all__ = ["UpdateLaw", "PTFxLMS", "InverseFIR", "InverseFRF", "run_dfid", "DfidResult", "DfidAborted",
           "LineSearchPT", "ConjugateGradientPT", "NormOptimalILC", "RefitInverse", "NonlinearModelIteration", "AdaptiveInverseFRF",
           "LureModelIteration",
           "DriveLimits", "check_step", "law_class", "DEFAULT_LAW",
           "design_inverse_fir", "max_gain_squared", "pt_fxlms_batch", "pt_fxlms_per_sample",
           "slice_mask", "parse_slice", "LAWS", "make_law"]
