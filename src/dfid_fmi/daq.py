"""Reading the files data loggers write: ASAM MDF, NI TDMS, MATLAB .mat, UFF 58, RPC III, CSV.

It stays one module because every format's reader is a short adapter onto the same machinery (channel
entries, their qualification and collection, the uniform-sampling check) behind one public reader.

A field recording reaches the workbench in the data logger's own format, usually with several
channel groups, units and, per group or per channel, its own sample rate. This module reads each
format through the library that its community keeps (``asammdf``, ``npTDMS``, ``scipy.io`` /
``h5py``, ``pyuff``; RPC III and CSV through the readers of :mod:`dfid_fmi.io`) and hands back
the same thing for all of them: a list of :class:`Channel` (samples, uniform rate, unit, group,
start time) as the file has them. Nothing is resampled or renamed here; turning channels into a
target (one time base) is :func:`recording_frame`'s job, and anything beyond that (scaling,
filtering, resampling) is ``dfid target prepare``'s.

The libraries for MDF, TDMS, MATLAB v7.3 and UFF are optional (``pip install dfid-fmi[daq]``);
reading such a file without its library raises a one-line :class:`~dfid_fmi.errors.DfidConfigError`
naming the package.

It stays one module because every reader hands its library's channels to the same collection and
naming code (:class:`Channel`, the group-qualified names below), so a reader is a few dozen lines.

Channel names
-------------
A channel is named as the file names it. Where the same name occurs more than once in a file
(the same signal logged in two MDF channel groups, ``Channel 1`` in every TDMS group) every
occurrence inside a group is named ``"<group>/<name>"`` (one outside any group keeps its plain
name); where that is still not unique (two groups with the same name, or no group names) the
occurrences are numbered ``"<group>/<name>#1"``, ``#2``, ... in file order. A ``channels`` entry may always be given as ``"<group>/<name>"``, also for a name
that is unique.

Uniform sampling
----------------
A replayed target has one step, so every channel must be uniformly sampled: a channel with a
time vector is accepted when every sample lies within 1 % of a step of the uniform grid through
its first and last sample (so no sample would be misplaced by more than that if treated as
uniform); a dropped sample, a gap or event-driven logging (CAN signals in MDF) fails with an
error naming the channel and the first sample off the grid. The rate is ``(K - 1) / (t[-1] -
t[0])``. CSV files keep the stricter check of :func:`dfid_fmi.io.read_timeseries_csv` (their
time column is shared by all channels); MDF, TDMS (``wf_increment``), UFF (even abscissa) and
RPC III files that declare a step are uniform by construction. How MATLAB variables are found
(time vectors, units, structs as groups) is described in :func:`_mat_entries`.

Errors
------
Problems with the file's content (missing file or channel, text channel asked for, NaN/inf,
non-uniform sampling, several rates in :func:`recording_frame`) raise
:class:`~dfid_fmi.errors.TimeSeriesError`, one line naming the file and the channel; an unknown
suffix or a missing optional library raise :class:`~dfid_fmi.errors.DfidConfigError`. Both are
:class:`~dfid_fmi.errors.DfidError`, which the ``dfid`` command prints as one line.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .errors import DfidConfigError, TimeSeriesError

__all__ = ["Channel", "read_recording", "recording_frame", "FORMATS", "GRID_TOLERANCE"]

#: suffix -> description of the formats :func:`read_recording` reads (for help texts)
FORMATS: dict[str, str] = {
    ".mf4": "ASAM MDF 4 (asammdf)",
    ".mdf": "ASAM MDF 3/4 (asammdf)",
    ".dat": "ASAM MDF 3/4 (asammdf)",
    ".tdms": "NI TDMS (npTDMS)",
    ".mat": "MATLAB .mat v5 (scipy.io) or v7.3 (h5py)",
    ".uff": "Universal File Format, data set 58 (pyuff)",
    ".unv": "Universal File Format, data set 58 (pyuff)",
    ".rsp": "MTS RPC III response",
    ".tim": "MTS RPC III time history",
    ".drv": "MTS RPC III drive",
    ".rpc": "MTS RPC III",
    ".csv": "CSV, a 'time' column [s] first",
}

#: a sample may lie this fraction of a step off the uniform grid and the channel still count as
#: uniformly sampled
GRID_TOLERANCE = 0.01

_HINT = "pip install 'dfid-fmi[daq]'"


@dataclass(frozen=True)
class Channel:
    """One uniformly sampled channel of a recording, as the file has it.

    Attributes
    ----------
    name : str
        The file's name for the channel; ``"<group>/<name>"`` (and ``#n`` after it) only where
        the plain name occurs more than once in the file (see the module's docstring).
    samples : ndarray, shape (K,), float64
        The values, in the file's engineering units (MDF conversions applied).
    rate_hz : float
        Uniform sample rate [Hz].
    unit : str
        Unit as the file writes it; ``""`` if none.
    group : str
        MDF: the channel group's comment, else its acquisition name, else its index; TDMS: the
        group name; MATLAB: the struct holding the channel (``"a/b"`` for nested ones, ``""`` at
        the top level); UFF, RPC III, CSV: ``""``.
    t0 : float
        Time of the first sample [s] (relative to the recording's start where the format has
        absolute times).
    """

    name: str
    samples: np.ndarray
    rate_hz: float
    unit: str
    group: str
    t0: float = 0.0

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return (len(self.samples) - 1) / self.rate_hz


# --------------------------------------------------------------------------- common machinery

@dataclass
class _Entry:
    """A channel found in a file, not yet read: ``load()`` returns ``(samples, timing)`` where
    timing is a time vector or a ``(t0, step)`` pair, or ``(None, reason)`` for a channel that is
    not numeric."""

    name: str
    group: str
    unit: str
    load: Callable[[], tuple]
    qualified: str = ""
    key: object = None


def _require(module: str, package: str, path: Path, what: str):
    """Import an optional library, or raise the one-line install hint naming it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise DfidConfigError(f"{path}: reading {what} files needs the optional package {package!r}, which is "
                              f"not installed: {_HINT} (or pip install {package})") from None


def _qualify(entries: list[_Entry]) -> None:
    """Give every entry a unique name: plain, else ``group/name`` (plain outside any group), else
    with ``#n`` appended."""
    from collections import Counter

    plain = Counter(e.name for e in entries)
    for e in entries:
        e.qualified = e.name if plain[e.name] == 1 or not e.group else f"{e.group}/{e.name}"
    second = Counter(e.qualified for e in entries)
    seen: Counter = Counter()
    for e in entries:
        if second[e.qualified] > 1:
            seen[e.qualified] += 1
            e.qualified = f"{e.qualified}#{seen[e.qualified]}"


def _first_line(exc: BaseException) -> str:
    """A library's exception as one line (its first), for the one-line errors of this module."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _listing(names: Sequence[str], limit: int = 40) -> str:
    names = list(names)
    if len(names) <= limit:
        return str(names)
    return f"{names[:limit]} ... ({len(names)} in all)"


def _uniform(path: Path, name: str, t: np.ndarray) -> tuple[float, float]:
    """``(t0, step)`` of a time vector, or an error naming the channel if it is not uniform."""
    t = np.asarray(t, dtype=np.float64).ravel()
    if t.size < 2:
        raise TimeSeriesError(f"{path}: channel {name!r} has {t.size} sample(s); a time history needs at least 2")
    if not np.all(np.isfinite(t)):
        raise TimeSeriesError(f"{path}: the time vector of channel {name!r} holds NaN/inf")
    span = float(t[-1] - t[0])
    dt = np.diff(t)
    if not span > 0 or np.any(dt <= 0):
        k = int(np.argmax(dt <= 0)) if np.any(dt <= 0) else 0
        raise TimeSeriesError(f"{path}: the time of channel {name!r} does not increase (sample {k + 1}, "
                              f"t = {t[min(k + 1, t.size - 1)]:g} s)")
    h = span / (t.size - 1)
    off = np.abs(t - (t[0] + h * np.arange(t.size)))
    tol = GRID_TOLERANCE * h + 8 * np.finfo(float).eps * max(abs(t[0]), abs(t[-1]))
    if np.any(off > tol):
        k = int(np.argmax(off > tol))
        j = max(k - 1, 0)
        raise TimeSeriesError(f"{path}: channel {name!r} is not uniformly sampled: sample {k} at t = {t[k]:.9g} s "
                              f"is {off[k] / h:.3g} steps off the uniform grid (step there {t[j + 1] - t[j]:g} s, "
                              f"mean step {h:g} s)")
    return float(t[0]), h


def _numeric(values) -> np.ndarray | None:
    """The values as a float64 vector, or None if they are not real numbers in one dimension."""
    a = np.asarray(values)
    if a.dtype.kind not in "biuf":
        return None
    a = np.squeeze(a) if a.ndim > 1 else a
    if a.ndim != 1:
        return None
    return np.ascontiguousarray(a, dtype=np.float64)


def _collect(path: Path, entries: list[_Entry], channels, prefetch: Callable | None = None) -> list[Channel]:
    """Select, read and check the entries: the common part of every reader."""
    _qualify(entries)
    by_name = {e.qualified: e for e in entries}
    if channels is None:
        chosen, explicit = entries, False
    else:
        if isinstance(channels, str):
            channels = [channels]
        by_group = {f"{e.group}/{e.name}": e for e in entries}
        chosen = []
        for want in channels:
            e = by_name.get(want) or by_group.get(want)
            if e is None:
                dup = [x.qualified for x in entries if x.name == want]
                if dup:
                    raise TimeSeriesError(f"{path}: channel {want!r} occurs {len(dup)} times; name one of {dup}")
                raise TimeSeriesError(f"{path} has no channel {want!r}; its channels are "
                                      f"{_listing([x.qualified for x in entries])}")
            if any(e is x for x in chosen):
                raise TimeSeriesError(f"{path}: channel {want!r} is asked for twice")
            chosen.append(e)
        explicit = True
    if not chosen:
        raise TimeSeriesError(f"{path} holds no channels")
    if prefetch is not None:
        prefetch(chosen)
    hint = "" if explicit else " (name the channels to read to leave it out)"
    out = []
    for e in chosen:
        try:
            values, timing = e.load()
        except TimeSeriesError as exc:
            raise TimeSeriesError(f"{exc}{hint}") from None
        if values is None:
            if explicit:
                raise TimeSeriesError(f"{path}: channel {e.qualified!r} {timing}, not a numeric time history")
            continue
        if isinstance(timing, tuple):
            t0, h = float(timing[0]), float(timing[1])
            if not (np.isfinite(h) and h > 0):
                raise TimeSeriesError(f"{path}: channel {e.qualified!r} has a sample interval of {h:g} s{hint}")
            if values.size < 2:
                raise TimeSeriesError(f"{path}: channel {e.qualified!r} has {values.size} sample(s); a time history "
                                      f"needs at least 2{hint}")
        else:
            t = np.asarray(timing, dtype=np.float64).ravel()
            if t.size != values.size:
                raise TimeSeriesError(f"{path}: channel {e.qualified!r} has {values.size} samples but its time vector "
                                      f"{t.size}{hint}")
            try:
                t0, h = _uniform(path, e.qualified, t)
            except TimeSeriesError as exc:
                raise TimeSeriesError(f"{exc}{hint}") from None
        bad = ~np.isfinite(values)
        if bad.any():
            k = int(np.argmax(bad))
            raise TimeSeriesError(f"{path}: channel {e.qualified!r} has {int(bad.sum())} NaN/inf value(s), the first "
                                  f"at t = {t0 + k * h:g} s{hint}")
        out.append(Channel(name=e.qualified, samples=values, rate_hz=1.0 / h, unit=str(e.unit or "").strip(),
                           group=str(e.group or ""), t0=t0))
    if not out:
        raise TimeSeriesError(f"{path} holds no numeric channels")
    return out


# --------------------------------------------------------------------------- the formats

def _read_mdf(path: Path, channels) -> list[Channel]:
    asammdf = _require("asammdf", "asammdf", path, "ASAM MDF")
    try:
        mdf = asammdf.MDF(str(path))
    except Exception as exc:  # noqa: BLE001 - asammdf raises several kinds for a bad file
        raise TimeSeriesError(f"{path} is not a readable ASAM MDF file: {_first_line(exc)}") from None
    try:
        entries: list[_Entry] = []
        cache: dict = {}
        for gi, grp in enumerate(mdf.groups):
            cg = grp.channel_group
            label = ""
            for attr in ("comment", "acq_name"):
                text = str(getattr(cg, attr, "") or "").strip()
                if text:
                    label = text.splitlines()[0].strip()
                    break
            label = label or str(gi)
            master = mdf.masters_db.get(gi)
            for ci, ch in enumerate(grp.channels):
                if ci == master:
                    continue
                key = (gi, ci)

                def load(key=key):
                    sig = cache.pop(key)
                    values = _numeric(sig.samples)
                    if values is None:
                        return None, f"holds {np.asarray(sig.samples).dtype} values"
                    return values, np.asarray(sig.timestamps, dtype=np.float64)

                entries.append(_Entry(ch.name, label, "", load, key=key))

        def prefetch(chosen):
            sigs = mdf.select([(None, e.key[0], e.key[1]) for e in chosen])
            for e, sig in zip(chosen, sigs):
                cache[e.key] = sig
                e.unit = str(sig.unit or "")
        return _collect(path, entries, channels, prefetch)
    finally:
        mdf.close()


def _read_tdms(path: Path, channels) -> list[Channel]:
    nptdms = _require("nptdms", "npTDMS", path, "NI TDMS")
    try:
        f = nptdms.TdmsFile.open(str(path))
    except Exception as exc:  # noqa: BLE001
        raise TimeSeriesError(f"{path} is not a readable TDMS file: {_first_line(exc)}") from None
    with f:
        entries = []
        for grp in f.groups():
            chans = grp.channels()
            times = [c for c in chans if c.name.strip().lower() in ("time", "t") and "wf_increment" not in c.properties]
            tchan = times[0] if times else None
            for ch in chans:
                if ch is tchan:
                    continue

                def load(ch=ch, tchan=tchan, gname=grp.name):
                    values = _numeric(ch[:])
                    if values is None:
                        return None, f"holds {np.asarray(ch[:]).dtype} values"
                    props = ch.properties
                    inc = props.get("wf_increment")
                    if inc is not None and float(inc) > 0:
                        return values, (float(props.get("wf_start_offset", 0.0) or 0.0), float(inc))
                    if tchan is None:
                        raise TimeSeriesError(f"{path}: channel {ch.name!r} of group {gname!r} has no wf_increment "
                                              f"property and its group no 'Time' channel: its rate is unknown")
                    t = np.asarray(tchan[:])
                    if t.dtype.kind == "M":
                        t = (t - t[0]) / np.timedelta64(1, "ns") * 1e-9
                    return values, np.asarray(t, dtype=np.float64)

                entries.append(_Entry(ch.name, grp.name, str(ch.properties.get("unit_string", "") or ""), load))
        return _collect(path, entries, channels)


def _read_uff(path: Path, channels) -> list[Channel]:
    pyuff = _require("pyuff", "pyuff", path, "UFF")
    try:
        uff = pyuff.UFF(str(path))
        idx = [i for i, t in enumerate(uff.get_set_types()) if int(t) == 58]
        sets = uff.read_sets(idx) if idx else []
    except Exception as exc:  # noqa: BLE001 - pyuff raises bare Exception
        raise TimeSeriesError(f"{path} is not a readable UFF file: {_first_line(exc)}") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    if not sets:
        raise TimeSeriesError(f"{path} holds no UFF data set 58 (function at nodal DOF)")

    def text(v):
        s = str(v if v is not None else "").strip()
        return "" if s.upper() == "NONE" else s

    entries = []
    for s in sets:
        name = text(s.get("id1")) or f"node {s.get('rsp_node')} dir {s.get('rsp_dir')}"

        def load(s=s):
            if int(s.get("func_type", 1)) not in (0, 1):
                return None, f"is a function of type {s.get('func_type')} (not a time response)"
            data = np.asarray(s["data"])
            if np.iscomplexobj(data):
                return None, "holds complex values"
            values = _numeric(data)
            if int(s.get("abscissa_spacing", 0)) == 1:
                return values, (float(s.get("abscissa_min", 0.0)), float(s["abscissa_inc"]))
            return values, np.asarray(s["x"], dtype=np.float64)

        entries.append(_Entry(name, "", text(s.get("ordinate_axis_units_lab")), load))
    return _collect(path, entries, channels)


def _read_rpc_file(path: Path, channels) -> list[Channel]:
    from .rpc import read_rpc

    t, data, names, units = read_rpc(path)
    h = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    entries = [_Entry(n, "", u, (lambda j=j: (np.ascontiguousarray(data[:, j]), (float(t[0]), h))))
               for j, (n, u) in enumerate(zip(names, units))]
    return _collect(path, entries, channels)


def _read_csv(path: Path, channels) -> list[Channel]:
    import pandas as pd

    from .io import read_timeseries_csv

    if not path.is_file():
        raise TimeSeriesError(f"recording not found: {path}")
    try:
        cols = [str(c).strip() for c in pd.read_csv(path, nrows=0).columns]
    except pd.errors.EmptyDataError:
        raise TimeSeriesError(f"{path} is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise TimeSeriesError(f"{path} is not a readable CSV file: {exc}") from None
    if not cols or cols[0].lower() != "time":
        raise TimeSeriesError(f"{path}: the first column must be 'time' (seconds); found columns {cols}")
    got: dict = {}

    def prefetch(chosen):
        t, data, names = read_timeseries_csv(path, channels=[e.name for e in chosen])
        for j, n in enumerate(names):
            got[n] = (np.ascontiguousarray(data[:, j]), t)

    entries = [_Entry(n, "", "", (lambda n=n: got[n])) for n in cols[1:]]
    return _collect(path, entries, channels, prefetch)


# ----------------------------------------------------------------- MATLAB (v5 via scipy, v7.3 via h5py)

_TIME_KEYS = ("time", "t")
_VALUE_KEYS = ("values", "data", "y", "signal")
_UNIT_KEYS = ("unit", "units")


def _mat_tree_h5(node):
    """A MATLAB v7.3 (HDF5) group as the nested dict :func:`_mat_entries` reads: structs become
    dicts, char arrays str, numeric datasets stay datasets (read only when needed)."""
    import h5py

    out = {}
    for key, item in node.items():
        if key.startswith("#"):
            continue   # '#refs#', '#subsystem#': MATLAB's storage of cells and objects
        cls = item.attrs.get("MATLAB_class", b"")
        cls = cls.decode() if isinstance(cls, bytes) else str(cls)
        if isinstance(item, h5py.Group):
            if cls in ("struct", ""):
                out[key] = _mat_tree_h5(item)
        elif item.attrs.get("MATLAB_empty", 0):
            continue
        elif cls == "char":
            out[key] = "".join(chr(c) for c in np.asarray(item[()]).ravel(order="F"))
        elif cls in ("cell",) or item.dtype.kind not in "biuf":
            continue
        else:
            out[key] = item
    return out


def _is_mat_vector(v) -> bool:
    """Whether v is a numeric vector (K,), (K,1) or (1,K) with K > 1 (from its shape and type
    only, so that an HDF5 dataset is not read)."""
    shape = getattr(v, "shape", None)
    kind = getattr(getattr(v, "dtype", None), "kind", "")
    return shape is not None and kind != "" and kind in "biuf" and sum(n > 1 for n in shape) == 1


def _mat_vector(v) -> np.ndarray | None:
    """A numeric vector (K,), (K,1) or (1,K) with K > 1 as float64, else None."""
    if not _is_mat_vector(v):
        return None
    return np.ascontiguousarray(np.asarray(v[()] if not isinstance(v, np.ndarray) else v).ravel(),
                                dtype=np.float64)


def _mat_scalar(v) -> float | None:
    shape = getattr(v, "shape", None)
    kind = getattr(getattr(v, "dtype", None), "kind", "")
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    if shape is None or kind not in "iuf" or int(np.prod(shape)) != 1:
        return None
    return float(np.asarray(v[()] if not isinstance(v, np.ndarray) else v).ravel()[0])


def _mat_entries(path: Path, tree: dict, group: str, inherited) -> list[_Entry]:
    """Channels of one MATLAB workspace level (the file, or a struct in it).

    A level's time base is a vector named ``time`` or ``t`` (any case), else a scalar ``fs``
    [Hz] or ``dt`` [s], else its parent's. A numeric vector in the level is a channel on that
    time base; a ``units`` struct beside it may hold its unit (``units.<name> = 'm/s^2'``). A
    struct with a ``values``/``data``/``y``/``signal`` vector is one channel named after the
    struct, with its own ``time``/``t`` (or ``fs``/``dt``) if it has one and its ``unit`` or
    ``units`` text; any other struct is a channel group.
    """
    keys = {k.lower(): k for k in tree}
    timing = inherited
    tkey = next((keys[k] for k in _TIME_KEYS if k in keys and _is_mat_vector(tree[keys[k]])), None)
    if tkey is not None:
        timing = _mat_vector(tree[tkey])
    elif "fs" in keys and _mat_scalar(tree[keys["fs"]]):
        timing = (0.0, 1.0 / _mat_scalar(tree[keys["fs"]]))
    elif "dt" in keys and _mat_scalar(tree[keys["dt"]]):
        timing = (0.0, _mat_scalar(tree[keys["dt"]]))
    units = tree.get(keys.get("units", ""), {})
    units = units if isinstance(units, dict) else {}
    entries: list[_Entry] = []
    for key, v in tree.items():
        if key.startswith("_") or key == tkey or key.lower() in ("fs", "dt", "units"):
            continue
        if isinstance(v, dict):
            sub = {k.lower(): k for k in v}
            vkey = next((sub[k] for k in _VALUE_KEYS if k in sub and _is_mat_vector(v[sub[k]])), None)
            if vkey is None:
                entries += _mat_entries(path, v, f"{group}/{key}" if group else key, timing)
                continue
            ukey = next((sub[k] for k in _UNIT_KEYS if k in sub and isinstance(v[sub[k]], str)), None)
            tk = next((sub[k] for k in _TIME_KEYS if k in sub and _is_mat_vector(v[sub[k]])), None)
            if tk is not None:
                ctime = _mat_vector(v[tk])
            elif "fs" in sub and _mat_scalar(v[sub["fs"]]):
                ctime = (0.0, 1.0 / _mat_scalar(v[sub["fs"]]))
            elif "dt" in sub and _mat_scalar(v[sub["dt"]]):
                ctime = (0.0, _mat_scalar(v[sub["dt"]]))
            else:
                ctime = timing
            entries.append(_Entry(key, group, v[ukey] if ukey else "",
                                  _mat_loader(path, key, group, v[vkey], ctime)))
        elif _is_mat_vector(v):
            unit = units.get(key, "")
            entries.append(_Entry(key, group, unit if isinstance(unit, str) else "",
                                  _mat_loader(path, key, group, v, timing)))
    return entries


def _mat_loader(path: Path, key: str, group: str, v, timing):
    def load():
        if timing is None:
            where = f"struct {group!r}" if group else "the file"
            raise TimeSeriesError(f"{path}: variable {key!r} has no time base: {where} has no 'time' vector "
                                  f"(nor 'fs' or 'dt')")
        return _mat_vector(v), timing
    return load


def _read_mat(path: Path, channels) -> list[Channel]:
    import scipy.io

    with open(path, "rb") as fh:
        head = fh.read(128)
    try:
        version = scipy.io.matlab.matfile_version(str(path))[0]
    except Exception:  # noqa: BLE001 - not a MAT header: maybe a bare HDF5 file
        version = 2 if head[:4] == b"\x89HDF" else -1
    if version == 2:
        h5py = _require("h5py", "h5py", path, "MATLAB v7.3")
        try:
            f = h5py.File(str(path), "r")
        except OSError as exc:
            raise TimeSeriesError(f"{path} is not a readable MATLAB v7.3 (HDF5) file: {_first_line(exc)}") from None
        with f:
            return _collect(path, _mat_entries(path, _mat_tree_h5(f), "", None), channels)
    if version < 0:
        raise TimeSeriesError(f"{path} is not a MATLAB .mat file")
    try:
        tree = scipy.io.loadmat(str(path), simplify_cells=True)
    except Exception as exc:  # noqa: BLE001 - scipy raises several kinds for a bad file
        raise TimeSeriesError(f"{path} is not a readable MATLAB .mat file: {_first_line(exc)}") from None
    return _collect(path, _mat_entries(path, tree, "", None), channels)


# --------------------------------------------------------------------------- public API

_READERS = {
    ".mf4": _read_mdf, ".mdf": _read_mdf, ".dat": _read_mdf,
    ".tdms": _read_tdms,
    ".mat": _read_mat,
    ".uff": _read_uff, ".unv": _read_uff,
    ".rsp": _read_rpc_file, ".tim": _read_rpc_file, ".drv": _read_rpc_file, ".rpc": _read_rpc_file,
    ".csv": _read_csv,
}


def read_recording(path: str | os.PathLike, channels: Sequence[str] | None = None) -> list[Channel]:
    """Read a data logger's recording: its channels with their samples, rates, units and groups.

    Parameters
    ----------
    path : path
        The file; its format comes from the suffix (see :data:`FORMATS`).
    channels : sequence of str, optional
        Names of the channels to read, in this order (``"<group>/<name>"`` is accepted for
        every channel). Default: every numeric channel of the file (text, structured, complex
        and array channels are left out).

    Returns
    -------
    list of Channel
        In the order asked for, else in file order. Channels keep their own rates and start
        times; :func:`recording_frame` puts them on one time base.

    Raises
    ------
    TimeSeriesError
        Missing or unreadable file; a channel missing (the message lists the file's channels),
        ambiguous, not numeric, holding NaN/inf, without a time base or not uniformly sampled
        (the message names the channel).
    DfidConfigError
        Unknown suffix; the format's optional library is not installed (the message names the
        package and ``pip install dfid-fmi[daq]``).
    """
    path = Path(path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise DfidConfigError(f"{path}: unknown recording format {path.suffix or '(no suffix)'!r}; "
                              f"known suffixes: {' '.join(FORMATS)}")
    if not path.is_file():
        raise TimeSeriesError(f"recording not found: {path}")
    return reader(path, channels)


def _fmt_rate(r: float) -> str:
    return f"{r:.6g} Hz"


def recording_frame(chans: Sequence[Channel]):
    """The channels on one time base: a DataFrame indexed by ``time`` [s], one column per channel.

    All channels must have the same rate. Channels that start at different times (MDF groups
    started one after the other) are aligned when their start times differ by whole steps; the
    frame then covers the span all channels share. Units and groups are kept in
    ``frame.attrs["units"]`` and ``frame.attrs["groups"]`` (name -> text).

    Raises
    ------
    TimeSeriesError
        Several rates (the message lists the channels at each rate and suggests resampling with
        ``dfid target prepare --step-size``), start times off each other's grid, no common span,
        or a name used twice.
    """
    import pandas as pd

    chans = list(chans)
    if not chans:
        raise TimeSeriesError("no channels to put on a time base")
    names = [c.name for c in chans]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise TimeSeriesError(f"channel name(s) {dup} occur more than once; rename them first")
    rates: list[tuple[float, list[str]]] = []
    for c in chans:
        for r, members in rates:
            if abs(c.rate_hz - r) <= 1e-6 * r:
                members.append(c.name)
                break
        else:
            rates.append((c.rate_hz, [c.name]))
    if len(rates) > 1:
        listing = "; ".join(f"{_fmt_rate(r)}: {', '.join(m)}" for r, m in rates)
        raise TimeSeriesError(f"the channels have {len(rates)} different sample rates ({listing}); resample them to "
                              f"one step first (dfid target prepare --step-size S)")
    h = 1.0 / chans[0].rate_hz
    start = max(c.t0 for c in chans)
    offsets = []
    for c in chans:
        k = (start - c.t0) / h
        if abs(k - round(k)) > GRID_TOLERANCE:
            starts = ", ".join(f"{x.name} {x.t0:.9g} s" for x in chans)
            raise TimeSeriesError(f"the channels start at times that are not whole steps ({h:g} s) apart ({starts}); "
                                  f"resample them to one time base first (dfid target prepare --step-size S)")
        offsets.append(int(round(k)))
    n = min(len(c.samples) - k for c, k in zip(chans, offsets))
    if n < 2:
        spans = ", ".join(f"{c.name} {c.t0:g}..{c.t0 + c.duration_s:g} s" for c in chans)
        raise TimeSeriesError(f"the channels share no common time span ({spans})")
    data = {c.name: np.asarray(c.samples[k:k + n], dtype=np.float64) for c, k in zip(chans, offsets)}
    frame = pd.DataFrame(data, index=pd.Index(start + h * np.arange(n), name="time"))
    frame.attrs["units"] = {c.name: c.unit for c in chans}
    frame.attrs["groups"] = {c.name: c.group for c in chans}
    return frame
