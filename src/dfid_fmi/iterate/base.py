"""The update-law interface: one module per law, a shared base class (after padasip)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..identify.model import LinearModel

__all__ = ["UpdateLaw"]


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

    def __init__(self):
        self.scale = 1.0
        self.model: LinearModel | None = None
        #: time-slice weight (K, 1) in [0, 1] or None; set by the loop before :meth:`setup`.
        #: Laws may use it inside their own computation (the loop masks their correction anyway).
        self.mask: np.ndarray | None = None

    def reset_memory(self) -> None:  # noqa: B027 - optional hook
        """Forget state carried between iterations (called after a rollback)."""

    def setup(self, model: LinearModel, target: np.ndarray) -> None:
        """Bind the law to a model and a target (K, P); precompute what it needs."""
        if model is None:
            raise ValueError(f"the {self.name} law needs a LinearModel")
        target = np.asarray(target, dtype=np.float64)
        if target.ndim != 2 or target.shape[1] != model.taps.shape[1]:
            raise ValueError(f"target of shape {target.shape} does not fit a model with outputs {model.outputs}")
        self.model = model
        self.n_samples = target.shape[0]
        self._setup(model, target)

    def _setup(self, model: LinearModel, target: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Precomputation hook."""

    @abstractmethod
    def correction(self, drive: np.ndarray, error: np.ndarray) -> np.ndarray:
        """Proposed drive change (K, M) at scale 1 for the error ``e = d − y`` (K, P)."""

    @property
    def effective_step(self) -> float:
        """The step actually applied (nominal step × scale), for the log."""
        return float(getattr(self, "step", 1.0)) * self.scale

    def describe(self) -> dict:
        """Settings for logs and reports."""
        return {"law": self.name, "step": float(getattr(self, "step", 1.0))}
