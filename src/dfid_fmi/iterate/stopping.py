"""When a DFID run stops, and when it steps back: small validated option objects."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import DfidConfigError
from .acceptance import AcceptRule

__all__ = ["StopRule", "Rollback", "THRESHOLD_ON", "STOP_RULES"]

#: which NEE the threshold applies to: the paper's (target as given) or the dynamic one (target mean removed)
THRESHOLD_ON = {"nee": "nee_db", "nee_dyn": "nee_dyn_db"}
#: "total": the weighted total NEE passes; "every": every (weighted) output channel passes
STOP_RULES = ("total", "every")


def _number(value, field: str, *, integer: bool = False, minus_inf: bool = False) -> float:
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if ok and minus_inf and value == -np.inf:
        return float(value)
    if not ok or not np.isfinite(value) or (integer and int(value) != value):
        raise DfidConfigError(f"{field} must be {'an integer' if integer else 'a finite number'}, got {value!r}",
                              field=field)
    return int(value) if integer else float(value)


@dataclass(frozen=True)
class StopRule:
    """When the loop stops.

    Parameters
    ----------
    threshold_db : float
        Stop when the NEE chosen by ``threshold_on`` is at or below it [dB] (``-inf``: never).
    threshold_on : {"nee_dyn", "nee"}
        ``"nee_dyn"`` (default): the NEE with the target's mean removed from ``d`` — a target
        with little motion around an offset (a ride height) must have its motion replayed, not
        only its offset; ``"nee"``: the paper's NEE ``eᵀe/dᵀd`` on the target as given (``dfid
        paper`` uses it).
    rule : {"total", "every"}
        The weighted total NEE must pass, or every output channel with a positive weight.
    max_iter : int
        Largest iteration index played (max_iter updates after iteration 0).
    damage_band : (float, float), optional
        Also stop (accept) when every channel's pseudo-damage ratio lies in this band.
    patience : int, optional
        Stop (event ``stalled``) when the best NEE has not improved by ``min_improvement_db`` in
        this many iterations.
    min_improvement_db : float
        See ``patience``.
    accept : str, optional
        An acceptance rule (:class:`~dfid_fmi.iterate.acceptance.AcceptRule`), e.g.
        ``"rms_pct<=5,peak_pct<=10,psd_db<=1.5,damage=0.9:1.1"``: every channel must meet every
        criterion.
    accept_mode : {"instead", "and"}
        ``"instead"`` (default): the rule replaces the NEE threshold; ``"and"``: both must pass.
    """

    threshold_db: float = -40.0
    threshold_on: str = "nee_dyn"
    rule: str = "total"
    max_iter: int = 50
    damage_band: tuple | None = None
    patience: int | None = None
    min_improvement_db: float = 0.1
    accept: str | None = None
    accept_mode: str = "instead"

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "threshold_db", _number(self.threshold_db, "threshold_db", minus_inf=True))
        if self.threshold_db >= 0:
            # NEE 0 dB is an error as large as the target itself: the rig at rest comes near it, so a run would
            # "converge" on its first test without iterating
            raise DfidConfigError(f"threshold_db must be below 0 dB (e.g. -40), got {self.threshold_db:g}: 0 dB is an "
                                  "error as large as the target, which the first test (a drive at rest) already meets",
                                  field="threshold_db")
        if not isinstance(self.threshold_on, str) or self.threshold_on not in THRESHOLD_ON:
            raise DfidConfigError(f"threshold_on must be one of {sorted(THRESHOLD_ON)}, got {self.threshold_on!r}",
                                  field="threshold_on")
        if not isinstance(self.rule, str) or self.rule not in STOP_RULES:
            raise DfidConfigError(f"stop_rule must be one of {list(STOP_RULES)}, got {self.rule!r}", field="stop_rule")
        if _number(self.max_iter, "max_iter", integer=True) < 0:
            raise DfidConfigError(f"max_iter must be >= 0, got {self.max_iter!r}", field="max_iter")
        set_(self, "max_iter", int(self.max_iter))
        if self.damage_band is not None:
            try:
                lo, hi = (float(v) for v in self.damage_band)
            except (TypeError, ValueError):
                lo = hi = float("nan")
            if not 0 < lo <= 1 <= hi:
                raise DfidConfigError(f"damage_band must be (a, b) with 0 < a <= 1 <= b, got {self.damage_band!r}",
                                      field="damage_band")
            set_(self, "damage_band", (lo, hi))
        if self.patience is not None and _number(self.patience, "patience", integer=True) < 1:
            raise DfidConfigError(f"patience must be >= 1, got {self.patience!r}", field="patience")
        if _number(self.min_improvement_db, "min_improvement_db") < 0:
            raise DfidConfigError(f"min_improvement_db must be >= 0, got {self.min_improvement_db!r}",
                                  field="min_improvement_db")
        if self.accept is not None:
            AcceptRule(self.accept)
        if self.accept_mode not in ("instead", "and"):
            raise DfidConfigError(f"accept_mode must be 'instead' or 'and', got {self.accept_mode!r}",
                                  field="accept_mode")

    @property
    def acceptance(self):
        """The :class:`~dfid_fmi.iterate.acceptance.AcceptRule`, or None."""
        return None if self.accept is None else AcceptRule(self.accept)

    @property
    def column(self) -> str:
        """The log column the threshold applies to (``nee_db`` or ``nee_dyn_db``)."""
        return THRESHOLD_ON[self.threshold_on]

    def with_default_patience(self, patience: int) -> StopRule:
        """This rule, with ``patience`` when none was set."""
        return self if self.patience is not None else replace(self, patience=patience)

    def passed(self, row: dict, outputs, weights) -> bool:
        """Whether a log row meets the rule (threshold, per-channel rule, damage band, acceptance rule)."""
        if self.accept is not None:
            accepted = AcceptRule(self.accept).passed(row, outputs)
            return accepted if self.accept_mode == "instead" else accepted and self._threshold_passed(row, outputs,
                                                                                                       weights)
        return self._threshold_passed(row, outputs, weights)

    def _threshold_passed(self, row, outputs, weights) -> bool:
        band = self.damage_band
        if band is not None and all(band[0] <= row[f"damage_ratio[{n}]"] <= band[1] for n in outputs):
            return True
        if self.rule == "every" and len(outputs) > 1:
            return all(row[f"{self.column}[{n}]"] <= self.threshold_db for n, w in zip(outputs, weights) if w > 0)
        return row[self.column] <= self.threshold_db

    def stalled(self, nee_history) -> bool:
        """Whether the best NEE [dB] of the last ``patience`` tests is not ``min_improvement_db`` better
        than the best before them (``nee_history``: one NEE per test played)."""
        n = self.patience
        if not n or len(nee_history) <= n:
            return False
        return min(nee_history[-n:]) > min(nee_history[:-n]) - self.min_improvement_db


@dataclass(frozen=True)
class Rollback:
    """When an iteration made things worse: go back to the best drive and halve the step.

    Parameters
    ----------
    margin_db : float
        Roll back when a test's NEE exceeds the best so far by more than this [dB].
    min_scale : float
        Give up (event ``stalled``) once the step has been halved below this fraction.
    """

    margin_db: float = 1.0
    min_scale: float = 1e-3

    def __post_init__(self):
        if _number(self.margin_db, "rollback_margin_db") < 0:
            raise DfidConfigError(f"rollback_margin_db must be >= 0, got {self.margin_db!r}", field="rollback_margin_db")
        if not 0 < _number(self.min_scale, "min_scale") < 1:
            raise DfidConfigError(f"min_scale must be in (0, 1), got {self.min_scale!r}", field="min_scale")

    def triggered(self, nee_db: float, best_db: float | None) -> bool:
        """Whether a test with NEE ``nee_db`` calls for a rollback, given the best so far."""
        return best_db is not None and nee_db > best_db + self.margin_db
