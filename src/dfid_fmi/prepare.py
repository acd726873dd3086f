"""From a data-logger recording to a target: the editing a test engineer does before iterating.

It stays one module because its steps are one chain over one set of checked options and one error style
(:func:`_fail`, naming the option), which the fatigue edit and the cut list share with the chain.

:func:`prepare_target` takes a recording (any file :func:`dfid_fmi.daq.read_recording` reads, a
DataFrame, or a list of :class:`~dfid_fmi.daq.Channel`) and applies, in this order:

1. **channel selection and renaming** (``channels``: ``"NAME"`` or ``"NAME=NEWNAME"``, so the
   columns become the FMU's output names);
2. **scaling** (``scale``: ``{name: factor}``; the unit recorded is kept in the report, the factor
   is the user's: a sign, a gain, a unit change he names himself);
3. **resampling** to the rig's step (``step_size``) with :func:`scipy.signal.resample_poly` (a
   polyphase FIR with a Kaiser-window anti-alias low-pass), the rate ratio as the nearest
   rational ``up/down``; channels recorded at several rates are each resampled to the step, so a
   multi-rate recording needs ``step_size`` (or an FMU that declares a step);
4. **cropping** (``crop``: ``(t0, t1)`` in the recording's time);
5. **offset or drift removal** (``detrend``: ``"mean"`` or ``"linear"``, :func:`scipy.signal.detrend`);
6. **zero-phase band-pass** (``band``: ``(low, high)`` Hz, a Butterworth filter run forward and
   backward with :func:`scipy.signal.sosfiltfilt`, so no phase lag between channels or against
   the recording; ``low = 0`` is a low-pass; the record is extended at both ends by three periods
   of the lowest edge, but its first and last seconds still carry some of the filter's start-up
   transient: ``fade`` or ``crop`` them away);
7. **fatigue editing** (``keep_damage``, see :func:`fatigue_edit`): the stretches that carry
   almost no pseudo-damage on any channel are cut out, the remaining ones joined with crossfades;
8. **fades** (``fade``: seconds of raised cosine from the rig's rest at the start and back to it
   at the end, so the rig starts and ends at rest; ``rest``: that value per channel, such as a ride
   height; default the channel's mean, zero after ``detrend``).

With ``fmu``, every target channel must be one of the FMU's outputs and the step must suit the
FMU (a co-simulation FMU's fixed internal step or fixed communication step); without
``step_size`` the FMU's default step is taken. Everything is checked before anything is written;
errors are one line naming the file, channel or option.

The result, :class:`PreparedTarget`, holds the target frame, the signal before fatigue editing,
the cut list (kept segments in the recording's time and where each starts in the target's time:
:func:`map_to_original` maps target time back) and a per-channel report (time and damage kept,
RMS and PSD change, the largest sample-to-sample step at a join against the largest in the
signal before editing). :meth:`PreparedTarget.write` writes ``TARGET.csv``, ``TARGET.cuts.csv``
and a before/after page ``TARGET.html``.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from .errors import DfidConfigError, TimeSeriesError, VariableError

__all__ = ["PreparedTarget", "prepare_target", "fatigue_edit", "map_to_original", "read_cuts", "cuts_path",
           "html_path", "DETRENDS", "WINDOW_PERIODS", "BAND_ORDER"]

#: ``detrend`` choices -> :func:`scipy.signal.detrend` type
DETRENDS = {"mean": "constant", "linear": "linear"}
#: Butterworth order of the band-pass (run twice by sosfiltfilt: the magnitude falls at twice the rate)
BAND_ORDER = 4
#: default fatigue-editing window, in periods of the lowest frequency with content: long enough that
#: the window holds whole cycles of the slowest content (a rainflow count over a window shorter than
#: a cycle misses that cycle's range), short enough to separate idle from driving stretches
WINDOW_PERIODS = 4.0
#: default crossfade, in periods of that lowest frequency: one period, so the fade itself adds no
#: content faster than the signal's slowest
CROSSFADE_PERIODS = 1.0
#: share of the dynamic energy below the frequency taken as "lowest with content" when no band is given
LOW_ENERGY_SHARE = 0.01
#: most rate-ratio error accepted from the rational approximation of the resampling ratio
RATE_RTOL = 1e-6

#: keyword -> the command-line option it comes from (messages name the option on the command line)
OPTIONS = {"channels": "--channel", "scale": "--scale", "detrend": "--detrend", "band": "--band",
           "step_size": "--step-size", "crop": "--crop", "fade": "--fade", "keep_damage": "--keep-damage",
           "window_s": "--window", "crossfade_s": "--crossfade", "damage_exponent": "--damage-exponent",
           "fmu": "--fmu", "rest": "--rest"}


def _fail(field_name: str, msg: str, cls=DfidConfigError):
    raise cls(f"{field_name} {msg}", field=field_name) if cls is DfidConfigError or issubclass(cls, DfidConfigError) \
        else cls(f"{field_name} {msg}")


def cuts_path(target) -> Path:
    """``TARGET.cuts.csv`` beside ``TARGET.csv``."""
    p = Path(target)
    return p.with_name(p.stem + ".cuts.csv")


def html_path(target) -> Path:
    """``TARGET.html`` beside ``TARGET.csv``."""
    p = Path(target)
    return p.with_name(p.stem + ".html")


# --------------------------------------------------------------------------- the result

@dataclass
class PreparedTarget:
    """A prepared target and what was done to get it.

    Attributes
    ----------
    frame : pandas.DataFrame
        The target: index ``time`` [s] from 0 at the rig's step, one column per channel.
    before : pandas.DataFrame
        The signal before fatigue editing and fades (after selection, scaling, resampling,
        cropping, detrending and band-pass), index in the recording's time [s].
    raw : dict
        Channel name (after renaming) -> :class:`~dfid_fmi.daq.Channel` as recorded (before any step).
    cuts : pandas.DataFrame
        Kept segments: ``start_s``, ``end_s`` (recording time), ``target_start_s`` (target time),
        ``duration_s``, ``crossfade_s`` (the crossfade that joins it to the segment before, 0 for the first).
    report : pandas.DataFrame
        Per channel: source name, unit, scale, time kept [%], damage kept [%] (pseudo-damage of the
        target over that of ``before``), RMS before/after and change [%], worst third-octave PSD
        change [dB] and its band [Hz], worst change of the PSD's shape (each PSD over its own total) [dB], largest sample-to-sample step at a join and in ``before``.
    steps : list of (str, str)
        What was done, in order: (operation, detail).
    removed : list of (float, float)
        Removed stretches in the recording's time [s].
    step_size : float
    source : str
    """

    frame: object
    before: object
    raw: dict
    cuts: object
    report: object
    steps: list
    removed: list
    step_size: float
    source: str = ""
    units: dict = field(default_factory=dict)

    def write(self, out, html: bool = True) -> list[Path]:
        """Write the target CSV, its cut list (``.cuts.csv``) and, with ``html``, the before/after page."""
        from .files import atomic_write
        from .io import write_timeseries_csv

        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        paths = [write_timeseries_csv(out, self.frame.index.to_numpy(), self.frame.to_numpy(), list(self.frame.columns))]
        paths.append(atomic_write(cuts_path(out), lambda tmp: self.cuts.to_csv(tmp, index=False, float_format="%.15g")))
        if html:
            from .prepare_report import write_prepare_html

            paths.append(write_prepare_html(self, html_path(out), target_name=out.name))
        return paths


# --------------------------------------------------------------------------- inputs

def _channel_map(channels) -> dict | None:
    """``["a", "b=y"]`` / ``{"b": "y"}`` / None -> {source: new} (ordered) or None."""
    if channels is None:
        return None
    if isinstance(channels, str):
        channels = [channels]
    if isinstance(channels, dict):
        items = [(str(k), str(v)) for k, v in channels.items()]
    else:
        items = []
        for c in channels:
            if not isinstance(c, str) or not c.strip():
                _fail("channels", f"takes NAME or NAME=NEWNAME, got {c!r}")
            src, _, new = c.partition("=")
            items.append((src.strip(), (new or src).strip()))
    if not items:
        _fail("channels", "names no channel")
    out = {}
    for src, new in items:
        if not src or not new:
            _fail("channels", f"takes NAME or NAME=NEWNAME, got {src}={new}")
        if src in out:
            _fail("channels", f"names channel {src!r} twice")
        out[src] = new
    news = list(out.values())
    dup = sorted({n for n in news if news.count(n) > 1})
    if dup:
        _fail("channels", f"gives two channels the name {dup[0]!r}")
    return out


def _recording(source, wanted):
    """The source's channels (list of Channel) and a label for messages."""
    from .daq import Channel, read_recording

    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if not path.is_file():
            raise TimeSeriesError(f"recording not found: {path}")
        return list(read_recording(path, channels=wanted)), str(path)
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover
        pd = None
    if pd is not None and isinstance(source, pd.DataFrame):
        df = source
        if "time" in df.columns:
            t = df["time"].to_numpy(dtype=np.float64)
            df = df.drop(columns="time")
        else:
            t = np.asarray(df.index, dtype=np.float64)
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise TimeSeriesError("the DataFrame's time (its 'time' column or index) must increase")
        h = float(np.median(np.diff(t)))
        if np.max(np.abs(np.diff(t) - h)) > 1e-6 * h:
            raise TimeSeriesError(f"the DataFrame's time step is not uniform (median {h:g} s)")
        names = [str(c) for c in df.columns] if wanted is None else list(wanted)
        missing = [n for n in names if n not in [str(c) for c in df.columns]]
        if missing:
            raise TimeSeriesError(f"the DataFrame has no column(s) {missing}; its columns are "
                                  f"{[str(c) for c in df.columns]}")
        df.columns = [str(c) for c in df.columns]
        return [Channel(n, df[n].to_numpy(dtype=np.float64), 1.0 / h, "", "", float(t[0])) for n in names], "DataFrame"
    chans = list(source)
    if not all(isinstance(c, Channel) for c in chans):
        raise DfidConfigError("the recording must be a file, a DataFrame or a list of dfid_fmi.daq.Channel",
                              field="source")
    if wanted is not None:
        by = {c.name: c for c in chans}
        missing = [n for n in wanted if n not in by]
        if missing:
            raise TimeSeriesError(f"the recording has no channel(s) {missing}; its channels are {list(by)}")
        chans = [by[n] for n in wanted]
    return chans, "recording"


def _number(value, name, positive=True):
    try:
        v = float(value)
    except (TypeError, ValueError):
        _fail(name, f"must be a number, got {value!r}")
    if not np.isfinite(v) or (positive and v <= 0):
        _fail(name, f"must be a positive number of seconds, got {value!r}" if positive else
              f"must be a finite number, got {value!r}")
    return v


def _pair(value, name, what):
    if value is None:
        return None
    if isinstance(value, str):
        parts = value.split(":")
    else:
        parts = list(value)
    try:
        lo, hi = (float(x) for x in parts)
    except (TypeError, ValueError):
        _fail(name, f"takes {what}, got {value!r}")
    if not (np.isfinite(lo) and np.isfinite(hi)) or not hi > lo:
        _fail(name, f"takes {what} with the second larger than the first, got {lo:g}:{hi:g}")
    return lo, hi


def _fmu_check(fmu, names, step_size):
    """The FMU's path, and the step: given (checked against the FMU) or its default."""
    from .rig.archive import read_fmu_description
    from .rig.stepsize import declared_step, step_size_conflicts
    from .rig.variables import VariableTable
    from .spec import resolve_fmu

    try:
        path = resolve_fmu(fmu)
    except DfidConfigError as exc:
        _fail("fmu", str(exc).split(": ", 1)[-1] if str(exc).startswith("fmu") else str(exc))
    md = read_fmu_description(path)
    where = f"FMU {path.name}"
    outputs = [c.name for c in VariableTable(md, where).channels("output")]
    for n in names:
        if n not in outputs:
            raise VariableError(f"target channel {n!r} is not an output of {where}; its outputs are {outputs} "
                                "(rename with --channel NAME=NEWNAME)", field="channels")
    if step_size is None:
        step_size = declared_step(md)
        if step_size is None:
            _fail("step_size", f"is needed: {where} declares no default step size")
        return path, float(step_size), f"{where}: channels {list(names)} are outputs; its default step {step_size:g} s"
    kind = "cs" if md.coSimulation is not None else "me"
    for problem in step_size_conflicts(md, kind, step_size, True):
        if "coarser" in problem:
            warnings.warn(f"{where}: {problem}", stacklevel=3)
        else:
            _fail("step_size", f"{step_size:g} s does not suit {where}: {problem}")
    return path, step_size, f"{where}: channels {list(names)} are outputs; step {step_size:g} s suits it"


# --------------------------------------------------------------------------- signal steps

def _ratio(rate_hz: float, step_size: float, name: str) -> tuple[int, int]:
    """(up, down) with up/down ≈ new rate / old rate."""
    r = 1.0 / (step_size * rate_hz)
    frac = Fraction(r).limit_denominator(10000)
    if frac.numerator == 0 or abs(frac.numerator / frac.denominator - r) > RATE_RTOL * r:
        _fail("step_size", f"{step_size:g} s: channel {name!r} at {rate_hz:g} Hz cannot be resampled to it "
                           f"(the rate ratio {r:.9g} is no ratio of integers up to 10000)")
    return frac.numerator, frac.denominator


def _resample(x: np.ndarray, up: int, down: int) -> np.ndarray:
    """``x`` at ``up/down`` times its rate: polyphase FIR, Kaiser-window anti-alias low-pass at the
    lower of the two Nyquist frequencies; ``padtype="line"`` extends the record along its end slopes,
    so an offset or drift does not ring at the ends as zero padding would make it."""
    from scipy.signal import resample_poly

    if up == down:
        return np.asarray(x, dtype=np.float64)
    return resample_poly(np.asarray(x, dtype=np.float64), up, down, padtype="line")


def _band_filter(x: np.ndarray, band, step_size: float, order: int = BAND_ORDER) -> np.ndarray:
    from scipy.signal import butter, sosfiltfilt

    lo, hi = band
    fs = 1.0 / step_size
    if lo <= 0:
        sos = butter(order, hi, btype="lowpass", fs=fs, output="sos")
    else:
        sos = butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")
    # the ends extended (odd: value and slope continue) by three periods of the lowest edge, so the
    # filter's start-up transient dies out before the record begins
    pad = int(min(x.shape[0] - 1, 3 * fs / (lo if lo > 0 else hi)))
    return sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=max(pad, 0))


def _raised_cosine(n: int) -> np.ndarray:
    """0 → 1 over ``n`` samples (sample 0 is 0)."""
    return 0.5 - 0.5 * np.cos(np.pi * np.arange(n) / max(n, 1))


def _lowest_frequency(x: np.ndarray, step_size: float) -> float:
    """The frequency below which :data:`LOW_ENERGY_SHARE` of the dynamic energy lies (lowest over the
    channels), but at least ten periods per record."""
    f = np.fft.rfftfreq(x.shape[0], step_size)
    p = np.abs(np.fft.rfft(x - x.mean(axis=0), axis=0)) ** 2
    c = np.cumsum(p, axis=0)
    lows = []
    for j in range(x.shape[1]):
        if c[-1, j] > 0:
            lows.append(f[max(int(np.searchsorted(c[:, j], LOW_ENERGY_SHARE * c[-1, j])), 1)])
    floor = 10.0 / (x.shape[0] * step_size)
    return max(min(lows) if lows else floor, floor)


# --------------------------------------------------------------------------- fatigue editing

def _window_damage(x, n_w, edges, exponent):
    from .metrics import pseudo_damage_columns

    return np.array([pseudo_damage_columns(x[a:b], exponent) for a, b in zip(edges[:-1], edges[1:])])


def _select(dmg, share):
    """Windows kept: per channel the fewest windows (largest damage first) that carry ``share[c]`` of
    its window damage; a window is kept when any channel needs it."""
    keep = np.zeros(dmg.shape[0], dtype=bool)
    for c in range(dmg.shape[1]):
        total = dmg[:, c].sum()
        if total <= 0:
            continue
        order = np.argsort(-dmg[:, c], kind="stable")
        cum = np.cumsum(dmg[order, c])
        n = int(np.searchsorted(cum, share[c] * total * (1 - 1e-12))) + 1
        keep[order[:min(n, order.size)]] = True
    return keep


def _segments(keep, edges):
    segs, start = [], None
    for i, k in enumerate(keep):
        if k and start is None:
            start = edges[i]
        if not k and start is not None:
            segs.append([start, edges[i]])
            start = None
    if start is not None:
        segs.append([start, edges[-1]])
    return segs


#: most join instants tried per crossfade in the first, coarse pass (then every sample around the best)
_SHIFTS = 101


def _crossfade_cost(x, a_end, sb, h, shifts, scale):
    """Crossfades of ``2h`` samples from ``x[a_end - h:]`` into ``x[sb + s - h:]`` for each shift ``s``:
    (cost per shift = largest step over the channels relative to ``scale``, the blends (S, 2h, P))."""
    w = (0.5 - 0.5 * np.cos(np.pi * (np.arange(2 * h) + 0.5) / (2 * h)))[None, :, None]
    tail = x[a_end - h - 1:a_end + h]                               # one sample before the fade + the fade
    starts = sb + shifts - h
    heads = x[starts[:, None] + np.arange(2 * h + 1)[None, :]]     # (S, 2h+1, P): the fade + one sample after
    blend = tail[None, 1:] * (1 - w) + heads[:, :2 * h] * w
    seq = np.concatenate([np.broadcast_to(tail[None, :1], (len(shifts), 1, x.shape[1])), blend,
                          heads[:, 2 * h:]], axis=1)
    cost = np.max(np.abs(np.diff(seq, axis=1)) / scale, axis=(1, 2))
    cost[starts < a_end + h] = np.inf                               # b's fade must not reach into a's
    return cost, blend


def _best_crossfade(x, a_end, sb, h, scale):
    """(cost, shift, blend) of the best join instant within half a crossfade: a coarse pass over at most
    :data:`_SHIFTS` instants, then every instant between the best one's neighbours."""
    coarse = np.unique(np.round(np.linspace(-h, h, min(2 * h + 1, _SHIFTS))).astype(np.int64))
    cost, _ = _crossfade_cost(x, a_end, sb, h, coarse, scale)
    m = int(np.argmin(cost))
    lo = coarse[max(m - 1, 0)]
    hi = coarse[min(m + 1, coarse.size - 1)]
    fine = np.arange(lo, hi + 1)
    cost, blend = _crossfade_cost(x, a_end, sb, h, fine, scale)
    m = int(np.argmin(cost))
    return float(cost[m]), int(fine[m]), blend[m]


def _join(x, segs, n_x, dmax):
    """Join the segments with raised-cosine crossfades of ``n_x`` samples (even), each join's instant
    shifted by up to half a crossfade where the crossfade's largest step (worst channel, relative to
    ``dmax``) is smallest; a join whose step is still above the signal's largest is tried again with
    crossfades twice and four times as long, where the segments and the gap are long enough.

    Returns (edited, segments with their final starts, crossfade per segment [samples], step ratio per join)."""
    segs = [list(s) for s in segs]
    out = [x[segs[0][0]:segs[0][1]]]
    fades, ratios = [0], []
    scale = np.where(dmax > 0, dmax, 1.0)
    for j in range(1, len(segs)):
        a_end, sb, eb = segs[j - 1][1], segs[j][0], segs[j][1]
        best = None
        for h in (n_x // 2, n_x, 2 * n_x):
            if not (len(out[-1]) > h and sb - 2 * h >= a_end + h and eb - sb >= 4 * h):
                if best is None:                                   # short gap or segment: the longest fade that fits
                    h = max(1, min(h, len(out[-1]) - 1, (sb - a_end) // 3, (eb - sb) // 4))
                else:
                    break
            cost, shift, blend = _best_crossfade(x, a_end, sb, h, scale)
            if best is None or cost < best[0]:
                best = (cost, h, shift, blend)
            if best[0] <= 1.0:
                break
        ratio, h, shift, blend = best
        out[-1] = out[-1][:len(out[-1]) - h]
        out.append(blend)
        segs[j][0] = sb + shift
        out.append(x[sb + shift + h:eb])
        fades.append(2 * h)
        ratios.append(ratio)
    return np.concatenate(out, axis=0), segs, fades, ratios


def fatigue_edit(x, step_size: float, keep_damage: float, window_s: float | None = None,
                 crossfade_s: float | None = None, damage_exponent: float = 5.0, low_hz: float | None = None):
    """Cut the stretches of ``x`` (K, P) that carry little pseudo-damage on every channel.

    The record is split into windows of ``window_s`` (default :data:`WINDOW_PERIODS` periods of the
    lowest frequency with content, ``low_hz`` or estimated); each window's rainflow pseudo-damage
    (:func:`dfid_fmi.metrics.pseudo_damage_columns`, Basquin exponent ``damage_exponent``) is counted per
    channel. Per channel the fewest windows that carry ``keep_damage`` of its damage are needed; a
    window is kept when any channel needs it, so all channels are cut at the same instants. The kept
    runs of windows are joined with raised-cosine crossfades (``crossfade_s``, default one period of the
    lowest frequency), each join placed within half a crossfade where it makes the smallest step.
    Cycles that span windows or joins make the edited record's damage differ from the kept windows'
    sum, so it is recounted on the edited record; a channel short of ``keep_damage`` gets a higher share
    asked of it and the selection is redone, until every channel keeps its share (or all is kept).

    Returns
    -------
    edited : ndarray (K', P)
    segments : list of [start, end)
        Kept sample ranges of ``x`` (starts after the join shifts).
    info : dict
        ``window`` and ``crossfade`` [samples], ``fades`` (per segment), ``step_ratio`` (per join: its
        largest step over the largest of ``x``, worst channel), ``damage_kept`` (P,), ``windows``.
    """
    from .metrics import pseudo_damage_columns

    x = np.ascontiguousarray(np.asarray(x, dtype=np.float64))
    k_total = x.shape[0]
    keep_damage = float(keep_damage)
    f_low = low_hz if low_hz and low_hz > 0 else _lowest_frequency(x, step_size)
    window_s = WINDOW_PERIODS / f_low if window_s is None else float(window_s)
    n_w = int(round(window_s / step_size))
    crossfade_s = CROSSFADE_PERIODS / f_low if crossfade_s is None else float(crossfade_s)
    n_x = 2 * max(1, int(round(crossfade_s / step_size / 2)))
    if n_w < 4 or n_w > k_total // 2:
        _fail("window_s", f"{window_s:g} s gives windows of {n_w} samples: give between 4 samples and half the "
                          f"record ({k_total * step_size / 2:g} s)")
    if n_x > n_w // 2:
        _fail("crossfade_s", f"{crossfade_s:g} s is longer than half the fatigue-editing window ({window_s:g} s)")
    edges = list(range(0, k_total, n_w))
    if k_total - edges[-1] < n_w // 2 and len(edges) > 1:
        edges.pop()
    edges.append(k_total)
    dmg = _window_damage(x, n_w, edges, damage_exponent)
    total = pseudo_damage_columns(x, damage_exponent)
    dmax = np.max(np.abs(np.diff(x, axis=0)), axis=0)
    share = np.full(x.shape[1], keep_damage)
    keep = None
    for _ in range(30):
        keep = _select(dmg, np.minimum(share, 1.0))
        if keep.all():
            break
        segs = _segments(keep, edges)
        edited, segs_final, fades, ratios = _join(x, segs, n_x, dmax)
        kept = np.where(total > 0, pseudo_damage_columns(edited, damage_exponent) / np.where(total > 0, total, 1), 1.0)
        short = kept < keep_damage
        if not short.any():
            return edited, segs_final, {"window": n_w, "crossfade": n_x, "fades": fades, "step_ratio": ratios,
                                        "damage_kept": kept, "windows": len(edges) - 1, "kept_windows": int(keep.sum()),
                                        "low_hz": f_low}
        share = np.where(short, np.minimum(1.0, share + (keep_damage - kept) + 1e-3), share)
    return x.copy(), [[0, k_total]], {"window": n_w, "crossfade": n_x, "fades": [0], "step_ratio": [],
                                      "damage_kept": np.ones(x.shape[1]), "windows": len(edges) - 1,
                                      "kept_windows": len(edges) - 1, "low_hz": f_low, "kept_all": True}


# --------------------------------------------------------------------------- cut list

def _cut_table(segs, fades, t, step_size):
    import pandas as pd

    rows, start = [], 0.0
    for i, (a, b) in enumerate(segs):
        r = 9 - int(np.floor(np.log10(step_size)))             # decimals: a billionth of a step
        rows.append({"segment": i, "start_s": round(float(t[a]), r), "end_s": round(float(t[a]) + (b - a) * step_size, r),
                     "target_start_s": round(start, r), "duration_s": round((b - a) * step_size, r),
                     "crossfade_s": round(fades[i] * step_size, r)})
        start += (b - a) * step_size
    return pd.DataFrame(rows)


def read_cuts(path):
    """A cut list written by :meth:`PreparedTarget.write` (``TARGET.cuts.csv``, or give ``TARGET.csv``)."""
    import pandas as pd

    p = Path(path)
    if p.suffix == ".csv" and not p.name.endswith(".cuts.csv"):
        p = cuts_path(p)
    if not p.is_file():
        raise TimeSeriesError(f"cut list not found: {p}")
    df = pd.read_csv(p)
    need = ["start_s", "end_s", "target_start_s", "duration_s"]
    if any(c not in df.columns for c in need):
        raise TimeSeriesError(f"{p} is not a cut list: it needs the columns {need}, found {list(df.columns)}")
    return df


def map_to_original(t_target, cuts):
    """Target time(s) [s] -> the recording's time [s], through a cut list (DataFrame or its file).

    A time inside segment ``i`` maps to ``start_s[i] + (t - target_start_s[i])``. Within a crossfade
    the target blends the end of one segment with the start of the next: there the time maps to the
    segment it belongs to by the cut list (the later one from its ``target_start_s`` on).
    """
    if not hasattr(cuts, "columns"):
        cuts = read_cuts(cuts)
    t = np.asarray(t_target, dtype=np.float64)
    starts = cuts["target_start_s"].to_numpy()
    total = float(starts[-1] + cuts["duration_s"].to_numpy()[-1])
    if np.any(t < -1e-9) or np.any(t > total + 1e-9):
        raise DfidConfigError(f"target time outside the edited record [0, {total:g}] s", field="t_target")
    i = np.clip(np.searchsorted(starts, t + 1e-9 * max(total, 1.0), side="right") - 1, 0, len(starts) - 1)
    out = cuts["start_s"].to_numpy()[i] + (t - starts[i])
    return out if out.ndim else float(out)


# --------------------------------------------------------------------------- the whole chain

def _report(before, target, names, raw, scale, units, step_size, segs, info, kept_time):
    import pandas as pd

    from .metrics import band_psd, psd_bands_for, pseudo_damage_columns, worst_band_db

    b, a = before, target
    db = pseudo_damage_columns(b)
    da = pseudo_damage_columns(a)
    fs = 1.0 / step_size
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "All-NaN slice", RuntimeWarning)   # a channel without content
        try:
            bands = psd_bands_for(b, fs)
            pb = band_psd(b, fs, bands) / b.shape[0] ** 2          # record energy -> mean power (Parseval)
            pa = band_psd(a, fs, bands) / a.shape[0] ** 2
            psd_db, psd_hz = worst_band_db(pa, pb, bands)
            with np.errstate(divide="ignore", invalid="ignore"):   # the shape: each record over its own total
                shape_db, _ = worst_band_db(pa / np.nansum(pa, axis=0), pb / np.nansum(pb, axis=0), bands)
        except DfidConfigError:
            psd_db = psd_hz = shape_db = np.full(len(names), np.nan)
    rb = np.sqrt(np.mean((b - b.mean(axis=0)) ** 2, axis=0))
    ra = np.sqrt(np.mean((a - a.mean(axis=0)) ** 2, axis=0))
    dmax = np.max(np.abs(np.diff(b, axis=0)), axis=0)
    step_at, pos = np.zeros(len(names)), 0
    for i, (s, e) in enumerate(segs):
        if i:                                        # the crossfade around the join, and the samples either side
            h = info["fades"][i] // 2
            lo, hi = max(pos - h - 1, 0), min(pos + h + 1, a.shape[0])
            step_at = np.maximum(step_at, np.max(np.abs(np.diff(a[lo:hi], axis=0)), axis=0))
        pos += e - s
    if len(segs) < 2:
        step_at = np.full(len(names), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        return pd.DataFrame({
            "channel": names, "source": [raw[n].name for n in names], "unit": [units.get(n, "") for n in names],
            "scale": [scale.get(n, 1.0) for n in names], "time_kept_pct": 100 * kept_time,
            "damage_kept_pct": np.where(db > 0, 100 * da / db, np.nan),
            "rms_before": rb, "rms_after": ra, "rms_change_pct": np.where(rb > 0, 100 * (ra / rb - 1), np.nan),
            "psd_change_db": psd_db, "psd_worst_hz": psd_hz, "psd_shape_change_db": shape_db,
            "max_step_before": dmax, "max_step_at_joins": step_at})


def prepare_target(source, *, channels=None, scale=None, detrend=None, band=None, step_size=None, crop=None,
                   fade=None, keep_damage=None, window_s=None, crossfade_s=None, damage_exponent: float = 5.0,
                   fmu=None, rest=None) -> PreparedTarget:
    """Prepare a target from a recording (see the module's description for the order of the steps).

    Parameters
    ----------
    source : path, pandas.DataFrame or list of dfid_fmi.daq.Channel
        The recording: a file (format from the suffix), a frame (``time`` column or index), or channels.
    channels : list of str ("NAME" or "NAME=NEWNAME") or dict {name: new}, optional
        The channels to keep, in this order, renamed (default: every channel, names kept).
    scale : dict {name: factor}, optional
        Factors by channel name (the new name or the recorded one).
    detrend : {"mean", "linear"}, optional
    band : (low, high) [Hz] or "LOW:HIGH", optional
        Zero-phase Butterworth band-pass (low 0: low-pass); high must be below the Nyquist frequency.
    step_size : float, optional
        The rig's step [s] (default: the FMU's default step, else the recording's).
    crop : (t0, t1) [s] or "T0:T1", optional
        In the recording's time.
    fade : float, optional
        Raised-cosine fade-in and fade-out length [s].
    rest : dict {name: value}, optional
        The value a channel fades from and to: the rig's rest (an operating point such as a ride
        height; default the channel's mean, zero after ``detrend``).
    keep_damage : float in (0, 1], optional
        Fatigue editing (:func:`fatigue_edit`): the share of every channel's pseudo-damage to keep.
    window_s, crossfade_s, damage_exponent
        Fatigue-editing window, crossfade [s] and Basquin exponent (see :func:`fatigue_edit`).
    fmu : path or bundled model name, optional
        Check the channels are its outputs and the step suits it.

    Raises
    ------
    DfidConfigError, TimeSeriesError, VariableError
        One line naming the option (its keyword as ``field``), the channel or the file.
    """
    import pandas as pd

    cmap = _channel_map(channels)
    opts = _checked_options(detrend=detrend, band=band, crop=crop, fade=fade, step_size=step_size, window_s=window_s,
                            crossfade_s=crossfade_s, damage_exponent=damage_exponent, keep_damage=keep_damage,
                            scale=scale, rest=rest)
    band, crop, fade, step_size, scale, rests = (opts[k] for k in ("band", "crop", "fade", "step_size", "scale", "rest"))
    chans, label, names, raw, factors, units, steps = _read_channels(source, cmap, scale, rests)
    fmu_note = None
    if fmu is not None:
        _, step_size, fmu_note = _fmu_check(fmu, names, step_size)
    if step_size is None:
        from .daq import recording_frame

        recording_frame(chans)                       # one rate, or its one-line error
        step_size = 1.0 / chans[0].rate_hz
    nyq = 0.5 / step_size
    if band is not None and band[1] >= nyq:
        _fail("band", f"upper edge {band[1]:g} Hz is at or above the Nyquist frequency {nyq:g} Hz of the step "
                      f"{step_size:g} s")
    if any(factors[n] != 1.0 for n in names):
        steps.append(("scale", ", ".join(f"{n} x {factors[n]:g}" + (f" (unit {units[n]} kept)" if units[n] else "")
                                         for n in names if factors[n] != 1.0)))
    t, x = _on_one_grid(names, raw, factors, step_size, steps)
    t, x = _cropped(t, x, crop, step_size, steps)
    x = _filtered(x, detrend, band, step_size, steps)
    if fade is not None and 2 * int(round(fade / step_size)) > len(t):
        _fail("fade", f"{fade:g} s at both ends is longer than the record ({len(t) * step_size:g} s)")
    before = np.ascontiguousarray(x)
    x, segs, info, removed = _edited(x, before, t, step_size, opts, steps)
    if fade is not None:
        x = _faded(x, fade, step_size, names, rests, steps)
    if fmu_note:
        steps.append(("FMU check", fmu_note))
    cuts = _cut_table(segs, info["fades"], t, step_size)
    report = _report(before, x, names, raw, factors, units, step_size, segs, info, x.shape[0] / before.shape[0])
    frame = pd.DataFrame(x, columns=names, index=pd.Index(step_size * np.arange(x.shape[0]), name="time"))
    before_df = pd.DataFrame(before, columns=names, index=pd.Index(t, name="time"))
    return PreparedTarget(frame=frame, before=before_df, raw=raw, cuts=cuts, report=report, steps=steps,
                          removed=removed, step_size=step_size, source=label, units=units)


def _checked_options(*, detrend, band, crop, fade, step_size, window_s, crossfade_s, damage_exponent, keep_damage,
                     scale, rest) -> dict:
    """:func:`prepare_target`'s options checked and parsed (an option out of range: its one-line error)."""
    if detrend is not None and detrend not in DETRENDS:
        _fail("detrend", f"must be one of {sorted(DETRENDS)}, got {detrend!r}")
    band = _pair(band, "band", "LOW:HIGH in Hz")
    if band is not None and band[0] < 0:
        _fail("band", f"takes frequencies >= 0 Hz, got {band[0]:g}:{band[1]:g}")
    crop = _pair(crop, "crop", "T0:T1 in seconds")
    fade = None if fade is None else _number(fade, "fade")
    step_size = None if step_size is None else _number(step_size, "step_size")
    window_s = None if window_s is None else _number(window_s, "window_s")
    crossfade_s = None if crossfade_s is None else _number(crossfade_s, "crossfade_s")
    damage_exponent = _number(damage_exponent, "damage_exponent")
    if keep_damage is not None:
        keep_damage = _number(keep_damage, "keep_damage", positive=False)
        if not 0 < keep_damage <= 1:
            _fail("keep_damage", f"is the share of pseudo-damage to keep, in (0, 1], got {keep_damage:g}")
    scale = dict(scale or {})
    for k, v in scale.items():
        scale[k] = _number(v, "scale", positive=False)
    rests = {str(k): _number(v, "rest", positive=False) for k, v in dict(rest or {}).items()}
    return {"band": band, "crop": crop, "fade": fade, "step_size": step_size, "window_s": window_s,
            "crossfade_s": crossfade_s, "damage_exponent": damage_exponent, "keep_damage": keep_damage,
            "scale": scale, "rest": rests}


def _read_channels(source, cmap, scale: dict, rests: dict):
    """``(channels, label, names, raw by name, factors, units, steps)``: the recording's channels, renamed, with the
    scale and rest options checked against them; ``steps`` starts with the "read" step."""
    chans, label = _recording(source, None if cmap is None else list(cmap))
    cmap = cmap or {c.name: c.name for c in chans}
    names = [cmap[c.name] for c in chans]
    raw = {cmap[c.name]: c for c in chans}
    for k in scale:
        if k not in raw and k not in cmap:
            _fail("scale", f"{k}=...: no channel {k!r}; the channels are {names}")
    factors = {n: scale.get(n, scale.get(raw[n].name, 1.0)) for n in names}
    for k in rests:
        if k not in names:
            _fail("rest", f"{k}=...: no target channel {k!r}; the channels are {names}")
    units = {n: raw[n].unit for n in names}
    steps = [("read", f"{label}: {len(chans)} channel(s) " + ", ".join(
        f"{c.name}{' -> ' + cmap[c.name] if cmap[c.name] != c.name else ''} ({c.rate_hz:g} Hz"
        f"{', ' + c.unit if c.unit else ''})" for c in chans))]
    for c in chans:
        if c.samples.size < 2 or not np.all(np.isfinite(c.samples)):
            raise TimeSeriesError(f"{label}: channel {c.name!r} has fewer than 2 samples or NaN/inf values")
    return chans, label, names, raw, factors, units, steps


def _on_one_grid(names, raw, factors, step_size: float, steps: list):
    """``(t, x)``: every channel scaled and resampled to ``step_size`` (polyphase), over the time they share."""
    cols, t0s = [], []
    notes = []
    for n in names:
        c = raw[n]
        up, down = _ratio(c.rate_hz, step_size, c.name)
        cols.append(_resample(c.samples * factors[n], up, down))
        t0s.append(c.t0)
        if up != down:
            notes.append(f"{n} {c.rate_hz:g} Hz x {up}/{down}")
    t0 = max(t0s)
    k = min(t0c + (len(col) - 1) * step_size for t0c, col in zip(t0s, cols)) - t0
    n_rows = int(np.floor(k / step_size + 1e-9)) + 1
    t = t0 + step_size * np.arange(n_rows)
    x = np.empty((n_rows, len(names)))
    for j, (t0c, col) in enumerate(zip(t0s, cols)):
        x[:, j] = col[:n_rows] if abs(t0c - t0) < 1e-9 * max(step_size, 1.0) else \
            np.interp(t, t0c + step_size * np.arange(len(col)), col)
    if notes:
        steps.append(("resample", f"to {step_size:g} s ({1 / step_size:g} Hz), polyphase anti-alias FIR: "
                                  + ", ".join(notes)))
    return t, x


def _cropped(t, x, crop, step_size: float, steps: list):
    """``(t, x)`` within ``crop`` (None: unchanged)."""
    if crop is None:
        return t, x
    if crop[0] < t[0] - 1e-9 or crop[1] > t[-1] + step_size * (1 + 1e-9):
        _fail("crop", f"{crop[0]:g}:{crop[1]:g} s is outside the record, {t[0]:g} to {t[-1]:g} s")
    i0 = int(np.ceil((crop[0] - t[0]) / step_size - 1e-9))
    i1 = int(np.floor((crop[1] - t[0]) / step_size + 1e-9))
    if i1 - i0 < 2:
        _fail("crop", f"{crop[0]:g}:{crop[1]:g} s holds fewer than 2 samples at the step {step_size:g} s")
    t, x = t[i0:i1], x[i0:i1]
    steps.append(("crop", f"{crop[0]:g} to {crop[1]:g} s ({len(t)} samples)"))
    return t, x


def _filtered(x, detrend, band, step_size: float, steps: list):
    """``x`` detrended and band-filtered as asked."""
    if detrend is not None:
        from scipy.signal import detrend as _detrend

        x = _detrend(x, axis=0, type=DETRENDS[detrend])
        steps.append(("detrend", "mean removed" if detrend == "mean" else "linear drift (and mean) removed"))
    if band is not None:
        x = _band_filter(x, band, step_size)
        steps.append(("band", f"{band[0]:g} to {band[1]:g} Hz, Butterworth order {BAND_ORDER} forward and "
                              "backward (zero phase)" if band[0] > 0 else
                      f"low-pass {band[1]:g} Hz, Butterworth order {BAND_ORDER} forward and backward (zero phase)"))
    return x


def _edited(x, before, t, step_size: float, opts: dict, steps: list):
    """``(x, segments, info, removed intervals)``: the fatigue edit of ``before`` (``x`` contiguous) when
    ``keep_damage`` asks for one, else ``x`` whole."""
    segs, info, removed = [[0, len(t)]], {"fades": [0]}, []
    keep_damage, damage_exponent, band = opts["keep_damage"], opts["damage_exponent"], opts["band"]
    if keep_damage is None:
        return x, segs, info, removed
    x, segs, info = fatigue_edit(before, step_size, keep_damage, window_s=opts["window_s"],
                                 crossfade_s=opts["crossfade_s"], damage_exponent=damage_exponent,
                                 low_hz=band[0] if band is not None and band[0] > 0 else None)
    prev = 0
    for s, e in segs:
        if s > prev:
            removed.append((float(t[prev]), float(t[s - 1] + step_size)))
        prev = e
    if prev < len(t):
        removed.append((float(t[prev]), float(t[-1] + step_size)))
    steps.append(("fatigue edit", f"keep {100 * keep_damage:g} % of every channel's pseudo-damage (rainflow, "
                                  f"exponent {damage_exponent:g}): windows of {info['window'] * step_size:g} s, "
                                  f"{info['kept_windows']} of {info['windows']} kept in {len(segs)} segment(s), "
                                  f"joined with {info['crossfade'] * step_size:g} s raised-cosine crossfades"
                                  + ("; nothing cut: no selection short of every window keeps that share "
                                     "(cycles longer than a window carry the damage: try a longer --window)"
                                     if info.get("kept_all") else "")))
    return x, segs, info, removed


def _faded(x, fade: float, step_size: float, names, rests: dict, steps: list):
    """``x`` with raised-cosine fades of ``fade`` [s] from each channel's rest value and back to it."""
    n = int(round(fade / step_size))
    if 2 * n > x.shape[0]:
        _fail("fade", f"{fade:g} s at both ends is longer than the edited record ({x.shape[0] * step_size:g} s)")
    w = _raised_cosine(n)[:, None]
    x = np.array(x)
    rest = np.array([rests.get(nm, mean) for nm, mean in zip(names, x.mean(axis=0))])
    x[:n] = rest + w * (x[:n] - rest)
    x[x.shape[0] - n:] = rest + w[::-1] * (x[x.shape[0] - n:] - rest)
    steps.append(("fade", f"{fade:g} s raised cosine from the rest value at the start and back to it at the "
                          "end: " + ", ".join(f"{nm} {r:g}" + ("" if nm in rests else " (its mean)")
                                              for nm, r in zip(names, rest))))
    return x
