"""The before/after page of ``dfid target prepare``: one self-contained HTML file beside the target.

It shows, per channel, the signal before fatigue editing with the removed stretches shaded and the
target as written, the PSDs of the recording, of the signal before editing and of the target, the
pseudo-damage and time kept, a table of what was done and the cut list. Figures are embedded PNGs
drawn as in the run report (:mod:`dfid_fmi.report`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_prepare_html", "FIGURE_KINDS"]

#: the figures of the page, by ``data-kind``
FIGURE_KINDS = ("time", "psd", "damage")
#: bins of the min/max envelope a long time history is drawn as (every sample of a 10-minute record
#: would be drawn on top of each other and make a large PNG)
_ENVELOPE_BINS = 3000


def _envelope(t, y, bins=_ENVELOPE_BINS):
    """(t, low, high) of ``y`` in ``bins`` equal bins: peaks stay visible at any record length."""
    if y.size <= 2 * bins:
        return t, y, y
    n = y.size // bins
    k = n * bins
    yy = y[:k].reshape(bins, n)
    return t[:k].reshape(bins, n)[:, 0], yy.min(axis=1), yy.max(axis=1)


def _fig_time(prep, plt) -> str:
    from .report import _png

    names = list(prep.frame.columns)
    fig, axes = plt.subplots(2 * len(names), 1, figsize=(13, 2.1 * 2 * len(names)), squeeze=False)
    tb = prep.before.index.to_numpy()
    ta = prep.frame.index.to_numpy()
    for j, n in enumerate(names):
        ax = axes[2 * j, 0]
        t, lo, hi = _envelope(tb, prep.before[n].to_numpy())
        ax.fill_between(t, lo, hi, color="#1f77b4", lw=0.6, step="mid")
        for a, b in prep.removed:
            ax.axvspan(a, b, color="#d62728", alpha=0.15, lw=0)
        unit = f" [{prep.units.get(n)}]" if prep.units.get(n) else ""
        ax.set_ylabel(f"{n}{unit}")
        ax.set_title(f"{n}: before editing (recording time; shaded: removed)", fontsize=10, loc="left")
        ax.set_xlim(tb[0], tb[-1])
        ax = axes[2 * j + 1, 0]
        t, lo, hi = _envelope(ta, prep.frame[n].to_numpy())
        ax.fill_between(t, lo, hi, color="#2ca02c", lw=0.6, step="mid")
        for s in prep.cuts["target_start_s"].to_numpy()[1:]:
            ax.axvline(s, color="#555", lw=0.6, ls=":")
        ax.set_ylabel(f"{n}{unit}")
        ax.set_title(f"{n}: target (target time; dotted: joins)", fontsize=10, loc="left")
        ax.set_xlim(ta[0], max(ta[-1], tb[-1] - tb[0]))
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return _png(fig, "time", "Time histories: each channel before fatigue editing, with the removed stretches "
                             "shaded, and the target as written (on the same time scale, so its length shows "
                             "the time saved).")


def _welch(y, fs, nperseg):
    from scipy.signal import welch

    n = min(nperseg, y.size)
    return welch(y - y.mean(), fs=fs, nperseg=n)


def _fig_psd(prep, plt) -> str:
    from .report import _png

    names = list(prep.frame.columns)
    cols = min(2, len(names))
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(13, 3.6 * rows), squeeze=False)
    fs = 1.0 / prep.step_size
    nperseg = int(2 ** np.ceil(np.log2(max(256, min(prep.before.shape[0] // 8, 8 * fs)))))
    for j, n in enumerate(names):
        ax = axes[j // cols, j % cols]
        raw = prep.raw[n]
        scale = float(prep.report.loc[prep.report["channel"] == n, "scale"].iloc[0])
        for y, f_s, label, kw in ((raw.samples * scale, raw.rate_hz, f"recording ({raw.rate_hz:g} Hz)",
                                   dict(color="#999", lw=1.0)),
                                  (prep.before[n].to_numpy(), fs, "before editing", dict(color="#1f77b4", lw=1.2)),
                                  (prep.frame[n].to_numpy(), fs, "target", dict(color="#2ca02c", lw=1.2, ls="--"))):
            f, p = _welch(np.asarray(y, dtype=np.float64), f_s, int(nperseg * f_s / fs))
            ok = (f > 0) & (p > 0)
            ax.loglog(f[ok], p[ok], label=label, **kw)
        unit = prep.units.get(n)
        ax.set_title(n, fontsize=10, loc="left")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"PSD [{unit}²/Hz]" if unit else "PSD [unit²/Hz]")
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=8)
    for j in range(len(names), rows * cols):
        axes[j // cols, j % cols].axis("off")
    fig.tight_layout()
    return _png(fig, "psd", "PSD overlays (Welch): the recording as scaled, the signal before fatigue editing "
                            "and the target.")


def _fig_damage(prep, plt) -> str:
    from .report import _png

    r = prep.report
    fig, ax = plt.subplots(figsize=(8, 3.2))
    x = np.arange(len(r))
    ax.bar(x - 0.2, np.full(len(r), 100.0), 0.4, color="#1f77b4", label="before editing")
    ax.bar(x + 0.2, r["damage_kept_pct"].fillna(0), 0.4, color="#2ca02c", label="target")
    for i, v in enumerate(r["damage_kept_pct"]):
        if np.isfinite(v):
            ax.text(i + 0.2, v, f"{v:.1f} %", ha="center", va="bottom", fontsize=8)
    ax.axhline(float(r["time_kept_pct"].iloc[0]), color="#d62728", ls="--", lw=1,
               label=f"time kept {float(r['time_kept_pct'].iloc[0]):.1f} %")
    ax.set_xticks(x, list(r["channel"]))
    ax.set_ylabel("pseudo-damage [% of before]")
    ax.set_ylim(0, 135)
    ax.legend(fontsize=8, loc="upper center", ncol=3)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return _png(fig, "damage", "Rainflow pseudo-damage per channel, target over the signal before editing "
                               "(recounted on the target), and the share of time kept.")


def write_prepare_html(prep, path, target_name: str = "target") -> Path:
    """Write the before/after page of a :class:`~dfid_fmi.prepare.PreparedTarget` to ``path``."""
    import pandas as pd

    from .files import atomic_write
    from .report import _CSS, _esc, _html_table, _mpl

    plt = _mpl()
    steps = pd.DataFrame(prep.steps, columns=["step", "what was done"])
    table = prep.report.copy()
    dur_b = prep.before.shape[0] * prep.step_size
    dur_a = prep.frame.shape[0] * prep.step_size
    summary = (f"{_esc(prep.source)} → {_esc(target_name)}: {len(prep.frame.columns)} channel(s) at "
               f"{prep.step_size:g} s; {dur_b:g} s before editing, {dur_a:g} s written "
               f"({100 * dur_a / dur_b:.1f} % of the time); {len(prep.cuts)} segment(s)")
    body = [f"<h1>Target preparation: {_esc(target_name)}</h1>", f"<p class='context'>{summary}</p>",
            "<h2>What was done</h2>", _html_table(steps),
            "<h2>Per channel</h2>", _html_table(table),
            "<p>damage_kept_pct: rainflow pseudo-damage of the target over that of the signal before editing; "
            "psd_change_db: the third-octave band whose mean power changed most (target over before; cutting quiet "
            "stretches raises the level); psd_shape_change_db: the same with each PSD over its own total (the "
            "spectrum's shape); "
            "max_step_at_joins: the largest sample-to-sample change across the joins, against the largest "
            "anywhere before editing (max_step_before).</p>",
            "<h2>Time histories</h2>", _fig_time(prep, plt),
            "<h2>Spectra</h2>", _fig_psd(prep, plt),
            "<h2>Damage</h2>", _fig_damage(prep, plt),
            "<h2>Cut list</h2>",
            f"<p>Kept segments in the recording's time and where each starts in the target's time "
            f"(also in {_esc(Path(target_name).stem)}.cuts.csv).</p>",
            _html_table(prep.cuts, tall=True)]
    html = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{_esc(target_name)}: target preparation"
            f"</title><style>{_CSS}</style></head><body>{''.join(body)}</body></html>")
    return atomic_write(Path(path), lambda tmp: Path(tmp).write_text(html, encoding="utf-8"))
