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

def _png(fig) -> str:
    import base64
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return "<img src='data:image/png;base64," + base64.b64encode(buf.getvalue()).decode() + "'/>"


def _html_table(df, index=False) -> str:
    import html

    data = df.reset_index() if index else df
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in data.columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in rec) + "</tr>"
                   for rec in data.itertuples(index=False, name=None))
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_CSS = """body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;margin:1em 0}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}img{max-width:100%}
h2{border-bottom:1px solid #ccc}.err{color:#a00}"""


def _load_run(folder):
    """(log, time, target, response, drive) of a run folder; target may be missing."""
    from pathlib import Path

    import pandas as pd

    folder = Path(folder)
    log = pd.read_csv(folder / "log.csv")
    resp = pd.read_csv(folder / "response.csv")
    drive = pd.read_csv(folder / "drive.csv")
    tgt = pd.read_csv(folder / "target.csv") if (folder / "target.csv").is_file() else None
    return log, resp, drive, tgt


def _run_figures(folder, title, target_csv=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import pandas as pd
    from scipy import signal

    log, resp, drive, tgt = _load_run(folder)
    if tgt is None and target_csv is not None:
        tgt = pd.read_csv(target_csv)
    t = resp["time"].to_numpy()
    out = []
    chans = [c for c in resp.columns if c != "time"]
    fig, ax = plt.subplots(3 if tgt is not None else 2, 1, figsize=(10, 7), constrained_layout=True)
    for c in [c for c in drive.columns if c != "time"]:
        ax[0].plot(t, drive[c], lw=0.7, label=c)
    ax[0].set_ylabel("drive")
    for c in chans:
        if tgt is not None and c in tgt:
            ax[1].plot(t, tgt[c], "k", lw=0.8, label=f"target {c}")
        ax[1].plot(t, resp[c], "--", lw=0.8, label=f"response {c}")
        if tgt is not None and c in tgt:
            ax[2].plot(t, tgt[c] - resp[c], lw=0.7, label=f"error {c}")
    ax[1].set_ylabel("response")
    if tgt is not None:
        ax[2].set_ylabel("error")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    ax[-1].set_xlabel("time [s]")
    ax[0].set_title(title)
    out.append(_png(fig))
    if tgt is not None:
        fig, a = plt.subplots(figsize=(10, 3.5), constrained_layout=True)
        fs = 1.0 / float(np.median(np.diff(t)))
        nper = min(8192, len(t))
        for c in chans:
            if c not in tgt:
                continue
            for label, x in (("target", tgt[c] - tgt[c].mean()), ("response", resp[c] - resp[c].mean()),
                             ("error", tgt[c] - resp[c])):
                f, p = signal.welch(np.asarray(x), fs=fs, nperseg=nper, noverlap=nper // 2)
                a.semilogy(f, p, label=f"{label} {c}")
        a.set_xlim(0, min(fs / 2, 50))
        a.set_xlabel("frequency [Hz]")
        a.set_ylabel("PSD")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
        out.append(_png(fig))
    return log, out


#: the threshold line drawn when the folder does not say which one was used
DEFAULT_THRESHOLD_DB = -40


def write_html_report(folder, out_path=None):
    """Self-contained HTML report of a campaign folder (``results.csv`` + ``cases/``) or of a single
    run folder (``log.csv``, ``drive.csv``, ``response.csv``); figures embedded. Returns its path."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")

    from .errors import RunFolderError
    from .runfolder import RunFolder

    folder = Path(folder)
    if not folder.is_dir():
        raise RunFolderError(f"report folder not found: {folder}", field="folder")
    # refuse a folder whose files come from different runs (a leftover of another run, a half-finished rerun)
    for run_dir in [folder, *sorted(p.parent for p in folder.glob("cases/*/state.json"))]:
        RunFolder(run_dir).check_consistent()
    parts = [f"<html><head><meta charset='utf-8'><title>dfid report: {folder.name}</title>"
             f"<style>{_CSS}</style></head><body><h1>dfid report: {folder.name}</h1>"]
    if (folder / "results.csv").is_file():
        parts += _campaign_parts(folder)
    elif (folder / "log.csv").is_file():
        parts += _run_parts(folder)
    else:
        raise RunFolderError(f"{folder} holds neither a campaign (results.csv) nor a run (log.csv)", field="folder")
    parts.append("</body></html>")
    out_path = Path(out_path) if out_path else folder / "report.html"
    _write_atomic(out_path, "\n".join(parts))
    return out_path


def _write_atomic(path, text: str) -> None:
    from .files import atomic_write

    atomic_write(path, lambda tmp: tmp.write_text(text))


def _campaign_parts(folder) -> list:
    """Summary table, iterations pivot, NEE histories and one section per case of a campaign folder."""
    import pandas as pd

    res = pd.read_csv(folder / "results.csv")
    parts = [f"<p>{len(res)} case(s): " + ", ".join(f"{n} {s}" for s, n in res["status"].value_counts().items())
             + "</p><h2>Summary</h2>"]
    show = [c for c in ("case", "plant", "target", "method", "status", "iterations_to_threshold",
                        "iterations_played", "best_nee_db", "best_nee_dyn_db", "wall_s", "error") if c in res]
    parts.append(_html_table(res[show]))
    ok = res[res["status"] != "failed"]
    if len(ok):
        piv = ok.pivot_table(index="method", columns="plant", values="iterations_to_threshold", aggfunc="mean")
        parts.append("<h2>Iterations to threshold (method × plant, mean over targets)</h2>"
                     + _html_table(piv, index=True))
        parts.append("<h2>NEE histories</h2>" + _png(_nee_histories(folder, ok)))
    parts.append("<h2>Cases</h2>")
    for _, row in res.iterrows():
        parts += _case_parts(folder, row)
    return parts


def _campaign_threshold_db(folder):
    """The campaign's threshold from its ``campaign.toml`` (default -40 dB)."""
    path = folder / "campaign.toml"
    if not path.is_file():
        return DEFAULT_THRESHOLD_DB
    import tomllib

    thr = tomllib.loads(path.read_text()).get("campaign", {}).get("threshold_db", DEFAULT_THRESHOLD_DB)
    return thr if thr is not None else DEFAULT_THRESHOLD_DB


def _nee_histories(folder, ok):
    """NEE per iteration of every case that ran, with the campaign's threshold."""
    import matplotlib.pyplot as plt
    import numpy as np
    import pandas as pd

    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    ax.set_prop_cycle(color=plt.cm.tab20(np.linspace(0, 1, 20))[: max(len(ok), 1)])
    for _, row in ok.iterrows():
        log = pd.read_csv(folder / row["folder"] / "log.csv")
        ax.plot(log["iteration"], log["nee_db"], "o-", ms=2, lw=1, label=row["case"])
    ax.axhline(_campaign_threshold_db(folder), color="r", ls="--")
    ax.set_xlabel("iteration (physical test)")
    ax.set_ylabel("NEE [dB]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


def _case_parts(folder, row) -> list:
    """One campaign case: its figures, or its error when it failed."""
    import json

    sub = folder / row["folder"]
    parts = [f"<h3>{row['case']} — {row['status']}</h3>"]
    if row["status"] == "failed" or not (sub / "log.csv").is_file():
        summ = json.loads((sub / "summary.json").read_text()) if (sub / "summary.json").is_file() else {}
        parts.append(f"<p class='err'>{summ.get('error', row.get('error', ''))}</p>")
        return parts
    _, figs = _run_figures(sub, row["case"])
    return parts + figs


def _run_parts(folder) -> list:
    """Summary, NEE history, iteration log and signal figures of a single run folder."""
    import json

    import matplotlib.pyplot as plt
    import pandas as pd

    log, figs = _run_figures(folder, folder.name)
    parts = []
    threshold = DEFAULT_THRESHOLD_DB
    if (folder / "summary.json").is_file():
        summ = json.loads((folder / "summary.json").read_text())
        threshold = summ.get("threshold_db", DEFAULT_THRESHOLD_DB)
        parts.append("<h2>Summary</h2>" + _html_table(pd.DataFrame(
            [{k: v for k, v in summ.items() if not isinstance(v, (dict, list))}])))
    fig, ax = plt.subplots(figsize=(10, 3.5), constrained_layout=True)
    ax.plot(log["iteration"], log["nee_db"], "o-", label="NEE")
    ax.plot(log["iteration"], log["nee_dyn_db"], "s-", ms=3, label="NEE (target mean removed)")
    ax.axhline(threshold, color="r", ls="--", label=f"threshold {threshold:g} dB")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_xlabel("iteration")
    ax.set_ylabel("NEE [dB]")
    return parts + ["<h2>NEE history</h2>", _png(fig), "<h2>Iteration log</h2>", _html_table(log),
                    "<h2>Signals</h2>"] + figs
