"""Identification: excitation design, FIR models by LMS / least squares, FRF estimates with
coherence, linearization (python-control and numeric), and the LinearModel result object.

Every FIR kernel here returns taps of shape (Q, P, M) — for one input too — and LMS learning
curves of shape (epochs, P); :data:`METHODS` lists the method names :func:`identify` accepts.
"""

from .excitation import band_limited_noise, chirp, fade_and_scale, multisine, pink_noise
from .fir import lms_fir, ls_fir, ls_fir_records, nlms_epoch
from .frf import CoherenceWarning, estimate_frf, estimate_frf_mimo, frf_to_fir, low_coherence_bands
from .identify import METHODS, ExcitationError, identify, model_quality
from .linearize import linearize_suspension, numeric_linearization, suspension_state_space
from .lure import LureModel, MimoLureModel, fit_lure
from .model import LinearModel, fir_filter

__all__ = [
    "band_limited_noise", "pink_noise", "multisine", "chirp", "fade_and_scale",
    "lms_fir", "ls_fir", "ls_fir_records", "nlms_epoch",
    "estimate_frf", "estimate_frf_mimo", "frf_to_fir", "low_coherence_bands", "CoherenceWarning",
    "identify", "model_quality", "ExcitationError", "METHODS",
    "linearize_suspension", "numeric_linearization", "suspension_state_space",
    "LinearModel", "fir_filter", "LureModel", "MimoLureModel", "fit_lure",
]
