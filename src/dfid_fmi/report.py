"""Report helpers: Markdown tables without extra dependencies."""

from __future__ import annotations

import math

__all__ = ["markdown_table"]


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        return f"{v:.4g}" if abs(v) < 1e-3 and v != 0 else f"{v:.2f}".rstrip("0").rstrip(".") if abs(v) < 1e6 else f"{v:.4g}"
    return str(v).replace("|", "\\|")


def markdown_table(df, index: bool = False, headers=None, formatter=None) -> str:
    """A pandas DataFrame as a GitHub Markdown table (numbers right-aligned)."""
    import pandas as pd

    data = df.reset_index() if index else df
    heads = list(headers) if headers is not None else [str(c) for c in data.columns]
    fmt = formatter or _fmt
    rows = [[fmt(v) for v in rec] for rec in data.itertuples(index=False, name=None)]
    align = ["---:" if pd.api.types.is_numeric_dtype(data[c]) else "---" for c in data.columns]
    lines = ["| " + " | ".join(heads) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- HTML reports
#
# One self-contained page per run folder (figures embedded as PNG), drawn from the folder's files
# only: log.csv (one row per test), target.csv, response.csv and drive.csv (the best test),
# model.npz, run.json (the run's specification: plant, target, law, drive limits) and summary.json.
# A campaign's page holds its results table and links to one such page per case.

#: PSD tolerance band [dB] around the target's PSD when summary.json gives none
DEFAULT_PSD_TOLERANCE_DB = 1.5
#: every figure of a run page, by its ``data-kind`` (per channel ones end in ``-<channel>``)
FIGURE_KINDS = ("nee", "metrics", "time", "psd", "drive", "model")

_METRIC = __import__("re").compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)\[(?P<channel>[^\]]+)\]$")
#: label and unit of the log's known per-channel metrics (others are drawn under their own name)
_METRIC_LABELS = {
    "rms_error_pct": ("RMS error", "%"), "peak_error_pct": ("peak error", "% of target peak"),
    "max_abs_error": ("max |error|", "output's unit"), "rms_error": ("RMS error", "output's unit"),
    "trac": ("TRAC", "1 = target's shape"), "damage_ratio": ("pseudo-damage ratio", "response / target"),
    "psd_error_db": ("worst third-octave PSD error", "dB"), "psd_worst_hz": ("band of the worst PSD error", "Hz"),
    "drive_rms": ("drive RMS", "input's unit"), "drive_peak": ("drive peak", "input's unit"),
    "clipped": ("share of samples clipped", "fraction"), "clip_rms": ("RMS removed by clipping", "input's unit"),
}
#: reference value drawn on a metric's panel
_METRIC_REFERENCE = {"trac": 1.0, "damage_ratio": 1.0, "psd_error_db": 0.0}

_CSS = """*{box-sizing:border-box}
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;padding:1em 2em;max-width:1200px;
line-height:1.4;color:#222}
h1{font-size:1.6em;margin:0.3em 0}h2{border-bottom:1px solid #ccc;margin-top:1.6em}
h1,h2,h3,p,li,figcaption{overflow-wrap:anywhere}
.context{font-size:1.05em;color:#444;margin:0 0 1em}
.scroll{overflow-x:auto;max-width:100%;margin:0.5em 0 1em}
.scroll.tall{max-height:32em;overflow-y:auto}
table{border-collapse:collapse;font-size:13px}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:right;white-space:nowrap}
th{background:#eee;position:sticky;top:0}
td.text{text-align:left}
tr.best td{background:#eef6ee}
figure{margin:1em 0}figcaption{font-size:13px;color:#555;margin-top:0.3em}
img{max-width:100%;height:auto;display:block}
.err{color:#a00;overflow-wrap:anywhere}.ok{color:#060}.bad{color:#a00}
nav a{margin-right:1em}"""


def _esc(v) -> str:
    import html

    return html.escape(str(v), quote=True)


def _png(fig, kind: str = "", caption: str = "") -> str:
    """A figure as an embedded PNG in a <figure> (closed afterwards); ``kind`` goes into data-kind."""
    import base64
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    alt = caption or kind or "figure"
    cap = f"<figcaption>{_esc(caption)}</figcaption>" if caption else ""
    return (f"<figure data-kind='{_esc(kind)}'><img alt='{_esc(alt)}' "
            f"src='data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}'/>{cap}</figure>")


def _html_table(df, index=False, links=None, best=None, tall=False) -> str:
    """A DataFrame as an HTML table in a horizontally scrollable div. ``links``: {column: [href per row]}
    (None for no link); ``best``: the row number to highlight."""
    data = df.reset_index() if index else df
    links = links or {}
    head = "".join(f"<th>{_esc(c)}</th>" for c in data.columns)
    rows = []
    for i, rec in enumerate(data.itertuples(index=False, name=None)):
        cells = []
        for col, v in zip(data.columns, rec):
            text = _esc(_cell_text(v))
            href = links.get(col, [None] * len(data))[i]
            if href:
                text = f"<a href='{_esc(href)}'>{text}</a>"
            numeric = isinstance(v, (int, float)) and not isinstance(v, bool)
            cells.append(f"<td>{text}</td>" if numeric else f"<td class='text'>{text}</td>")
        cls = " class='best'" if best is not None and i == best else ""
        rows.append(f"<tr{cls}>" + "".join(cells) + "</tr>")
    return (f"<div class='scroll{' tall' if tall else ''}'><table><thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table></div>")


def _cell_text(v) -> str:
    """A table cell: floats to 4 significant digits (small errors must not read as 0), NaN empty."""
    import math

    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.4g}"
    return "" if v is None else str(v)


def _read_json(path) -> dict:
    import json

    try:
        return json.loads(path.read_text()) if path.is_file() else {}
    except (OSError, ValueError):
        return {}


def _basename(path) -> str:
    return str(path).replace("\\", "/").rstrip("/").rsplit("/", 1)[-1]


class _Run:
    """What a run folder holds, read once: log, signals, model, specification, summary."""

    def __init__(self, folder, row=None):
        from pathlib import Path

        import numpy as np
        import pandas as pd

        self.folder = folder = Path(folder)
        self.log = pd.read_csv(folder / "log.csv").replace([np.inf, -np.inf], np.nan)
        self.resp = pd.read_csv(folder / "response.csv")
        self.drive = pd.read_csv(folder / "drive.csv")
        self.tgt = pd.read_csv(folder / "target.csv") if (folder / "target.csv").is_file() else None
        self.summary = _read_json(folder / "summary.json")
        self.spec = _read_json(folder / "run.json").get("spec", {}) or {}
        self.t = self.resp["time"].to_numpy()
        self.step = float(np.median(np.diff(self.t))) if len(self.t) > 1 else 1.0
        self.fs = 1.0 / self.step
        self.outputs = [c for c in self.resp.columns if c != "time"]
        self.inputs = [c for c in self.drive.columns if c != "time"]
        plant = self.spec.get("plant", {}) or {}
        self.limits = plant.get("limits") or {}
        fmu = _basename(plant.get("fmu") or self.summary.get("fmu") or "") or "plant"
        target = self.spec.get("target", {}) or {}
        tname = (_basename(target["file"]) if target.get("file")
                 else f"preset {target['preset']}" if target.get("preset") else "target.csv")
        from .runner import summary_law

        method = summary_law(self.summary) or (self.spec.get("law") or {}).get("name") or "?"
        if row is not None:     # a campaign case: the campaign's names of plant, target and method
            fmu = f"{row['plant']} ({fmu})"
            tname = f"{row['target']} ({tname})"
            if str(row.get("method", method)) != str(method):
                method = f"{row['method']} ({method})"
        self.plant, self.target_name, self.method = fmu, tname, method
        self.title = f"plant {fmu} · target {tname} · method {method}"
        thr = self.summary.get("threshold_db", (self.spec.get("stop") or {}).get("threshold_db"))
        self.threshold = _default_threshold_db() if thr is None else float(thr)
        self.best = self.summary.get("best_iteration")

    def model(self):
        from .identify import LinearModel

        path = self.folder / "model.npz"
        if not path.is_file():
            return None
        try:
            return LinearModel.load(path)
        except Exception:           # noqa: BLE001 - a model the report cannot read is left out, not fatal
            return None

    def metrics(self) -> dict:
        """{metric name: [channels]} of the log's ``name[channel]`` columns, in the log's order."""
        out = {}
        for col in self.log.columns:
            m = _METRIC.match(col)
            if m:
                out.setdefault(m["name"], []).append(m["channel"])
        return out

    def limit(self, kind: str, channel: str):
        v = self.limits.get(kind)
        if isinstance(v, dict):
            v = v.get(channel)
        return float(v) if isinstance(v, (int, float)) else None

    def psd_tolerance_db(self) -> float:
        """The PSD tolerance: summary.json's ``psd_tolerance_db``, or the bound of its acceptance
        rule's PSD criterion, else ±1.5 dB."""
        v = self.summary.get("psd_tolerance_db")
        if isinstance(v, (int, float)):
            return abs(float(v))
        acc = self.summary.get("acceptance")
        if isinstance(acc, dict) and acc.get("rule"):
            from .iterate.acceptance import AcceptRule

            for name, _, bounds in AcceptRule(acc["rule"]).criteria:
                if name == "psd_db":
                    return abs(bounds[0])
        return DEFAULT_PSD_TOLERANCE_DB


def _welch(x, fs):
    import numpy as np
    from scipy import signal

    x = np.asarray(x, dtype=float)
    n = len(x)
    nper = int(min(n, 8192, max(256, 2 ** int(np.floor(np.log2(max(n // 2, 1)))))))
    return signal.welch(x, fs=fs, nperseg=nper, noverlap=nper // 2)


def _band_edges(f, p, fs, nyq_share=1.0):
    """(f_lo, f_hi) to draw a spectrum over: from the first Welch bin to 1.5x the frequency below which
    99.9 % of the energy lies (at most fs/2)."""
    import numpy as np

    f_lo = f[1] if len(f) > 1 else 1e-2
    c = np.cumsum(p)
    if c[-1] <= 0:
        return f_lo, fs / 2
    f99 = f[min(int(np.searchsorted(c, 0.999 * c[-1])), len(f) - 1)]
    return f_lo, float(min(fs / 2 * nyq_share, max(1.5 * f99, 4 * f_lo)))


def _legend_outside(ax, **kw):
    """Legend to the right of the axes, so that it never covers data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **kw)


def _style(ax):
    """Grid; plain numbers (1, 2, 5, 10 ...) instead of powers of ten on a logarithmic frequency axis."""
    from matplotlib import ticker

    ax.grid(True, alpha=0.3, which="major")
    ax.grid(True, alpha=0.12, which="minor")
    if ax.get_xscale() == "log":
        ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(ticker.FuncFormatter(
            lambda v, _: f"{v:g}" if f"{v:.1g}"[0] in "25" else ""))


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ---- the figures of one run


def _fig_nee(run: _Run) -> str:
    import numpy as np

    plt = _mpl()
    log = run.log
    fig, ax = plt.subplots(figsize=(11, 3.8), constrained_layout=True)
    ax.plot(log["iteration"], log["nee_db"], "o-", ms=4, label="NEE")
    if "nee_dyn_db" in log:
        ax.plot(log["iteration"], log["nee_dyn_db"], "s-", ms=3, label="NEE, target mean removed")
    ax.axhline(run.threshold, color="r", ls="--", lw=1, label=f"threshold {run.threshold:g} dB")
    ax.annotate(f"threshold {run.threshold:g} dB".replace("-", "−"), xy=(0.0, run.threshold),
                xycoords=("axes fraction", "data"), xytext=(4, 3), textcoords="offset points", color="r",
                fontsize=8, va="bottom")
    if run.best is not None and run.best in set(log["iteration"]):
        b = log[log["iteration"] == run.best].iloc[0]
        ax.plot([run.best], [b["nee_dyn_db" if "nee_dyn_db" in log else "nee_db"]], "*", color="gold",
                mec="k", ms=13, label=f"best test ({run.best})", zorder=5)
    if "event" in log:
        ev = log[log["event"].notna() & ~log["event"].astype(str).isin(["", "initial", "nan"])]
        if len(ev):
            ax.plot(ev["iteration"], ev["nee_db"], "x", color="k", ms=8, mew=1.5, label="event (see table)")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_xlabel("iteration (physical test)")
    ax.set_ylabel("NEE [dB]")
    ax.set_title(f"Normalized error energy per iteration\n{run.title}", fontsize=10)
    _style(ax)
    _legend_outside(ax)
    del np
    return _png(fig, "nee", "NEE = 10·log10(error energy / target energy) of every test; the run stops "
                "below the threshold line.")


def _fig_metrics(run: _Run, skip=("drive_rms", "drive_peak")) -> str:
    """Every ``name[channel]`` metric of the log per iteration, one panel per metric, one line per channel."""
    import numpy as np

    plt = _mpl()
    metrics = {k: v for k, v in run.metrics().items() if k not in skip}
    if not metrics:
        return ""
    tol = run.psd_tolerance_db()
    n = len(metrics)
    ncols = 2 if n > 1 else 1
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(11, 2.5 * nrows + 0.9), constrained_layout=True,
                             squeeze=False, sharex=True)
    channels = list(dict.fromkeys(c for chans in metrics.values() for c in chans))
    colors = {c: f"C{i % 10}" for i, c in enumerate(channels)}
    it = run.log["iteration"]
    for ax, (name, chans) in zip(axes.ravel(), metrics.items()):
        label, unit = _METRIC_LABELS.get(name, (name, ""))
        for c in chans:
            ax.plot(it, run.log[f"{name}[{c}]"], "o-", ms=3, lw=1, color=colors[c], label=c)
        if name in _METRIC_REFERENCE:
            ax.axhline(_METRIC_REFERENCE[name], color="0.4", lw=0.8, ls=":")
        if name == "psd_error_db":
            ax.axhspan(-tol, tol, color="g", alpha=0.12, lw=0)
        ax.set_title(f"{label} ({name})", fontsize=9)
        ax.set_ylabel(unit or name, fontsize=8)
        _style(ax)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("iteration")
        ax.xaxis.get_major_locator().set_params(integer=True)
    if n % ncols and nrows > 1:       # the last row's empty slot: label the x axis above it
        axes[-2, -1].tick_params(labelbottom=True)
        axes[-2, -1].set_xlabel("iteration")
    handles = [plt.Line2D([], [], color=colors[c], marker="o", ms=3, label=c) for c in channels]
    fig.legend(handles=handles, loc="outside upper right", ncol=min(len(channels), 6), fontsize=8,
               title="channel", title_fontsize=8)
    fig.suptitle(f"Acceptance metrics per iteration\n{run.title}", fontsize=10)
    return _png(fig, "metrics", "Every per-channel column of log.csv (name[channel]); dotted lines: the ideal "
                f"value; green band: the PSD tolerance ±{tol:g} dB.")


def _fig_time(run: _Run, c: str) -> str:
    import numpy as np

    plt = _mpl()
    t = run.t
    y = run.resp[c].to_numpy()
    d = run.tgt[c].to_numpy() if run.tgt is not None and c in run.tgt else None
    rows = 3 if d is not None else 1
    fig, ax = plt.subplots(rows, 1, figsize=(11, 2.6 * rows + 0.6), constrained_layout=True, squeeze=False)
    ax = ax[:, 0]
    if d is not None:
        ax[0].plot(t, d, "k", lw=0.9, label="target")
    ax[0].plot(t, y, color="C1", lw=0.7, alpha=0.9, label="response (best test)")
    ax[0].set_title("(a) target and response", fontsize=9, loc="left")
    ax[0].set_ylabel(c)
    if d is not None:
        e = d - y
        ax[1].plot(t, e, color="C3", lw=0.7, label="error = target − response")
        ax[1].axhline(0, color="0.5", lw=0.6)
        k = int(np.nanargmax(np.abs(e)))
        ax[1].plot([t[k]], [e[k]], "o", mfc="none", mec="k", ms=8, label=f"max |error| at {t[k]:.2f} s")
        ax[1].set_title("(b) error on its own axis", fontsize=9, loc="left")
        ax[1].set_ylabel(f"error {c}")
        half = max(0.5, min(1.0, 0.1 * (t[-1] - t[0])))
        a, b = max(t[0], t[k] - half), min(t[-1], t[k] + half)
        sel = (t >= a) & (t <= b)
        ax[2].plot(t[sel], d[sel], "k", lw=1.2, label="target")
        ax[2].plot(t[sel], y[sel], color="C1", lw=1.0, ls="--", label="response")
        ax[2].set_title(f"(c) zoom {a:.2f}–{b:.2f} s around the largest error", fontsize=9, loc="left")
        ax[2].set_ylabel(c)
        for a_ in ax[:2]:
            a_.axvspan(a, b, color="0.85", alpha=0.5, lw=0)
    for a_ in ax:
        a_.set_xlabel("time [s]")
        _style(a_)
        _legend_outside(a_)
    fig.suptitle(f"Output {c}: time history\n{run.title}", fontsize=10)
    return _png(fig, f"time-{c}", f"Output {c}: the target and the best test's response (response.csv), their "
                "difference, and one window around the largest error (grey in (a) and (b)).")


def _fig_psd(run: _Run, c: str) -> str:
    import numpy as np

    plt = _mpl()
    d = run.tgt[c].to_numpy()
    y = run.resp[c].to_numpy()
    tol = run.psd_tolerance_db()
    f, pd_ = _welch(d, run.fs)
    _, py = _welch(y, run.fs)
    _, pe = _welch(d - y, run.fs)
    f_lo, f_hi = _band_edges(f, pd_, run.fs)
    fig, ax = plt.subplots(2, 1, figsize=(11, 6.2), constrained_layout=True)
    sel = (f >= f_lo) & (f <= f_hi)
    g = 10 ** (tol / 10)
    ax[0].fill_between(f[sel], pd_[sel] / g, pd_[sel] * g, color="g", alpha=0.18, lw=0,
                       label=f"tolerance ±{tol:g} dB")
    ax[0].loglog(f[sel], pd_[sel], "k", lw=1.1, label="target")
    ax[0].loglog(f[sel], py[sel], color="C1", lw=0.9, ls="--", label="response")
    ax[0].loglog(f[sel], pe[sel], color="C3", lw=0.7, alpha=0.7, label="error")
    top = np.nanmax(np.r_[pd_[sel], py[sel]]) if sel.any() else 1.0
    if top > 0:
        ax[0].set_ylim(top * 1e-6, top * 3)
    ax[0].set_ylabel(f"PSD [({c})²/Hz]")
    ax[0].set_title(f"(a) Welch PSD, fs = {run.fs:g} Hz, {len(f) * 2 - 2}-sample Hann segments, 50 % overlap",
                    fontsize=9, loc="left")
    from .metrics import BAND_FLOOR, band_psd, psd_bands_for

    bands = psd_bands_for(d, run.fs)
    pdb, pyb = band_psd(d, run.fs, bands)[:, 0], band_psd(y, run.fs, bands)[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):       # the bands the metric judges (log.csv)
        db = np.where(pdb > BAND_FLOOR * np.nanmax(pdb), 10 * np.log10(pyb / pdb), np.nan)
    ax[1].axhspan(-tol, tol, color="g", alpha=0.18, lw=0, label=f"tolerance ±{tol:g} dB")
    ax[1].semilogx(bands[:, 1], db, "o-", color="C0", ms=4, label="response / target, third-octave bands")
    ok = np.isfinite(db)
    if ok.any():
        w = int(np.nanargmax(np.where(ok, np.abs(db), -1)))
        ax[1].plot([bands[w, 1]], [db[w]], "o", mfc="none", mec="r", ms=11, mew=1.5,
                   label=f"worst band {bands[w, 1]:.3g} Hz: {db[w]:+.2f} dB")
    ax[1].set_title("(b) PSD error per third-octave band over the target's energy band", fontsize=9, loc="left")
    ax[1].axhline(0, color="0.4", lw=0.7)
    ax[1].set_xlim(f_lo, f_hi)
    ax[0].set_xlim(f_lo, f_hi)
    ax[1].set_ylabel("PSD error [dB]")
    for a in ax:
        a.set_xlabel("frequency [Hz]")
        _style(a)
        _legend_outside(a)
    fig.suptitle(f"Output {c}: PSD of target and response\n{run.title}", fontsize=10)
    return _png(fig, f"psd-{c}", f"Output {c}: PSD of target and best response with the ±{tol:g} dB tolerance "
                "band around the target's PSD; (b) the response/target ratio per band.")


def _fig_drive(run: _Run, u: str) -> str:
    import numpy as np

    plt = _mpl()
    x = run.drive[u].to_numpy()
    t = run.drive["time"].to_numpy()
    amp, rms = run.limit("amplitude", u), run.limit("rms", u)
    rate = run.limit("rate", u)
    fig, ax = plt.subplots(3, 1, figsize=(11, 8.2), constrained_layout=True)
    ax[0].plot(t, x, color="C0", lw=0.7, label="best drive (drive.csv)")
    if amp is not None:
        ax[0].axhline(amp, color="r", ls="--", lw=1, label=f"amplitude limit ±{amp:g}")
        ax[0].axhline(-amp, color="r", ls="--", lw=1)
    ax[0].set_xlabel("time [s]")
    ax[0].set_ylabel(u)
    best = f" (iteration {run.best})" if run.best is not None else ""
    ax[0].set_title(f"(a) best drive{best}", fontsize=9, loc="left")
    f, p = _welch(x, run.fs)
    f_lo, f_hi = _band_edges(f, p, run.fs)
    sel = (f >= f_lo) & (f <= f_hi)
    ax[1].loglog(f[sel], p[sel], color="C0", lw=0.9, label="best drive")
    if sel.any() and np.nanmax(p[sel]) > 0:
        ax[1].set_ylim(np.nanmax(p[sel]) * 1e-7, np.nanmax(p[sel]) * 3)
    ax[1].set_xlim(f_lo, f_hi)
    ax[1].set_xlabel("frequency [Hz]")
    ax[1].set_ylabel(f"PSD [({u})²/Hz]")
    ax[1].set_title("(b) Welch PSD of the best drive", fontsize=9, loc="left")
    it = run.log["iteration"]
    for name, style, lim, lname in (("drive_peak", "o-", amp, "amplitude"), ("drive_rms", "s-", rms, "rms")):
        col = f"{name}[{u}]"
        if col in run.log:
            line, = ax[2].plot(it, run.log[col], style, ms=3, label=_METRIC_LABELS[name][0])
            if lim is not None:
                ax[2].axhline(lim, color=line.get_color(), ls="--", lw=1, label=f"{lname} limit {lim:g}")
    ax[2].set_xlabel("iteration")
    ax[2].xaxis.get_major_locator().set_params(integer=True)
    ax[2].set_ylabel(u)
    lim_txt = ", ".join(f"{k} {_cell(v) if isinstance(v, dict) else format(v, 'g')}" for k, v in run.limits.items()) if run.limits else "none given in run.json"
    ax[2].set_title(f"(c) drive peak and RMS per iteration; limits: {lim_txt}", fontsize=9, loc="left")
    if rate is not None:
        ax[2].text(0.99, 0.03, f"rate limit {rate:g}/s (not in the log)", transform=ax[2].transAxes,
                   ha="right", fontsize=8, color="0.3")
    for a in ax:
        _style(a)
        _legend_outside(a)
    fig.suptitle(f"Input {u}: drive\n{run.title}", fontsize=10)
    return _png(fig, f"drive-{u}", f"Input {u}: the best drive, its PSD, and its peak and RMS per iteration from "
                "log.csv, against the drive limits of run.json (spec.plant.limits).")


def _fig_model(run: _Run) -> str:
    import numpy as np

    plt = _mpl()
    model = run.model()
    if model is None:
        return "<p>No model in this folder (model.npz missing or unreadable).</p>"
    if getattr(model, "frf", None) is not None and getattr(model, "frequencies_hz", None) is not None:
        f, H = np.asarray(model.frequencies_hz), np.asarray(model.frf)
    else:
        f, H = model.frequency_response()
    coh = getattr(model, "coherence", None)
    rows = 3 if coh is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(11, 2.6 * rows + 0.8), constrained_layout=True, sharex=True)
    band = (getattr(model, "info", {}) or {}).get("band_hz")
    f_hi = float(band[1]) if band and band[1] else f[-1]
    f_hi = min(f_hi, f[-1])
    f_lo = f[1] if len(f) > 1 else 1e-2
    sel = (f >= f_lo) & (f <= f_hi)
    outs = list(getattr(model, "outputs", None) or run.outputs)
    ins = list(getattr(model, "inputs", None) or run.inputs)
    for i in range(H.shape[1]):
        for j in range(H.shape[2]):
            name = f"{outs[i] if i < len(outs) else i} / {ins[j] if j < len(ins) else j}"
            h = H[sel, i, j]
            with np.errstate(divide="ignore"):
                ax[0].semilogx(f[sel], 20 * np.log10(np.abs(h)), lw=0.9, label=name)
            ph = np.degrees(np.angle(h))
            ph[1:][np.abs(np.diff(ph)) > 180] = np.nan       # no vertical line where the phase wraps
            ax[1].semilogx(f[sel], ph, lw=0.9, label=name)
            if coh is not None:
                cc = np.asarray(coh)
                cc = cc[sel, i, j] if cc.ndim == 3 else cc[sel, i] if cc.ndim == 2 else cc[sel]
                ax[2].semilogx(f[sel], cc, lw=0.9, label=name)
    ax[0].set_ylabel("|H| [dB]")
    ax[0].set_title("(a) magnitude, 20·log10 |output / input|", fontsize=9, loc="left")
    ax[1].set_ylabel("phase [°]")
    ax[1].set_title("(b) phase", fontsize=9, loc="left")
    ax[1].set_ylim(-190, 190)
    ax[1].set_yticks([-180, -90, 0, 90, 180])
    if coh is not None:
        ax[2].set_ylabel("coherence [–]")
        ax[2].set_ylim(0, 1.05)
        ax[2].set_title("(c) coherence", fontsize=9, loc="left")
    ax[-1].set_xlabel("frequency [Hz]" + (f" (the identification band, {band[0]:g}–{band[1]:g} Hz)" if band else ""))
    ax[-1].set_xlim(f_lo, f_hi)
    for a in ax:
        _style(a)
        _legend_outside(a)
    method = getattr(model, "method", "?")
    fig.suptitle(f"Model FRF ({method} model, {getattr(model, 'n_taps', '?')} taps)\n{run.title}", fontsize=10)
    note = "" if coh is not None else f" The {method} model stores no coherence."
    return _png(fig, "model", f"The model the law ran on (model.npz): FRF magnitude and phase per output/input "
                f"pair{', and the coherence of its estimate' if coh is not None else ''}.{note}")


def _summary_parts(run: _Run) -> list:
    import pandas as pd

    s = run.summary
    parts = [f"<p class='context'>{_esc(run.title)}</p>"]
    if s:
        status = s.get("status", "?")
        cls = "ok" if status == "converged" else "bad"
        facts = [f"status <b class='{cls}'>{_esc(status)}</b>"]
        for key, label in (("iterations_played", "tests played"), ("iterations_to_threshold", "tests to threshold"),
                           ("best_iteration", "best test"), ("best_nee_db", "best NEE"),
                           ("best_nee_dyn_db", "best NEE (mean removed)")):
            if s.get(key) is not None:
                v = s[key]
                facts.append(f"{label} <b>{_esc(_fmt(v))}{' dB' if key.endswith('_db') else ''}</b>")
        parts.append("<p>" + " · ".join(facts) + "</p>")
        if s.get("error"):
            parts.append(f"<p class='err'>{_esc(s['error'])}</p>")
        flat = {k: v for k, v in s.items() if not isinstance(v, (dict, list))}
        parts.append("<h2>Summary</h2>" + _html_table(pd.DataFrame([flat])))
        for key in ("law", "model"):
            if isinstance(s.get(key), dict):
                d = {k: _cell(v) for k, v in s[key].items()}
                parts.append(f"<h3>{_esc(key)}</h3>" + _html_table(pd.DataFrame([d])))
    parts += _acceptance_parts(s.get("acceptance"))
    return parts


def _cell(v):
    """A nested value (list, dict) as short text for a table cell; scalars as they are."""
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt(x) if isinstance(x, float) else _cell(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) if isinstance(x, float) else str(_cell(x)) for x in v) + "]"
    return v


def _acceptance_parts(acc) -> list:
    """summary.json's acceptance verdict (:func:`dfid_fmi.runner.execute`): the rule, and per criterion and
    channel the value and whether it passes."""
    import pandas as pd

    if not acc:
        return []
    rows = [{"criterion": crit, "channel": ch, "value": f"{v['value']:.4g}", "accepted": "yes" if v["accepted"] else "NO"}
            for crit, chans in acc.get("criteria", {}).items() for ch, v in chans.items()]
    verdict = "accepted" if acc.get("accepted") else f"not accepted — {acc.get('binding', '')}"
    return ["<h2>Acceptance</h2>",
            f"<p>rule <code>{_esc(acc.get('rule', ''))}</code> ({_esc(acc.get('mode', ''))} "
            f"of the NEE threshold), best test: <b>{_esc(verdict)}</b></p>", _html_table(pd.DataFrame(rows))]


def _run_page(run: _Run) -> list:
    """Sections of a run page: summary, convergence, metrics, per-output signals, drive, model, log."""
    parts = _summary_parts(run)
    nav = ["convergence", "outputs", "drive", "model", "iterations"]
    parts.insert(1, "<nav>" + "".join(f"<a href='#{n}'>{n}</a>" for n in nav) + "</nav>")
    parts += ["<h2 id='convergence'>Convergence</h2>", _fig_nee(run), _fig_metrics(run)]
    parts.append("<h2 id='outputs'>Outputs</h2>")
    for c in run.outputs:
        parts.append(f"<h3>{_esc(c)}</h3>")
        parts.append(_fig_time(run, c))
        if run.tgt is not None and c in run.tgt:
            parts.append(_fig_psd(run, c))
    parts.append("<h2 id='drive'>Drive</h2>")
    parts += [_fig_drive(run, u) for u in run.inputs]
    parts += ["<h2 id='model'>Model</h2>", _fig_model(run)]
    best = None
    if run.best is not None:
        hit = run.log.index[run.log["iteration"] == run.best]
        best = int(hit[0]) if len(hit) else None
    parts += ["<h2 id='iterations'>Iterations</h2>",
              "<p>log.csv, one row per test" + (" (the best test highlighted)" if best is not None else "") + ".</p>",
              _html_table(run.log, best=best, tall=True)]
    return parts


# ---- pages


def _page(title: str, parts) -> str:
    return "\n".join([f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
                      f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
                      f"<title>{_esc(title)}</title><style>{_CSS}</style></head><body>",
                      f"<h1>{_esc(title)}</h1>", *parts, "</body></html>"])


def write_html_report(folder, out_path=None, *, progress: bool = False):
    """Self-contained HTML report of a campaign folder (``results.csv`` + ``cases/``) or of a single
    run folder (``log.csv``, ``drive.csv``, ``response.csv``); figures embedded. A campaign's page links
    one page per case, written to ``cases/<case>/report.html``. Returns the page's path.

    ``progress``: print a line to stderr per case page written (case i of n, its name, seconds) and the
    total: a case page draws five or more figures, about a second each, so a large campaign takes minutes."""
    from pathlib import Path

    from .errors import RunFolderError
    from .runfolder import RunFolder

    _mpl()
    folder = Path(folder)
    if not folder.is_dir():
        raise RunFolderError(f"report folder not found: {folder}", field="folder")
    import contextlib

    from .lock import lock_folder

    with contextlib.ExitStack() as stack:       # read locks: no process writes the folder or a case meanwhile
        for run_dir in [folder, *sorted(p.parent for p in folder.glob("cases/*/state.json"))]:
            stack.enter_context(lock_folder(run_dir, shared=True))
        return _write_report(folder, out_path, progress)


def _write_report(folder, out_path, progress):
    from pathlib import Path

    from .errors import RunFolderError
    from .runfolder import RunFolder

    # refuse a folder whose files come from different runs (a leftover of another run, a half-finished rerun)
    for run_dir in [folder, *sorted(p.parent for p in folder.glob("cases/*/state.json"))]:
        RunFolder(run_dir).check_consistent()
    out_path = Path(out_path) if out_path else folder / "report.html"
    if (folder / "results.csv").is_file():
        text = _page(f"dfid campaign report: {folder.name}", _campaign_parts(folder, out_path, progress))
    elif (folder / "log.csv").is_file():
        text = _page(f"dfid report: {folder.name}", _run_page(_Run(folder)))
    else:
        raise RunFolderError(f"{folder} holds neither a campaign (results.csv) nor a run (log.csv)", field="folder")
    _write_atomic(out_path, text)
    return out_path


def _write_atomic(path, text: str) -> None:
    from .files import atomic_write

    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _campaign_parts(folder, out_path, progress: bool = False) -> list:
    """Results table (a link per case to its own page), iterations pivot and NEE histories of a campaign."""
    import sys
    import time

    import pandas as pd

    res = pd.read_csv(folder / "results.csv")
    toml = _campaign_toml(folder)
    name = toml.get("campaign", {}).get("name")
    parts = [f"<p class='context'>campaign {_esc(name or folder.name)}: {len(res)} case(s): "
             + ", ".join(f"{n} {_esc(s)}" for s, n in res["status"].value_counts().items()) + "</p>"]
    links, errors = [], []
    t_start = time.perf_counter()
    for i, (_, row) in enumerate(res.iterrows(), start=1):
        sub = folder / str(row["folder"])
        href = None
        if row["status"] != "failed" and (sub / "log.csv").is_file():
            t0 = time.perf_counter()
            page = sub / "report.html"
            case_run = _Run(sub, row)
            _write_atomic(page, _page(f"dfid report: {row['case']}",
                                      [f"<p><a href='{_esc(_rel(out_path, page))}'>"
                                       "← campaign report</a></p>", *_run_page(case_run)]))
            href = _rel(page, out_path)
            if progress:
                print(f"report: case {i}/{len(res)} {row['case']}: {page} ({time.perf_counter() - t0:.1f} s)",
                      file=sys.stderr, flush=True)
        elif progress:
            print(f"report: case {i}/{len(res)} {row['case']}: no page ({row['status']})", file=sys.stderr, flush=True)
        else:
            summ = _read_json(sub / "summary.json")
            errors.append((row["case"], summ.get("error") or row.get("error") or "no log"))
        links.append(href)
    show = [c for c in ("case", "plant", "target", "method", "law", "status", "iterations_to_threshold",
                        "iterations_played", "best_nee_db", "best_nee_dyn_db", "wall_s", "error") if c in res]
    table = res[show].reset_index(drop=True)
    if "error" in table:        # the first line in the table, the whole text under "Failed cases"
        table["error"] = [_first_line(e) for e in table["error"]]
    parts += ["<h2>Results</h2>", "<p>One row per case; the case name links to its own report.</p>",
              _html_table(table, links={"case": links})]
    if errors:
        parts.append("<h3>Failed cases</h3><ul>" + "".join(
            f"<li><b>{_esc(c)}</b>: <span class='err'>{_esc(_first_line(e))}</span>"
            + (f"<details><summary>details</summary><div class='scroll'><pre>{_esc(e)}</pre></div></details>"
               if str(e).strip() != _first_line(e) else "") + "</li>" for c, e in errors) + "</ul>")
    ok = res[res["status"] != "failed"]
    ok = ok[[(folder / str(f) / "log.csv").is_file() for f in ok["folder"]]] if len(ok) else ok
    if len(ok):
        piv = ok.pivot_table(index="method", columns="plant", values="iterations_to_threshold", aggfunc="mean")
        parts.append("<h2>Iterations to threshold (method × plant, mean over targets)</h2>"
                     + _html_table(piv, index=True))
        parts.append("<h2>NEE histories</h2>" + _nee_histories(folder, ok, name or folder.name))
    if progress:
        print(f"report: {len(links) - links.count(None)} case page(s) and the campaign page in "
              f"{time.perf_counter() - t_start:.1f} s", file=sys.stderr, flush=True)
    return parts


def _first_line(text, limit: int = 160):
    """The first line of an error text, at most ``limit`` characters (NaN: empty)."""
    if not isinstance(text, str):
        return ""
    line = text.strip().splitlines()[0] if text.strip() else ""
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _rel(to_page, from_page) -> str:
    """Relative link from ``from_page`` to ``to_page``."""
    import os

    return os.path.relpath(to_page, from_page.parent).replace(os.sep, "/")


def _campaign_toml(folder) -> dict:
    path = folder / "campaign.toml"
    if not path.is_file():
        return {}
    import tomllib

    try:
        return tomllib.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _default_threshold_db() -> float:
    """The threshold line drawn when the folder does not say which one was used: the stop rule's default."""
    from .iterate.stopping import StopRule

    return StopRule().threshold_db


def _campaign_threshold_db(folder):
    """The campaign's threshold from its ``campaign.toml`` (default: the stop rule's)."""
    thr = _campaign_toml(folder).get("campaign", {}).get("threshold_db")
    return thr if thr is not None else _default_threshold_db()


def _nee_histories(folder, ok, name) -> str:
    """NEE per iteration of every case that ran, with the campaign's threshold."""
    import numpy as np
    import pandas as pd

    plt = _mpl()
    fig, ax = plt.subplots(figsize=(11, 4.8), constrained_layout=True)
    ax.set_prop_cycle(color=plt.cm.tab20(np.linspace(0, 1, 20))[: max(len(ok), 1)])
    for _, row in ok.iterrows():
        log = pd.read_csv(folder / row["folder"] / "log.csv")
        ax.plot(log["iteration"], log["nee_db"], "o-", ms=2, lw=1, label=row["case"])
    thr = _campaign_threshold_db(folder)
    ax.axhline(thr, color="r", ls="--", label=f"threshold {thr:g} dB")
    ax.annotate(f"threshold {thr:g} dB".replace("-", "−"), xy=(0.0, thr), xycoords=("axes fraction", "data"),
                xytext=(4, 3), textcoords="offset points", color="r", fontsize=8, va="bottom")
    ax.set_xlabel("iteration (physical test)")
    ax.set_ylabel("NEE [dB]")
    ax.xaxis.get_major_locator().set_params(integer=True)
    _style(ax)
    _legend_outside(ax, ncol=1 if len(ok) <= 20 else 2)
    plants = ", ".join(map(str, dict.fromkeys(ok["plant"]))) if "plant" in ok else "?"
    targets = ", ".join(map(str, dict.fromkeys(ok["target"]))) if "target" in ok else "?"
    methods = ", ".join(map(str, dict.fromkeys(ok["method"]))) if "method" in ok else "?"
    ax.set_title(f"Campaign {name}: NEE per iteration\nplants {plants} · targets {targets} · methods {methods}",
                 fontsize=10)
    return _png(fig, "campaign-nee", "NEE of every case that ran, per iteration, with the campaign's threshold.")
