"""Reading and writing time histories (CSV with a ``time`` column first)."""

from __future__ import annotations

import os
import sys
import time as _time
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import TimeSeriesError
from .rpc import RPC_SUFFIXES, read_rpc, write_rpc

#: drive file formats a run writes: CSV always, plus RPC III ``drive.drv`` as 32-bit float or 16-bit integer
DRIVE_FORMATS = ("csv", "drv", "drv-int16")

#: a CSV is read this many rows at a time (each chunk converted to numbers before the next is read)
CSV_CHUNK_ROWS = 100_000
#: seconds between two progress lines while a CSV is read (a file read in less prints none)
PROGRESS_INTERVAL_S = 1.0
#: a CSV at least this large [bytes] is announced when its reading starts
ANNOUNCE_BYTES = 20_000_000

__all__ = ["DRIVE_FORMATS", "TimeSeriesError", "warn_time_origin", "read_timeseries_csv", "write_timeseries_csv", "read_timeseries", "write_timeseries",
           "read_response", "read_channel_names"]


def _read_csv_chunked(path: Path, progress: bool, interval_s: float | None):
    """The CSV as one DataFrame, read :data:`CSV_CHUNK_ROWS` rows at a time; with ``progress``, a line on
    stderr when a large file's reading starts and every ``interval_s`` while it goes on (rows, MB read)."""
    import pandas as pd

    interval_s = PROGRESS_INTERVAL_S if interval_s is None else interval_s
    size = path.stat().st_size
    if progress and size >= ANNOUNCE_BYTES:
        print(f"reading {path} ({size / 1e6:.0f} MB) ...", file=sys.stderr, flush=True)
    t0 = last = _time.monotonic()
    chunks, rows = [], 0
    with open(path, "rb") as f:
        for chunk in pd.read_csv(f, chunksize=CSV_CHUNK_ROWS):
            chunks.append(chunk)
            rows += len(chunk)
            now = _time.monotonic()
            if progress and now - last >= interval_s:
                last = now
                print(f"reading {path}: {rows:,} rows, {f.tell() / 1e6:.0f} of {size / 1e6:.0f} MB "
                      f"({now - t0:.1f} s)", file=sys.stderr, flush=True)
    if len(chunks) == 1:
        return chunks[0]
    return pd.concat(chunks, ignore_index=True)


def read_timeseries_csv(path: str | os.PathLike, channels: Sequence[str] | None = None,
                        step_size: float | None = None, rtol: float = 1e-6, *, progress: bool = True,
                        progress_interval_s: float | None = None):
    """Read a CSV time history: a ``time`` column [s] first, one column per channel.

    Parameters
    ----------
    path : path
    channels : sequence of str, optional
        Columns to return, in this order (default: every column after ``time``).
    step_size : float, optional
        Required time step [s]; a file with another step is an error naming both.
    rtol : float
        Tolerance on the uniformity of the time step (relative to the step).
    progress : bool
        Say on stderr when a large file is being read: a line when a file of :data:`ANNOUNCE_BYTES` or
        more starts, then one every ``progress_interval_s`` (default :data:`PROGRESS_INTERVAL_S`) with the
        rows and megabytes read; a file read faster prints nothing.

    Returns
    -------
    time : ndarray, shape (K,)
    data : ndarray, shape (K, C)
    names : tuple of str

    Raises
    ------
    TimeSeriesError
        Missing/empty file, no ``time`` column, missing channel (the message lists the columns),
        non-numeric, NaN/inf, non-uniform or mismatched time step.
    """
    path = Path(path)
    if not path.is_file():
        raise TimeSeriesError(f"time-history file not found: {path}"
                              + (" (it is a folder)" if path.is_dir() else ""))
    layout = _layout_problem(path)
    if layout:
        raise TimeSeriesError(f"{path}: {layout}")
    df = _read_frame(path, progress, progress_interval_s)
    cols = [str(c).strip() for c in df.columns]
    df.columns = cols
    if not cols or cols[0].lower() != "time":
        raise TimeSeriesError(f"{path}: the first column must be 'time' (seconds); found columns {cols}")
    if len(df) < 2:
        raise TimeSeriesError(f"{path} has {len(df)} data row(s); a time history needs at least 2")
    names = tuple(cols[1:]) if channels is None else tuple(channels)
    missing = [n for n in names if n not in cols[1:]]
    if missing:
        raise TimeSeriesError(f"{path} has no column(s) {missing}; its columns are {cols[1:]}")
    if not names:
        raise TimeSeriesError(f"{path} has no data column after 'time'")
    t, data = _numeric_columns(path, df, cols[0], names)
    _check_time_step(path, t, step_size, rtol)
    return t, data, names


def _read_frame(path: Path, progress: bool, progress_interval_s):
    """The CSV file as a DataFrame; an empty, non-UTF-8 or unparsable file is a :class:`TimeSeriesError`."""
    import pandas as pd

    try:
        return _read_csv_chunked(path, progress, progress_interval_s)
    except pd.errors.EmptyDataError:
        raise TimeSeriesError(f"{path} is empty") from None
    except UnicodeDecodeError as exc:
        raise TimeSeriesError(f"{path} is not UTF-8 text (byte {exc.object[exc.start:exc.start + 1].hex()} at "
                              f"offset {exc.start}): save it as a UTF-8 CSV file") from None
    except pd.errors.ParserError as exc:
        raise TimeSeriesError(f"{path} is not a readable CSV file: {' '.join(str(exc).split())}") from None


def _numeric_columns(path: Path, df, time_col: str, names):
    """``(time, data)`` as float64 arrays; a non-numeric or non-finite value is a :class:`TimeSeriesError`."""
    import pandas as pd

    try:
        t = pd.to_numeric(df[time_col], errors="raise").to_numpy(dtype=np.float64)
        data = np.column_stack([pd.to_numeric(df[n], errors="raise").to_numpy(dtype=np.float64) for n in names])
    except (ValueError, TypeError) as exc:
        raise TimeSeriesError(f"{path} holds non-numeric values: {exc}") from None
    for j, name in enumerate(("time",) + names):
        col = t if j == 0 else data[:, j - 1]
        bad = ~np.isfinite(col)
        if bad.any():
            row = int(np.argmax(bad))
            raise TimeSeriesError(f"{path}: column {name!r} has {int(bad.sum())} NaN/inf value(s), the first at "
                                  f"data row {row} (time {format(t[row], '.6g') if j else 'n/a'})")
    return t, data


def _check_time_step(path: Path, t, step_size, rtol: float) -> None:
    """A uniform, increasing time step (within ``rtol``), ``step_size`` when given, or a :class:`TimeSeriesError`."""
    dt = np.diff(t)
    h = float(np.median(dt))
    if not h > 0:
        raise TimeSeriesError(f"{path}: time must increase")
    off = np.abs(dt - h) > rtol * h + 1e-12
    if off.any():
        row = int(np.argmax(off))
        raise TimeSeriesError(f"{path}: the time step is not uniform: {dt[row]:g} s between rows {row} and "
                              f"{row + 1} (t = {t[row]:g} s), median step {h:g} s")
    if step_size is not None and abs(h - step_size) > rtol * step_size:
        raise TimeSeriesError(f"{path} has a time step of {h:g} s but the rig's step is {step_size:g} s")


#: what dfid reads: fields separated by ",", "." as the decimal point
_CSV_DIALECT = "dfid reads CSV with ',' between fields and '.' as the decimal point"


def _layout_problem(path: Path) -> str | None:
    """Why the file is not the CSV layout dfid reads, from its first two lines (None when it looks right).

    A spreadsheet in a locale with a decimal comma saves ``time;y`` / ``0,001;-0,05``: read as
    comma-separated, such rows would split into more fields than the header names, and pandas would
    silently take the extra ones as an index. Said here in one line instead.
    """
    try:
        with open(path, "rb") as f:
            lines = [f.readline(65536).decode("utf-8", "replace").strip("\r\n\ufeff") for _ in range(2)]
    except OSError:
        return None
    header, first = lines
    if any(not (c.isprintable() or c == "\t") for c in header + first):
        return "holds binary data or control characters, not a CSV text file"
    if "," not in header:
        for sep, name in ((";", "semicolons"), ("\t", "tabs")):
            if sep in header:
                decimal = " and ',' decimals" if "," in first else ""
                return (f"the header {header[:60]!r} is separated by {name}{decimal}; {_CSV_DIALECT} "
                        "(save it as CSV with ',' separators, or convert it)")
        return None
    if first and first.count(",") > header.count(","):
        return (f"the first data row has {first.count(',') + 1} fields but the header {header[:60]!r} names "
                f"{header.count(',') + 1}: a ',' decimal point? {_CSV_DIALECT}")
    return None


def warn_time_origin(path, t) -> None:
    """Say (:class:`~dfid_fmi.errors.TargetTimeWarning`) when a target's time does not start at 0.

    A run and an external iteration play row 0 of the target at t = 0 and write every file from
    t = 0, so the offset is dropped; the warning makes that visible instead of silent.
    """
    import warnings

    from .errors import TargetTimeWarning

    t0 = float(t[0]) if len(t) else 0.0
    step = float(t[1] - t[0]) if len(t) > 1 else 1.0
    if abs(t0) > 1e-6 * abs(step):
        warnings.warn(f"{path}: the time column starts at {t0:g} s, not 0: the run plays its first row at t = 0 "
                      "and writes every file from t = 0", TargetTimeWarning, stacklevel=2)


def write_timeseries_csv(path: str | os.PathLike, time, data, names: Sequence[str]) -> Path:
    """Write a CSV time history (``time`` first), atomically (temp file + rename)."""
    import pandas as pd

    path = Path(path)
    data = np.asarray(data, dtype=np.float64)
    data = data[:, None] if data.ndim == 1 else data
    if data.shape[1] != len(names):
        raise ValueError(f"{len(names)} names for {data.shape[1]} columns")
    df = pd.DataFrame(data, columns=list(names))
    df.insert(0, "time", np.asarray(time, dtype=np.float64))
    from .files import atomic_write

    return atomic_write(path, lambda tmp: df.to_csv(tmp, index=False, float_format="%.17g"))


def read_timeseries(path, channels=None, step_size=None):
    """CSV or RPC III (.rsp/.drv/.tim/.rpc), by suffix: returns ``(time, data, names)``."""

    if Path(path).suffix.lower() in RPC_SUFFIXES:
        t, d, names, _ = read_rpc(path, channels=channels, step_size=step_size)
        return t, d, names
    return read_timeseries_csv(path, channels=channels, step_size=step_size)


def read_channel_names(path) -> tuple:
    """The channel names of a time-history file: a CSV's header alone (a large file is not read twice just
    for its names); any problem with the file is reported as :func:`read_timeseries` reports it."""
    import pandas as pd

    if Path(path).suffix.lower() not in RPC_SUFFIXES and Path(path).is_file():
        try:
            cols = [str(c).strip() for c in pd.read_csv(path, nrows=2).columns]
        except (ValueError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError):
            cols = []
        if len(cols) > 1 and cols[0].lower() == "time":
            return tuple(cols[1:])
    return read_timeseries(path)[2]


def write_timeseries(path, time, data, names, units=None, datatype: str = "float"):
    """CSV or RPC III by suffix (``datatype`` "float" or "int16" applies to RPC III)."""

    if Path(path).suffix.lower() in RPC_SUFFIXES:
        return write_rpc(path, time, data, names, units, datatype=datatype)
    return write_timeseries_csv(path, time, data, names)


def read_response(path, outputs: Sequence[str], step_size: float, n_rows: int) -> np.ndarray:
    """A measured response file (CSV or RPC III .rsp), validated against the test it answers.

    Parameters
    ----------
    path : path
    outputs : sequence of str
        The channels expected (in this order).
    step_size : float
        The time step [s] the file must have.
    n_rows : int
        The drive's length: the response must have as many rows.

    Raises
    ------
    TimeSeriesError
        Missing channel, other step, other length or NaN/inf, naming the file.
    """
    if not Path(path).is_file():
        raise TimeSeriesError(f"response file not found: {path}")
    _, data, _ = read_timeseries(path, channels=list(outputs), step_size=step_size)
    if data.shape[0] != n_rows:
        raise TimeSeriesError(f"{path} has {data.shape[0]} rows but the drive it answers has {n_rows}")
    bad = ~np.isfinite(data)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise TimeSeriesError(f"{path}: channel {list(outputs)[j]!r} holds NaN/inf (row {k})")
    return np.ascontiguousarray(data, dtype=np.float64)
