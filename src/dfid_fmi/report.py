"""Report helpers: Markdown tables without extra dependencies, and the HTML report pages of run and campaign
folders (their figures are drawn in :mod:`dfid_fmi.report_figures`)."""

from __future__ import annotations

from .report_figures import (_fig_drive, _fig_metrics, _fig_model, _fig_nee, _fig_psd, _fig_time, _legend_outside,
                             _mpl, _png, _style)
from .report_text import _cell, _esc, _fmt

__all__ = ["markdown_table"]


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


# ---- the figures of one run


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
