"""The update-law interface: one module per law, a shared base class (after padasip).

Every law honours one contract (checked for every registered law by ``tests/iterate/test_contract.py``):

* it is built from settings only — :meth:`UpdateLaw.options` lists them with their defaults,
  :meth:`UpdateLaw.from_options` builds a law from a dict of them (unknown names raise
  :class:`~dfid_fmi.errors.DfidConfigError`) and from what it needs of the rig and model;
* its step (μₙ or β) is range-checked by :func:`check_step`;
* :meth:`UpdateLaw.setup` binds it to a model, a target and an optional time-slice mask;
  options it cannot honour for that model (a SISO-only law on a MIMO model, ``svd`` for one
  channel, ...) raise there instead of being ignored;
* :meth:`UpdateLaw.correction` returns a (K, M) array;
* :meth:`UpdateLaw.describe` is JSON-serializable.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod

import numpy as np

from ..errors import DfidConfigError
from ..identify.model import LinearModel

__all__ = ["UpdateLaw", "check_step"]


def check_step(step, law: str, *, upper: float | None = None, per_channel: bool = False):
    """The one validator of a law's step (μₙ or β): finite, > 0 and, if given, <= ``upper``.

    Parameters
    ----------
    step : float or sequence of float
        The step; a sequence (one value per input channel) only with ``per_channel``.
    law : str
        The law's name, for the message.
    upper : float, optional
        Largest allowed value.
    per_channel : bool
        Accept one value per input channel.

    Returns
    -------
    float or ndarray
        ``float(step)``, or a 1-D float array with ``per_channel``.
    """
    try:
        arr = np.atleast_1d(np.asarray(step, dtype=np.float64))
    except (TypeError, ValueError):
        raise DfidConfigError(f"{law}: step must be a number, got {step!r}", field="step") from None
    if arr.ndim != 1 or arr.size == 0 or (arr.size > 1 and not per_channel):
        raise DfidConfigError(f"{law}: step must be one number{' or one per input' if per_channel else ''}, "
                              f"got {step!r}", field="step")
    bound = "" if upper is None else f" and <= {upper:g}"
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0) or (upper is not None and np.any(arr > upper)):
        raise DfidConfigError(f"{law}: step must be > 0{bound}, got {step!r}", field="step")
    return arr if per_channel else float(arr[0])


class UpdateLaw(ABC):
    """Turns (drive, error, model) into the next drive's correction.

    The loop (:func:`dfid_fmi.run_dfid`) calls :meth:`setup` once, then :meth:`correction`
    after every physical test, and plays ``drive + scale · mask · correction`` where ``scale``
    is the law's current step multiplier (halved on rollback) and ``mask`` the time-slice weight.
    A law knows nothing of rigs or FMUs: it sees arrays and a :class:`LinearModel`.

    Subclasses implement :meth:`_setup` and :meth:`correction`; ``step`` is the law's nominal
    step (μₙ or β), ``scale`` multiplies it.
    """

    #: short name used in logs and the CLI
    name: str = "law"
    #: constructor parameters that take objects (arrays, fitted models), not settings: they are
    #: not offered by :meth:`options` and never come from a CLI flag or a campaign file
    objects: tuple = ()

    #: after a test that needed no rollback the loop doubles a halved ``scale`` back towards 1 (a law that
    #: learns from the rolled-back test can take its full step again); False: a halved scale stays halved
    scale_recovers: bool = False

    def __init__(self):
        self.scale = 1.0
        self.model: LinearModel | None = None
        #: time-slice weight (K, 1) in [0, 1] or None, bound by :meth:`setup`. Laws may use it
        #: inside their own computation (the loop masks their correction anyway).
        self.mask: np.ndarray | None = None

    # ------------------------------------------------------------------ construction

    @classmethod
    def options(cls) -> dict:
        """The law's settings and their defaults (constructor keywords, objects excluded)."""
        sig = inspect.signature(cls.__init__)
        return {n: (None if p.default is inspect.Parameter.empty else p.default)
                for n, p in sig.parameters.items()
                if n != "self" and n not in cls.objects and p.kind is p.POSITIONAL_OR_KEYWORD}

    @classmethod
    def check_options(cls, options: dict) -> None:
        """Raise :class:`DfidConfigError` naming any option the law does not have."""
        allowed = cls.options()
        for key in options:
            if key not in allowed:
                raise DfidConfigError(f"{key!r} is not an option of the {cls.name} law; options: {sorted(allowed)}",
                                      field=key)

    @classmethod
    def validate_options(cls, options: dict) -> None:
        """Raise :class:`DfidConfigError` for unknown options or bad values (builds the law once)."""
        cls.check_options(options)
        cls(**{k: v for k, v in options.items() if k in inspect.signature(cls.__init__).parameters})

    @classmethod
    def from_options(cls, options: dict, *, rig=None, model=None) -> UpdateLaw:
        """Build the law from settings (see :meth:`options`).

        ``options`` may also hold the law's :attr:`objects` (a ready inverse, a fitted model, an
        identification record) to share them between runs. Laws that need more than settings
        override this and take what is missing from ``rig`` and ``model``.
        """
        settings, objects = cls.split_objects(options)
        cls.check_options(settings)
        return cls(**settings, **objects)

    @classmethod
    def split_objects(cls, options: dict) -> tuple[dict, dict]:
        """``(settings, objects)``: the options without and with the law's :attr:`objects`."""
        return ({k: v for k, v in options.items() if k not in cls.objects},
                {k: v for k, v in options.items() if k in cls.objects})

    # ------------------------------------------------------------------ use

    def reset_memory(self) -> None:  # noqa: B027 - optional hook
        """Forget state carried between iterations (by default called after a rollback: see :meth:`rejected`)."""

    def rejected(self, drive: np.ndarray, error: np.ndarray) -> None:
        """A test the loop rolled back (its ``drive`` and ``error``); the next correction starts from the best.

        By default the law forgets its memory (:meth:`reset_memory`); a law that learns from every test may
        keep the measurement instead."""
        self.reset_memory()

    def setup(self, model: LinearModel, target: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Bind the law to a model, a target (K, P) and a time-slice weight (K, 1) or None."""
        if model is None:
            raise DfidConfigError(f"the {self.name} law needs a LinearModel", field="model")
        target = np.asarray(target, dtype=np.float64)
        if target.ndim != 2 or target.shape[1] != model.taps.shape[1]:
            raise DfidConfigError(f"target of shape {target.shape} does not fit a model with outputs "
                                  f"{list(model.outputs)}", field="target")
        if mask is not None and np.shape(mask) != (target.shape[0], 1):
            raise DfidConfigError(f"the time-slice mask has shape {np.shape(mask)}, not ({target.shape[0]}, 1)",
                                  field="slices")
        self.model = model
        self.mask = mask
        self.n_samples = target.shape[0]
        self._setup(model, target)

    def _setup(self, model: LinearModel, target: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Precomputation hook."""

    def _require_siso(self, model: LinearModel) -> None:
        """Raise when the model is not single-input single-output (for SISO-only laws)."""
        if model.taps.shape[1:] != (1, 1):
            raise DfidConfigError(f"the {self.name} law is single-input single-output; the model maps "
                                  f"{list(model.inputs)} -> {list(model.outputs)} (use inverse-frf, pt-fxlms "
                                  "or norm-optimal for several channels)", field="law")

    @abstractmethod
    def correction(self, drive: np.ndarray, error: np.ndarray) -> np.ndarray:
        """Proposed drive change (K, M) at scale 1 for the error ``e = d − y`` (K, P)."""

    @property
    def effective_step(self) -> float:
        """The step actually applied (nominal step × scale), for the log."""
        return float(getattr(self, "step", 1.0)) * self.scale

    def describe(self) -> dict:
        """Settings for logs and reports (JSON-serializable)."""
        return {"law": self.name, "step": float(getattr(self, "step", 1.0))}
