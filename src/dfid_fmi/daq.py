"""Reading data-logger recordings (stand-in: CSV only, with the interface of the real reader).

A recording is a list of :class:`Channel`: samples at one uniform rate each, with unit and group
as the file has them. This module is a minimal stand-in so that :mod:`dfid_fmi.prepare` can be
built and tested before the readers for MDF, TDMS, MAT and UFF land; it reads CSV files with a
``time`` column first (every channel at the rate of that column).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import TimeSeriesError

__all__ = ["Channel", "read_recording", "recording_frame"]


@dataclass(frozen=True)
class Channel:
    """One recorded channel: uniform samples from ``t0`` at ``rate_hz``."""

    name: str
    samples: np.ndarray
    rate_hz: float
    unit: str
    group: str
    t0: float = 0.0


def read_recording(path: str | os.PathLike, channels=None) -> list[Channel]:
    """The channels of a recording (format from the suffix; this stand-in reads CSV only).

    Raises
    ------
    TimeSeriesError
        Unknown suffix, or what :func:`dfid_fmi.io.read_timeseries_csv` refuses (missing file or
        channel, non-uniform time ...).
    """
    from .io import read_timeseries_csv

    path = Path(path)
    if path.suffix.lower() != ".csv":
        raise TimeSeriesError(f"{path}: cannot read {path.suffix or 'suffix-less'} recordings (this build reads CSV)")
    t, data, names = read_timeseries_csv(path, channels=channels)
    rate = 1.0 / float(np.median(np.diff(t)))
    return [Channel(name=n, samples=np.ascontiguousarray(data[:, j]), rate_hz=rate, unit="", group=path.stem,
                    t0=float(t[0])) for j, n in enumerate(names)]


def recording_frame(chans):
    """The channels as one DataFrame indexed by ``time`` [s]; channels at several rates are an error."""
    import pandas as pd

    chans = list(chans)
    if not chans:
        raise TimeSeriesError("the recording has no channel")
    rates = sorted({c.rate_hz for c in chans})
    if rates[-1] - rates[0] > 1e-9 * rates[-1]:
        found = ", ".join(f"{c.name} {c.rate_hz:g} Hz" for c in chans)
        raise TimeSeriesError(f"the channels have different sample rates ({found}): resample them to one step")
    n = min(c.samples.size for c in chans)
    t = chans[0].t0 + np.arange(n) / rates[0]
    return pd.DataFrame({c.name: c.samples[:n] for c in chans}, index=pd.Index(t, name="time"))
