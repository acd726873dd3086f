"""The figures of one run's HTML report (:func:`~dfid_fmi.report.write_html_report`), each an embedded PNG.

Every ``_fig_*`` function draws from a run folder read once (``report._Run``: its log, signals, model and
specification) and returns the ``<figure>`` HTML; the pages that hold them are in :mod:`dfid_fmi.report`.
"""

from __future__ import annotations

from .report_text import _cell, _esc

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


def _finish(fig, axes, title: str, kind: str, caption: str, xlabel: str | None = None) -> str:
    """Style every panel (x label, grid, legend outside), title the figure and embed it (:func:`_png`)."""
    for a in axes:
        if xlabel is not None:
            a.set_xlabel(xlabel)
        _style(a)
        _legend_outside(a)
    fig.suptitle(title, fontsize=10)
    return _png(fig, kind, caption)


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


def _fig_nee(run) -> str:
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


def _fig_metrics(run, skip=("drive_rms", "drive_peak")) -> str:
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


def _fig_time(run, c: str) -> str:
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
    return _finish(fig, ax, f"Output {c}: time history\n{run.title}", f"time-{c}",
                   f"Output {c}: the target and the best test's response (response.csv), their difference, and one "
                   "window around the largest error (grey in (a) and (b)).", xlabel="time [s]")


def _fig_psd(run, c: str) -> str:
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
    return _finish(fig, ax, f"Output {c}: PSD of target and response\n{run.title}", f"psd-{c}",
                   f"Output {c}: PSD of target and best response with the ±{tol:g} dB tolerance band around the "
                   "target's PSD; (b) the response/target ratio per band.", xlabel="frequency [Hz]")


def _fig_drive(run, u: str) -> str:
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
    return _finish(fig, ax, f"Input {u}: drive\n{run.title}", f"drive-{u}",
                   f"Input {u}: the best drive, its PSD, and its peak and RMS per iteration from log.csv, against "
                   "the drive limits of run.json (spec.plant.limits).")


def _fig_model(run) -> str:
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
    method = getattr(model, "method", "?")
    note = "" if coh is not None else f" The {method} model stores no coherence."
    return _finish(fig, ax, f"Model FRF ({method} model, {getattr(model, 'n_taps', '?')} taps)\n{run.title}", "model",
                   f"The model the law ran on (model.npz): FRF magnitude and phase per output/input "
                   f"pair{', and the coherence of its estimate' if coh is not None else ''}.{note}")
