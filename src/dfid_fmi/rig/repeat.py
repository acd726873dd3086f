"""Repeatability of an FMU rig: checked when it is opened, not assumed.

DFID iterates on the difference between the responses of successive drives, so a rig must give
the same response to the same drive bit for bit. :class:`~dfid_fmi.rig.fmu.FmuRig` brings the FMU
back to its initial state before every play in one of three ways, its ``reset_mode``:

``"state"``
    restore the FMU state saved after initialization (``SetFMUstate``); the default for FMUs that
    declare ``canGetAndSetFMUstate``.
``"reset"``
    ``fmi2Reset`` / ``fmi3Reset``, then set-up and initialization again; the default for FMUs
    that cannot save their state.
``"reinstantiate"``
    free the instance and create a new one (a new load of the shared library, set-up, start
    values, initialization) from the same unpacked folder; slower, for FMUs whose reset or state
    restore does not bring everything back (some exporters' ``fmi2Reset`` keeps the states).

Declarations are not evidence: an FMU may declare it can save its state and restore only part of
it, and a reset may keep the model's states. So when the rig is opened it plays a short probe
drive (:func:`probe_drive`: :data:`PROBE_SAMPLES` rows near the inputs' initial values, inside
their declared ranges) from the freshly initialized instance, brings the FMU back with its
default mode and plays the probe again. When the two responses differ in any bit, the next mode
in the order above is tried; the first that repeats the first play is kept, and the rig says so
on stderr (one line naming the FMU and the first differing sample). When even a new instance
differs, the FMU is refused with :class:`~dfid_fmi.errors.NotRepeatableError`.

The probe can only find what it excites: a state the probe drive does not move (a dead band
wider than the probe, a branch of the model it does not reach) is not checked.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RESET_MODES", "PROBE_SAMPLES", "probe_drive", "first_difference", "difference_text"]

#: the ways FmuRig brings an FMU back to its initial state, in the order they are tried
RESET_MODES = ("state", "reset", "reinstantiate")

#: rows of the probe drive
PROBE_SAMPLES = 256

#: probe amplitude: this fraction of the input's scale, at most this fraction of its declared range
_SCALE_FRACTION = 0.1
_RANGE_FRACTION = 0.25


def probe_drive(centers, ranges, scales, n_rows: int = PROBE_SAMPLES) -> np.ndarray:
    """The probe drive, ``(n_rows, n_inputs)``: a deterministic signal per input around ``centers``.

    Each column mixes a sine and a square wave of periods that differ between columns (so the
    inputs are not proportional to each other, and the square wave's steps reach event-like
    behaviour), of amplitude a tenth of the input's scale (``max(|center|, scale)``) but at most a
    quarter of its declared range (when it has both bounds), clipped into the declared range.

    Parameters
    ----------
    centers : sequence of float
        The inputs' values after initialization (non-finite ones count as 0).
    ranges : sequence of (float, float)
        Declared ``(min, max)`` of each input (``-inf`` / ``inf`` where none).
    scales : sequence of float
        A positive scale of each input (its nominal value).
    """
    centers = np.nan_to_num(np.asarray(centers, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    k = np.arange(n_rows, dtype=np.float64)
    drive = np.empty((n_rows, centers.size))
    for i, (center, (lo, hi), scale) in enumerate(zip(centers, ranges, scales)):
        wave = 0.6 * np.sin(2.0 * np.pi * (i + 1.37) * k / 64.0)
        square = np.where((np.arange(n_rows) // (48 + 11 * i)) % 2 == 0, 0.4, -0.4)
        amplitude = _SCALE_FRACTION * max(abs(center), abs(scale))
        if np.isfinite(lo) and np.isfinite(hi):
            center = min(max(center, lo), hi)
            amplitude = min(amplitude, _RANGE_FRACTION * (hi - lo))
        drive[:, i] = np.clip(center + amplitude * (wave + square), lo, hi)
    return drive


def first_difference(a: np.ndarray, b: np.ndarray) -> tuple[int, int] | None:
    """``(row, column)`` of the first element where ``a`` and ``b`` differ in any bit, or None."""
    same = a.view(np.uint64) == b.view(np.uint64)
    if same.all():
        return None
    row = int(np.flatnonzero(~same.all(axis=1))[0])
    return row, int(np.flatnonzero(~same[row])[0])


def difference_text(first: np.ndarray, again: np.ndarray, where: tuple[int, int], outputs, t0: float,
                    h: float) -> str:
    """``"sample k, t = … s, channel 'y': a vs b"`` for the first difference ``where``."""
    k, j = where
    return (f"sample {k}, t = {t0 + k * h:g} s, channel {outputs[j]!r}: "
            f"{float(first[k, j])!r} vs {float(again[k, j])!r}")
