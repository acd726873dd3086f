"""Acceptance as test labs judge a drive: several measures, per channel, each with its tolerance.

A rule is a comma-separated list of criteria, e.g. ``"rms_pct<=5,peak_pct<=10,psd_db<=1.5,
damage=0.9:1.1,trac>=0.98"``; every output channel must meet every criterion. Measures (the log's
per-channel columns, :class:`~dfid_fmi.iterate.log.IterationLog`):

========== ===================================================== ==================
name       measure                                               forms
========== ===================================================== ==================
rms_pct    RMS error, % of the target's dynamic RMS              ``<=x``
peak_pct   peak error, % of the target's dynamic peak            ``<=x``
psd_db     worst third-octave PSD error, |dB|                    ``<=x``
damage     pseudo-damage ratio response / target                 ``=a:b``
trac       time response assurance criterion (1 = same shape)    ``>=x``
nee_dyn_db NEE with the target mean removed, per channel [dB]    ``<=x``
srs_db     worst shock-response-spectrum error, |dB| (needs      ``<=x``
           ``srs_damping`` / ``--srs``)
========== ===================================================== ==================
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import DfidConfigError

__all__ = ["AcceptRule", "MEASURES"]

#: criterion name -> (log column prefix, allowed forms, description)
MEASURES = {"rms_pct": ("rms_error_pct", ("<=",), "RMS error [%]"),
            "peak_pct": ("peak_error_pct", ("<=",), "peak error [%]"),
            "psd_db": ("psd_error_db", ("<=",), "|PSD error| [dB]"),
            "damage": ("damage_ratio", ("=",), "damage ratio"),
            "trac": ("trac", (">=",), "TRAC"),
            "nee_dyn_db": ("nee_dyn_db", ("<=",), "NEE, mean removed [dB]"),
            "srs_db": ("srs_error_db", ("<=",), "|SRS error| [dB]")}

_CRITERION = re.compile(r"^\s*([a-z_]+)\s*(<=|>=|=)\s*([^,]+?)\s*$")


@dataclass(frozen=True)
class AcceptRule:
    """A parsed acceptance rule (see the module docstring).

    Parameters
    ----------
    text : str
        The rule, e.g. ``"rms_pct<=5,psd_db<=1.5,damage=0.9:1.1"``.
    """

    text: str

    def __post_init__(self):
        criteria = []
        for part in str(self.text).split(","):
            if not part.strip():
                continue
            m = _CRITERION.match(part)
            if not m:
                raise DfidConfigError(f"accept: cannot read {part.strip()!r}; write NAME<=X, NAME>=X or NAME=A:B "
                                      f"with NAME one of {sorted(MEASURES)}", field="accept")
            name, op, value = m.groups()
            if name not in MEASURES:
                raise DfidConfigError(f"accept: unknown measure {name!r}; measures: {sorted(MEASURES)}", field="accept")
            if op not in MEASURES[name][1]:
                raise DfidConfigError(f"accept: {name} takes {' or '.join(MEASURES[name][1])}, got {op!r}",
                                      field="accept")
            try:
                bounds = tuple(float(v) for v in value.split(":")) if op == "=" else (float(value),)
            except ValueError:
                bounds = ()
            if (op == "=" and (len(bounds) != 2 or not bounds[0] <= bounds[1])) or (op != "=" and len(bounds) != 1) \
                    or not all(np.isfinite(bounds)):
                raise DfidConfigError(f"accept: {name}{op}{value}: give {'A:B with A <= B' if op == '=' else 'a number'}",
                                      field="accept")
            criteria.append((name, op, bounds))
        if not criteria:
            raise DfidConfigError("accept: the rule is empty", field="accept")
        object.__setattr__(self, "criteria", tuple(criteria))

    def columns(self, name: str, outputs) -> list:
        prefix = MEASURES[name][0]
        if prefix == "nee_dyn_db" and len(outputs) == 1:
            return ["nee_dyn_db"]
        return [f"{prefix}[{o}]" for o in outputs]

    def evaluate(self, row: dict, outputs) -> list:
        """Every (criterion text, channel, value, passed) for one log row."""
        out = []
        for name, op, bounds in self.criteria:
            text = f"{name}{op}{':'.join(f'{b:g}' for b in bounds)}"
            for channel, col in zip(outputs, self.columns(name, outputs)):
                value = row.get(col, float("nan"))
                if name in ("psd_db", "srs_db"):
                    value = abs(value)
                ok = bool(np.isfinite(value)) and (value <= bounds[0] if op == "<=" else value >= bounds[0]
                                                    if op == ">=" else bounds[0] <= value <= bounds[1])
                out.append((text, channel, float(value), ok))
        return out

    def passed(self, row: dict, outputs) -> bool:
        """Every channel meets every criterion."""
        return all(ok for *_, ok in self.evaluate(row, outputs))

    def binding(self, row: dict, outputs) -> str:
        """The criteria a row fails, e.g. ``"psd_db<=1.5 on y (2.31)"``, or "" when it passes."""
        return "; ".join(f"{text} on {channel} ({value:.3g})" for text, channel, value, ok in
                         self.evaluate(row, outputs) if not ok)

    def summary(self, row: dict, outputs) -> dict:
        """{criterion: {channel: {"value": v, "accepted": bool}}} for a summary."""
        out: dict = {}
        for text, channel, value, ok in self.evaluate(row, outputs):
            out.setdefault(text, {})[channel] = {"value": value, "accepted": ok}
        return out
