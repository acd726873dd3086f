"""MTS RPC III time-history files (.rsp responses, .drv drives, .tim): read, write, convert.

Reading and writing go through the `rpc3-file` package (BSD-2-Clause, with its own round-trip
tests), wrapped here so that the rest of dfid-fmi sees the same (time, data, names) triple as
for CSV files. RPC III stores one sample rate for all channels, a header of keyword = value
records (FORMAT, CHANNELS, DELTA_T, PTS_PER_GROUP, DATA_TYPE, DESC.CHAN_n, UNITS.CHAN_n,
SCALE.CHAN_n, ...), and the data as 16-bit integers × a per-channel full scale
(``SHORT_INTEGER``) or as 32-bit floats (``FLOATING_POINT``). For int16 the full scale of every
channel is chosen from its own peak, so no value is clipped; the quantization step is then
peak / 32752.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import TimeSeriesError



def _rpc3():
    """The rpc3 module, with its tqdm progress bars silenced (they would clutter the CLI)."""
    import rpc3
    import rpc3.rpc3 as impl

    impl.progressbar = False   # the module's own switch
    return rpc3

__all__ = ["read_rpc", "write_rpc", "RPC_SUFFIXES"]

RPC_SUFFIXES = (".rsp", ".drv", ".tim", ".rpc")


def read_rpc(path: str | os.PathLike, channels=None, step_size: float | None = None, rtol: float = 1e-6):
    """Read an RPC III file: returns ``(time (K,), data (K, C), names, units)``.

    Raises
    ------
    TimeSeriesError
        Missing or unreadable file, unknown channel (the message lists the file's channels), a
        time step other than ``step_size``.
    """
    rpc3 = _rpc3()
    path = Path(path)
    if not path.is_file():
        raise TimeSeriesError(f"RPC III file not found: {path}")
    try:
        chans, params = rpc3.read(str(path))
    except Exception as exc:  # noqa: BLE001 - the package raises several kinds
        raise TimeSeriesError(f"{path} is not a readable RPC III file: {' '.join(str(exc).split())}") from None   # one line
    if not chans:
        raise TimeSeriesError(f"{path} holds no channels")
    names = [c.name for c in chans]
    want = names if channels is None else list(channels)
    missing = [n for n in want if n not in names]
    if missing:
        raise TimeSeriesError(f"{path} has no channel(s) {missing}; its channels are {names}")
    sel = [chans[names.index(n)] for n in want]
    dt = float(sel[0].dt)
    if step_size is not None and abs(dt - step_size) > rtol * step_size:
        raise TimeSeriesError(f"{path} has a time step of {dt:g} s but the rig's step is {step_size:g} s")
    n = min(len(c.data) for c in sel)
    data = np.column_stack([np.asarray(c.data[:n], dtype=np.float64) for c in sel])
    if not np.all(np.isfinite(data)):
        raise TimeSeriesError(f"{path} holds NaN/inf values")
    t = float(sel[0].x0) + dt * np.arange(n)
    return t, data, tuple(want), tuple(c.unit for c in sel)


def write_rpc(path: str | os.PathLike, time, data, names, units=None, *, datatype: str = "float",
              time_type: str | None = None) -> Path:
    """Write an RPC III file atomically.

    Parameters
    ----------
    time : array (K,)
        Uniform instants [s] (the step becomes DELTA_T).
    data : array (K, C)
    names, units : sequence of str
    datatype : {"float", "int16"}
        ``FLOATING_POINT`` (32-bit) or ``SHORT_INTEGER`` with a per-channel full scale from its
        peak.
    time_type : str, optional
        The TIME_TYPE keyword (default from the suffix: DRIVE for .drv, RESPONSE otherwise).
    """
    rpc3 = _rpc3()
    path = Path(path)
    data = np.asarray(data, dtype=np.float64)
    data = data[:, None] if data.ndim == 1 else data
    time = np.asarray(time, dtype=np.float64)
    if data.shape[1] != len(names):
        raise ValueError(f"{len(names)} names for {data.shape[1]} columns")
    if datatype not in ("float", "int16"):
        raise ValueError(f"datatype must be 'float' or 'int16', got {datatype!r}")
    dt = float(np.median(np.diff(time))) if time.size > 1 else 1.0
    units = list(units) if units is not None else [""] * len(names)
    chans = [rpc3.Channel(str(n), str(u), dt=dt, data=data[:, j], x0=float(time[0]))
             for j, (n, u) in enumerate(zip(names, units))]
    tt = time_type or ("DRIVE" if path.suffix.lower() == ".drv" else "RESPONSE")
    from .files import atomic_write

    return atomic_write(path, lambda tmp: rpc3.write(str(tmp), chans, datatype=float if datatype == "float" else int,
                                                     overwrite=True, extra_params={"TIME_TYPE": tt}),
                        suffix=".tmp.rpc")   # rpc3 insists on an .rpc/.rsp suffix
