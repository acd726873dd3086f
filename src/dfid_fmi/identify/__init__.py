"""Identification: excitation design, FIR models by LMS / least squares, FRF estimates with
coherence, linearization (python-control and numeric), and the LinearModel result object."""

from .excitation import band_limited_noise, chirp, multisine, pink_noise
from .fir import lms_fir, ls_fir
from .frf import CoherenceWarning, estimate_frf, estimate_frf_mimo, frf_to_fir, low_coherence_bands
from .identify import METHODS, ExcitationError, identify, model_quality
from .linearize import linearize_suspension, numeric_linearization, suspension_state_space
from .model import LinearModel, fir_filter

__all__ = [
    "band_limited_noise", "pink_noise", "multisine", "chirp",
    "lms_fir", "ls_fir", "estimate_frf", "estimate_frf_mimo", "frf_to_fir", "low_coherence_bands", "CoherenceWarning",
    "identify", "model_quality", "ExcitationError", "METHODS",
    "linearize_suspension", "numeric_linearization", "suspension_state_space",
    "LinearModel", "fir_filter",
]
