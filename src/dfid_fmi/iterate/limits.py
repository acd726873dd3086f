"""Actuator authority: amplitude, rate (slew) and RMS limits on the drive, applied by projection."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["DriveLimits", "ResponseLimits"]


@numba.njit(cache=True)
def _rate_limit(u, max_step):
    out = np.empty_like(u)
    for j in range(u.shape[1]):
        prev = 0.0                      # the actuator starts at rest (zero drive)
        lim = max_step[j]
        for k in range(u.shape[0]):
            v = u[k, j]
            if v > prev + lim:
                v = prev + lim
            elif v < prev - lim:
                v = prev - lim
            out[k, j] = v
            prev = v
    return out


def _per_channel(value, names, what):
    if value is None:
        return None
    if isinstance(value, dict):
        unknown = set(value) - set(names)
        if unknown:
            raise ValueError(f"{what} limit for unknown input(s) {sorted(unknown)}; inputs are {list(names)}")
        arr = np.array([float(value.get(n, np.inf)) for n in names])
    else:
        arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (len(names),)).copy()
    if np.any(~(arr > 0)):
        raise ValueError(f"{what} limits must be positive, got {value}")
    return arr


@dataclass
class DriveLimits:
    """Per-channel limits of the drive.

    Parameters
    ----------
    amplitude : float, sequence or {input: value}, optional
        Largest |u| (input units).
    rate : float, sequence or {input: value}, optional
        Largest |du/dt| (input units per second); the rig starts from a zero drive.
    rms : float, sequence or {input: value}, optional
        Largest RMS (input units).
    bounds : {input: (low, high)}, optional
        An asymmetric range of u (input units), as an FMU declares ``min``/``max`` (see
        :meth:`with_declared`); either side may be infinite.

    ``project(drive, inputs, step_size)`` returns the nearest drive (clip, then a forward rate
    limiter, then an RMS scale-down, then a final clip) that satisfies every limit; the loop plays
    only projected drives.
    """

    amplitude: object = None
    rate: object = None
    rms: object = None
    bounds: object = None

    def active(self) -> bool:
        return any(v is not None for v in (self.amplitude, self.rate, self.rms, self.bounds))

    @classmethod
    def with_declared(cls, limits: "DriveLimits | None", rig) -> "DriveLimits | None":
        """``limits`` plus the input ranges the rig declares (:attr:`~dfid_fmi.rig.base.Rig.input_range`).

        A declared range becomes the input's ``bounds`` unless ``limits`` already bound that input
        (a given ``amplitude`` or ``bounds`` overrides the declaration). None when nothing limits the drive.
        """
        declared = dict(getattr(rig, "input_range", None) or {})
        given_amp = limits.amplitude if limits is not None else None
        given_bounds = dict(limits.bounds or {}) if limits is not None else {}
        amp_named = set(given_amp) if isinstance(given_amp, dict) else (set(rig.inputs) if given_amp is not None
                                                                         else set())
        extra = {n: r for n, r in declared.items() if n not in amp_named and n not in given_bounds}
        if not extra:
            return limits if limits is None or limits.active() else None
        base = limits or cls()
        return cls(amplitude=base.amplitude, rate=base.rate, rms=base.rms, bounds={**extra, **given_bounds})

    def _bounds(self, inputs):
        if self.bounds is None:
            return None
        unknown = set(self.bounds) - set(inputs)
        if unknown:
            raise ValueError(f"bounds for unknown input(s) {sorted(unknown)}; inputs are {list(inputs)}")
        lo = np.array([float(self.bounds.get(n, (-np.inf, np.inf))[0]) for n in inputs])
        hi = np.array([float(self.bounds.get(n, (-np.inf, np.inf))[1]) for n in inputs])
        if np.any(np.isnan(lo) | np.isnan(hi) | (lo >= hi)):
            raise ValueError(f"bounds must be (low, high) with low < high, got {self.bounds}")
        return lo, hi

    def peak_ratio(self, drive: np.ndarray, inputs) -> np.ndarray:
        """Per input, the drive's largest excursion over its limit (amplitude or the bound on its side): <= 1 inside."""
        u = np.asarray(drive, dtype=np.float64).reshape(np.shape(drive)[0], -1)
        ratio = np.zeros(u.shape[1])
        amp = _per_channel(self.amplitude, inputs, "amplitude")
        if amp is not None:
            ratio = np.maximum(ratio, np.max(np.abs(u), axis=0) / amp)
        b = self._bounds(inputs)
        if b is not None:
            lo, hi = b
            with np.errstate(divide="ignore", invalid="ignore"):
                up = np.where(np.isfinite(hi) & (hi > 0), np.max(u, axis=0) / hi, 0.0)
                down = np.where(np.isfinite(lo) & (lo < 0), np.min(u, axis=0) / lo, 0.0)
            ratio = np.maximum(ratio, np.maximum(up, down))
        return ratio

    def project(self, drive: np.ndarray, inputs, step_size: float) -> np.ndarray:
        u = np.array(drive, dtype=np.float64, copy=True)
        amp = _per_channel(self.amplitude, inputs, "amplitude")
        rate = _per_channel(self.rate, inputs, "rate")
        rms = _per_channel(self.rms, inputs, "rms")
        bounds = self._bounds(inputs)
        if amp is not None:
            np.clip(u, -amp, amp, out=u)
        if bounds is not None:
            np.clip(u, bounds[0], bounds[1], out=u)
        if rate is not None:
            u = _rate_limit(np.ascontiguousarray(u), rate * step_size)
        if rms is not None:
            level = np.sqrt(np.mean(u * u, axis=0))
            factor = np.where(level > rms, rms / np.where(level > 0, level, 1.0), 1.0)
            u *= factor
        if amp is not None:
            np.clip(u, -amp, amp, out=u)
        if bounds is not None:
            np.clip(u, bounds[0], bounds[1], out=u)
        return u

    def describe(self) -> dict:
        conv = (lambda v: v if v is None or isinstance(v, dict) else np.atleast_1d(v).tolist())  # noqa: E731
        out = {"amplitude": conv(self.amplitude), "rate": conv(self.rate), "rms": conv(self.rms)}
        if self.bounds is not None:
            out["bounds"] = {n: [float(lo), float(hi)] for n, (lo, hi) in self.bounds.items()}
        return out


@dataclass(frozen=True)
class ResponseLimits:
    """Abort limits on the response, per output channel, as a test controller applies them.

    Parameters
    ----------
    bounds : dict
        ``{output: (low, high)}`` in the output's units; ``{output: m}`` means ``(-m, m)``.

    A test whose response leaves ``[low, high]`` on any channel ends the run (the test is logged);
    before each test the model's prediction of the next response is checked the same way, and a
    drive predicted to leave the limits is not played.
    """

    bounds: dict

    def __post_init__(self):
        from ..errors import DfidConfigError

        if self.bounds is not None and not isinstance(self.bounds, dict):
            raise DfidConfigError(f"abort limits must be a table {{output = limit or [low, high]}}, got "
                                  f"{self.bounds!r}", field="abort_response")
        clean = {}
        for name, value in dict(self.bounds or {}).items():
            try:
                lo, hi = (-abs(float(value)), abs(float(value))) if np.ndim(value) == 0 else (float(v) for v in value)
            except (TypeError, ValueError):
                lo = hi = float("nan")
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise DfidConfigError(f"abort limit for {name!r} must be a positive number or LOW:HIGH with "
                                      f"LOW < HIGH, got {value!r}", field="abort_response")
            clean[str(name)] = (lo, hi)
        object.__setattr__(self, "bounds", clean)

    def check_names(self, outputs) -> None:
        """Every limit names an output channel (else DfidConfigError naming it)."""
        from ..errors import DfidConfigError

        unknown = sorted(set(self.bounds) - set(outputs))
        if unknown:
            raise DfidConfigError(f"abort limit for unknown output(s) {unknown}; the outputs are {list(outputs)}",
                                  field="abort_response")

    def violation(self, response, outputs, time) -> str | None:
        """``"y reached 0.131 at t = 3.2 s (limits -0.12 .. 0.12)"`` for the first violation, or None."""
        for j, name in enumerate(outputs):
            if name not in self.bounds:
                continue
            lo, hi = self.bounds[name]
            col = response[:, j]
            bad = (col < lo) | (col > hi) | ~np.isfinite(col)
            if bad.any():
                k = int(np.argmax(bad))
                return f"{name} reached {col[k]:.6g} at t = {time[k]:.4g} s (limits {lo:g} .. {hi:g})"
        return None
