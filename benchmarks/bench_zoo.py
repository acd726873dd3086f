"""The zoo of held-out plants: the default law, adaptive-frf and pt-fxlms against a plain-RPC reference loop,
cell by cell (every plant of `dfid_fmi.zoo.ZOO` x every target of `zoo_targets(name)`).

    python benchmarks/bench_zoo.py [--plants a,b] [--laws lure-model,adaptive-frf,pt-fxlms,plain-rpc]
                                   [--max-iter 15] [--duration 20] [--betas 0.5,0.7,1] [--lambdas 1e-3]
                                   [--set LAW:OPTION=VALUE] [--jobs 1]
                                   [--out results/zoo] [--write-results]

The project's laws start the way `dfid run` does without `--model`: the default identification
(`runner.identify_model(IdentificationSpec(), rig, target)`: excitation derived from the target, within its
60 s of rig time), then the law from a zero drive. The plain-RPC column is the loop a test engineer sets up
by hand on an RPC-class system (`dfid_fmi.experiments.plain_rpc`): its own identification within the same
rig time (white pilot, then noise shaped like the drive the target needs, H1), then u += beta H+ e with a
Tikhonov inverse (lambda 1e-3 of the largest singular value squared, `--lambdas` for others), the best beta
of `--betas` (and lambda of `--lambdas`) per cell.

Every run: threshold -40 dB on the dynamic NEE (target mean removed) of every output channel
(`stop_rule="every"`), at most `--max-iter` tests, the plant's declared input ranges as drive limits
(`DriveLimits.with_declared(None, rig)`, none for most plants). Per column: tests to -40 dB; NEE at tests
5 and 10 (the best worst-channel dynamic NEE over tests <= n: runs stop at -40 dB, so a value <= -40
means done); the identification's rig time [s]; the largest drive peak over the limits of every play
(identification and tests; <= 1 inside, "-" where the plant declares no range). Verdict per cell: the
default law reaches -40 dB in no more tests than plain RPC and is at tests 5 and 10 no more than 1 dB worse
(both floored at -40 dB).

Writes zoo.csv (one row per cell and column, every plain-RPC beta), identification.csv and zoo.md (the
table, with machine, date, commit and wall time) into `--out`; `--write-results` also into
benchmarks/results/ (the file the docs include).
"""

from __future__ import annotations

import argparse
import datetime
import inspect
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import commit, load_average, single_threaded_numerics  # noqa: E402

single_threaded_numerics()          # before numpy: the cells play in --jobs processes, one per core

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

THRESHOLD_DB = -40.0
CHECKPOINTS = (5, 10)
#: how much worse [dB] than plain RPC the default law may be at a checkpoint
MARGIN_DB = 1.0
RESULTS = Path(__file__).resolve().parent / "results"


def _law_options(items) -> dict:
    """``LAW:OPTION=VALUE`` items -> {law: {option: value}} (VALUE a Python literal, else the word itself:
    ``adaptive-frf:pair_weight=power``)."""
    import ast

    out: dict = {}
    for item in items or []:
        law, rest = item.split(":", 1)
        key, value = rest.split("=", 1)
        try:
            parsed = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            parsed = value
        out.setdefault(law, {})[key] = parsed
    return out


# --------------------------------------------------------------------------- one run's figures

def _worst_channel(log: pd.DataFrame, outputs) -> np.ndarray:
    """Per test, the worst output channel's dynamic NEE [dB]."""
    if len(outputs) > 1:
        return log[[f"nee_dyn_db[{n}]" for n in outputs]].max(axis=1).to_numpy()
    return log["nee_dyn_db"].to_numpy()


def _figures(res, outputs, max_iter: int) -> dict:
    """tests to the threshold, NEE at the checkpoints, the best worst-channel NEE, the stop event."""
    worst = _worst_channel(res.log, outputs)
    it = res.log["iteration"].to_numpy()
    out = {"tests": res.iterations_to_threshold, "played": int(it.max()),
           "best_db": round(float(worst.min()), 1), "note": res.stop_event or ""}
    for n in CHECKPOINTS:
        out[f"nee{n}_db"] = round(float(worst[it <= n].min()), 1)
    return out


def _project_law(rig, target, model, law, limits, max_iter, options):
    from dfid_fmi.errors import DfidError
    from dfid_fmi.experiments.plain_rpc import RecordingRig
    from dfid_fmi.iterate import make_law, run_dfid
    from dfid_fmi.iterate.stopping import StopRule

    rec = RecordingRig(rig, limits)
    t0 = time.perf_counter()
    try:
        res = run_dfid(rec, target, make_law(law.split("@")[0], rig=rig, model=model, **(options or {})),
                       model=model, limits=limits, progress=False,
                       stop=StopRule(threshold_db=THRESHOLD_DB, threshold_on="nee_dyn", rule="every", max_iter=max_iter))
    except DfidError as exc:
        return {"tests": None, "played": 0, "note": "n/a: " + str(exc).split(";")[0][:80],
                "wall_s": round(time.perf_counter() - t0, 2)}
    return {**_figures(res, rig.outputs, max_iter), "test_peak": rec.peak_ratio,
            "wall_s": round(time.perf_counter() - t0, 2)}


def _plain_rpc(rig, target, limits, max_iter, betas, epsilon, options):
    """Plain RPC with one λ: one identification, then one run per beta: (identification, its wall time, [runs])."""
    from dfid_fmi.experiments.plain_rpc import identify_plain_rpc, plain_rpc

    options = {k: v for k, v in (options or {}).items() if k != "epsilon"}
    ident_keys = set(inspect.signature(identify_plain_rpc).parameters)
    unknown = set(options) - ident_keys
    if unknown:
        raise SystemExit(f"plain-rpc has no option(s) {sorted(unknown)}; options: epsilon, "
                         + ", ".join(sorted(ident_keys - {"rig", "target", "limits", "epsilon", "progress"})))
    t0 = time.perf_counter()
    ident = identify_plain_rpc(rig, target, limits=limits, epsilon=epsilon, **options)
    ident_wall = time.perf_counter() - t0
    runs = []
    for beta in betas:
        t1 = time.perf_counter()
        out = plain_rpc(rig, target, beta=beta, limits=limits, max_iter=max_iter, threshold_db=THRESHOLD_DB,
                        stop_rule="every", threshold_on="nee_dyn", identification=ident, epsilon=epsilon)
        runs.append({"beta": beta, "epsilon": epsilon, **_figures(out.result, rig.outputs, max_iter),
                     "test_peak": out.test_peak_ratio, "wall_s": round(time.perf_counter() - t1, 2)})
    return ident, ident_wall, runs


def _rank(row, max_iter: int):
    """Sort key of a plain-RPC run: fewest tests to the threshold, then the NEE at the checkpoints (late first)."""
    tests = row["tests"] if row["tests"] is not None else max_iter + 1
    return (tests,) + tuple(max(row[f"nee{n}_db"], THRESHOLD_DB) for n in reversed(CHECKPOINTS))


def _round(v, digits: int = 3):
    return None if v is None else round(float(v), digits)


def _peak(*values):
    vals = [v for v in values if v is not None]
    return max(vals) if vals else None


# --------------------------------------------------------------------------- verdict and table

def _verdict(default: dict, plain: dict, max_iter: int):
    """(passed, reason): the default no slower to -40 dB than plain RPC and at most MARGIN_DB worse at the
    checkpoints (both floored at -40 dB)."""
    if default.get("tests") is None and str(default.get("note", "")).startswith("n/a"):
        return False, "default law n/a"
    reasons = []
    d_t = default["tests"] if default["tests"] is not None else max_iter + 1
    p_t = plain["tests"] if plain["tests"] is not None else max_iter + 1
    if d_t > p_t:
        reasons.append(f"tests {_tests_text(default, max_iter)} > {_tests_text(plain, max_iter)}")
    for n in CHECKPOINTS:
        d, p = max(default[f"nee{n}_db"], THRESHOLD_DB), max(plain[f"nee{n}_db"], THRESHOLD_DB)
        if d > p + MARGIN_DB:
            reasons.append(f"test {n}: {d:.1f} > {p:.1f} + {MARGIN_DB:g} dB")
    return not reasons, "; ".join(reasons)


def _tests_text(row, max_iter: int) -> str:
    if row.get("tests") is not None:
        return str(row["tests"])
    if str(row.get("note", "")).startswith("n/a"):
        return "n/a"
    return f">{row.get('played', max_iter)}"


def _db_text(v) -> str:
    return "" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.1f}"


def _md_table(header, rows, left=2) -> str:
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i < left else "---:" for i in range(len(header))) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _wide_table(cells, columns, max_iter: int) -> str:
    header = ["plant", "target"]
    for c in columns:
        header += [f"{c} tests", f"{c} @5", f"{c} @10", f"{c} id [s]", f"{c} peak"]
        if c == "plain-rpc":
            header += ["β", "λ"]
    header.append("verdict")
    rows = []
    for cell in cells:
        r = [cell["plant"], cell["target"]]
        for c in columns:
            v = cell["columns"].get(c)
            if v is None:
                r += [""] * (7 if c == "plain-rpc" else 5)
                continue
            na = str(v.get("note", "")).startswith("n/a")
            r += [_tests_text(v, max_iter), "" if na else _db_text(v.get("nee5_db")),
                  "" if na else _db_text(v.get("nee10_db")),
                  f"{v['ident_s']:.1f}", "-" if v.get("peak") is None else f"{v['peak']:.2f}"]
            if c == "plain-rpc":
                r += [f"{v['beta']:g}", f"{v['epsilon']:g}"]
        r.append({True: "ok", False: "**no**", None: ""}[cell.get("passed")])
        rows.append(r)
    return _md_table(header, rows)


LEGEND = (
    "Tests: tests to −40 dB of the dynamic NEE on every output channel (at most {max_iter}; `>n`: not reached in "
    "the n tests played; n/a: the law refused the plant). @5, @10: the best worst-channel dynamic NEE [dB] over "
    "tests ≤ 5 and ≤ 10; runs stop at −40 dB, so a value ≤ −40 means done. id [s]: identification rig time "
    "(every sample played). peak: the largest drive excursion over the plant's declared input range of every play, "
    "identification and tests (≤ 1 inside; `-`: the plant declares no range). plain-rpc: its own identification "
    "(white pilot, drive-shaped noise, H1) and u += β·H⁺e (Tikhonov, λ·σ²max) with the best β of {betas} and "
    "λ of {lambdas}. "
    "Verdict: {default} reaches −40 dB in no more tests than plain RPC and is no more than {margin:g} dB worse at "
    "tests 5 and 10 (both floored at −40 dB).")


def _machine_line(wall_s: float, jobs: int, load_start: str) -> str:
    return (f"Measured on {platform.platform()} ({os.cpu_count()} CPUs), {datetime.date.today().isoformat()}, "
            f"commit {commit()}; bench wall time {wall_s:.0f} s ({jobs} job{'s' if jobs > 1 else ''}); load average "
            f"{load_start} at the start, {load_average()} at the end.")


def _frame(rows) -> pd.DataFrame:
    """The per-run rows, counts as integers (empty where a run did not reach the threshold)."""
    frame = pd.DataFrame(rows)
    for col in ("tests", "played"):
        if col in frame:
            frame[col] = frame[col].astype("Int64")
    return frame


def _run_plant(name: str, settings: dict):
    """Every cell of one plant: (cells, run rows, identification rows). Progress on stderr (one block per cell
    when ``settings["buffered"]``: plants run in parallel)."""
    from dfid_fmi.experiments.plain_rpc import RecordingRig
    from dfid_fmi.iterate import DEFAULT_LAW, DriveLimits
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    columns, betas, max_iter, options = (settings[k] for k in ("columns", "betas", "max_iter", "options"))
    project_laws = [c for c in columns if c != "plain-rpc"]
    takes_limits = "limits" in inspect.signature(identify_model).parameters
    lines = []

    def say(text):
        if settings["buffered"]:
            lines.append(text)
        else:
            print(text, file=sys.stderr, flush=True)

    cells, rows, ident_rows = [], [], []
    rig = zoo_rig(name)
    limits = DriveLimits.with_declared(None, rig)
    targets = zoo_targets(name, duration_s=settings["duration"])
    for kind, target in targets.items():
        t_cell = time.perf_counter()
        cell = {"plant": name, "target": kind, "columns": {}}
        if project_laws:
            counting = RecordingRig(rig, limits)
            t0 = time.perf_counter()
            model = identify_model(IdentificationSpec(), counting, target, progress=False,
                                   **({"limits": limits} if takes_limits else {}))
            wall = time.perf_counter() - t0
            ident_rows.append({"plant": name, "target": kind, "identification": "default",
                               "model_nee_db": round(model.quality["fresh"], 1), "model_nee_on": "fresh",
                               "n_taps": model.n_taps, "rig_time_s": round(counting.rig_time_s, 1),
                               "plays": counting.plays, "peak": _round(counting.peak_ratio), "wall_s": round(wall, 1)})
            say(f"[{name} {kind}] default identification: model {model.quality['fresh']:.1f} dB, "
                f"{model.n_taps} taps, {counting.rig_time_s:.0f} s of rig time in {counting.plays} plays ({wall:.1f} s)")
            for law in project_laws:
                run = _project_law(rig, target, model, law, limits, max_iter, options.get(law))
                run.update(ident_s=counting.rig_time_s, peak=_peak(counting.peak_ratio, run.get("test_peak")))
                cell["columns"][law] = run
                rows.append({"plant": name, "target": kind, "column": law, "beta": None, "chosen": True,
                             "ident_rig_time_s": round(counting.rig_time_s, 1), "ident_plays": counting.plays,
                             **{k: v for k, v in run.items() if k != "ident_s"}})
                say(f"  {law:16s} -> {_tests_text(run, max_iter):>4s}  @5 {_db_text(run.get('nee5_db'))}"
                    f"  @10 {_db_text(run.get('nee10_db'))}  {run.get('note', '')}  ({run['wall_s']:.1f} s)")
        if "plain-rpc" in columns:
            if not project_laws:
                say(f"[{name} {kind}]")
            every = []
            for epsilon in settings["lambdas"]:
                ident, wall, runs = _plain_rpc(rig, target, limits, max_iter, betas, epsilon, options.get("plain-rpc"))
                m = ident.model
                ident_rows.append({"plant": name, "target": kind, "identification": f"plain-rpc λ {epsilon:g}",
                                   "model_nee_db": round(m.quality["identification"], 1), "model_nee_on": "its record",
                                   "n_taps": ident.info["nperseg"], "rig_time_s": round(ident.rig_time_s, 1),
                                   "plays": ident.plays, "peak": _round(ident.peak_ratio), "wall_s": round(wall, 1)})
                for r in runs:
                    r.update(ident_s=ident.rig_time_s, ident_plays=ident.plays,
                             peak=_peak(ident.peak_ratio, r.get("test_peak")))
                every += runs
                say(f"  {'plain-rpc':16s} -> λ {epsilon:g}: " + ", ".join(
                    f"β {r['beta']:g}: {_tests_text(r, max_iter)} (@5 {_db_text(r['nee5_db'])}, "
                    f"@10 {_db_text(r['nee10_db'])})" for r in runs)
                    + f"  [H1 {m.quality['identification']:.1f} dB on its record, {ident.info['nperseg']} samples per "
                      f"segment; {wall + sum(r['wall_s'] for r in runs):.1f} s]")
            best = min(every, key=lambda r: _rank(r, max_iter))
            for r in every:
                rows.append({"plant": name, "target": kind, "column": "plain-rpc", "chosen": r is best,
                             "ident_rig_time_s": round(r["ident_s"], 1),
                             **{k: v for k, v in r.items() if k != "ident_s"}})
            cell["columns"]["plain-rpc"] = best
        default, plain = cell["columns"].get(DEFAULT_LAW), cell["columns"].get("plain-rpc")
        if default is not None and plain is not None:
            cell["passed"], cell["reason"] = _verdict(default, plain, max_iter)
        cell["wall_s"] = time.perf_counter() - t_cell
        say(f"  cell {cell['wall_s']:.1f} s")
        cells.append(cell)
        if lines:
            print("\n".join(lines), file=sys.stderr, flush=True)
            lines.clear()
    return cells, rows, ident_rows


# --------------------------------------------------------------------------- main

def main(argv=None) -> int:
    from dfid_fmi.iterate import DEFAULT_LAW
    from dfid_fmi.zoo import ZOO

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-iter", type=int, default=15)
    ap.add_argument("--duration", type=float, default=20.0, help="target length [s]")
    ap.add_argument("--laws", default=",".join([DEFAULT_LAW, "adaptive-frf", "pt-fxlms", "plain-rpc"]),
                    help="columns: registered laws (LAW@label allowed) and plain-rpc")
    ap.add_argument("--plants", default=",".join(ZOO))
    ap.add_argument("--betas", default="0.5,0.7,1", help="plain-RPC steps tried per cell (the best is shown)")
    ap.add_argument("--lambdas", default=None,
                    help="plain-RPC regularizations λ (relative to σ²max) tried per cell, each with its own "
                         "identification (default 1e-3, or --set plain-rpc:epsilon=...)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="plants played at once in worker processes (the figures do not depend on it)")
    ap.add_argument("--out", default="results/zoo")
    ap.add_argument("--write-results", action="store_true",
                    help=f"also write zoo.md, zoo.csv and identification.csv into {RESULTS}")
    ap.add_argument("--set", action="append", metavar="LAW:OPTION=VALUE",
                    help="a law option, repeatable (LAW may carry a label: inverse-frf@small-eps:epsilon=1e-6; "
                         "plain-rpc:epsilon=1e-4 sets its lambda)")
    args = ap.parse_args(argv)
    options = _law_options(args.set)

    columns = args.laws.split(",")
    betas = [float(b) for b in args.betas.split(",")]
    lambdas = ([float(v) for v in args.lambdas.split(",")] if args.lambdas else
               [float(options.get("plain-rpc", {}).get("epsilon", 1e-3))])
    plants = args.plants.split(",")
    settings = dict(columns=columns, betas=betas, lambdas=lambdas, max_iter=args.max_iter, duration=args.duration, options=options,
                    buffered=args.jobs > 1)
    cells, rows, ident_rows = [], [], []
    load_start = load_average()
    t_all = time.perf_counter()
    if args.jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            results = list(pool.map(_run_plant, plants, [settings] * len(plants)))
    else:
        results = [_run_plant(name, settings) for name in plants]
    for c, r, i in results:
        cells += c
        rows += r
        ident_rows += i
    wall_all = time.perf_counter() - t_all

    table = _wide_table(cells, columns, args.max_iter)
    judged = [c for c in cells if c.get("passed") is not None]
    verdict = ""
    if judged:
        failed = [c for c in judged if not c["passed"]]
        verdict = (f"{DEFAULT_LAW} against plain RPC: {len(judged) - len(failed)} of {len(judged)} cells pass.\n"
                   + "".join(f"- {c['plant']} {c['target']}: {c['reason']}\n" for c in failed))
    ident = pd.DataFrame(ident_rows)
    if len(ident):
        ident = ident[["plant", "target", "identification", "model_nee_on"]
                      + [c for c in ident.columns if c not in ("plant", "target", "identification", "model_nee_on")]]
    ident_md = _md_table(list(ident.columns), [["-" if v is None or (isinstance(v, float) and np.isnan(v)) else v
                                                for v in rec] for rec in ident.itertuples(index=False)], left=4) \
        if len(ident) else ""
    legend = LEGEND.format(max_iter=args.max_iter, betas="{" + ", ".join(f"{b:g}" for b in betas) + "}",
                           lambdas="{" + ", ".join(f"{v:g}" for v in lambdas) + "}",
                           default=DEFAULT_LAW, margin=MARGIN_DB)
    print(table)
    print(verdict)
    md = (f"{_machine_line(wall_all, args.jobs, load_start)}\n\n{legend}\n\n{table}\n{verdict}\n"
          f"Identification per cell (model NEE: the default's on a fresh excitation, plain RPC's H1 on its own "
          f"record; n_taps: the FIR length, plain RPC's Welch segment):\n\n{ident_md}")
    targets_out = [Path(args.out)] + ([RESULTS] if args.write_results else [])
    for out in targets_out:
        out.mkdir(parents=True, exist_ok=True)
        _frame(rows).to_csv(out / "zoo.csv", index=False)
        ident.to_csv(out / "identification.csv", index=False)
        (out / "zoo.md").write_text(md)
    print(f"\ntotal wall time {wall_all:.0f} s; per cell: " +
          ", ".join(f"{c['plant']} {c['target']} {c['wall_s']:.0f} s" for c in cells), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
