"""The zoo of held-out plants: the default law, adaptive-frf and pt-fxlms against a plain-RPC reference loop,
cell by cell (every plant of `dfid_fmi.zoo.ZOO` x every target of `zoo_targets(name)`).

    python benchmarks/bench_zoo.py [--plants a,b] [--laws lure-model,adaptive-frf,pt-fxlms,plain-rpc]
                                   [--max-iter 15] [--duration 20] [--betas 0.5,0.7,1] [--set LAW:OPTION=VALUE]
                                   [--out results/zoo] [--write-results]

The project's laws start the way `dfid run` does without `--model`: the default identification
(`spec.identify_model(IdentificationSpec(), rig, target)`: excitation derived from the target, within its
60 s of rig time), then the law from a zero drive. The plain-RPC column is the loop a test engineer sets up
by hand on an RPC-class system (`dfid_fmi.experiments.plain_rpc`): its own identification within the same
rig time (white pilot, then noise shaped like the drive the target needs, H1), then u += beta H+ e with a
Tikhonov inverse (lambda 1e-3 of the largest singular value squared), the best beta of `--betas` per cell.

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
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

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

    rec = RecordingRig(rig, limits)
    t0 = time.perf_counter()
    try:
        res = run_dfid(rec, target, make_law(law.split("@")[0], rig=rig, model=model, **(options or {})),
                       model=model, limits=limits, max_iter=max_iter, threshold_db=THRESHOLD_DB,
                       threshold_on="nee_dyn", stop_rule="every", progress=False)
    except DfidError as exc:
        return {"tests": None, "played": 0, "note": "n/a: " + str(exc).split(";")[0][:80],
                "wall_s": round(time.perf_counter() - t0, 2)}
    return {**_figures(res, rig.outputs, max_iter), "test_peak": rec.peak_ratio,
            "wall_s": round(time.perf_counter() - t0, 2)}


def _plain_rpc(rig, target, limits, max_iter, betas, options):
    """Plain RPC: one identification, then one run per beta. Returns (identification row, [run rows])."""
    import inspect

    from dfid_fmi.experiments.plain_rpc import identify_plain_rpc, plain_rpc

    options = dict(options or {})
    ident_keys = set(inspect.signature(identify_plain_rpc).parameters)
    t0 = time.perf_counter()
    ident = identify_plain_rpc(rig, target, limits=limits, **{k: v for k, v in options.items() if k in ident_keys})
    ident_wall = time.perf_counter() - t0
    runs = []
    for beta in betas:
        t1 = time.perf_counter()
        out = plain_rpc(rig, target, beta=beta, limits=limits, max_iter=max_iter, threshold_db=THRESHOLD_DB,
                        stop_rule="every", threshold_on="nee_dyn", identification=ident,
                        **{k: v for k, v in options.items() if k == "epsilon"})
        runs.append({"beta": beta, **_figures(out.result, rig.outputs, max_iter), "test_peak": out.test_peak_ratio,
                     "wall_s": round(time.perf_counter() - t1, 2)})
    return ident, ident_wall, runs


def _rank(row, max_iter: int):
    """Sort key of a plain-RPC run: fewest tests to the threshold, then the NEE at the checkpoints (late first)."""
    tests = row["tests"] if row["tests"] is not None else max_iter + 1
    return (tests,) + tuple(max(row[f"nee{n}_db"], THRESHOLD_DB) for n in reversed(CHECKPOINTS))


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
            header.append("β")
    header.append("verdict")
    rows = []
    for cell in cells:
        r = [cell["plant"], cell["target"]]
        for c in columns:
            v = cell["columns"].get(c)
            if v is None:
                r += [""] * (6 if c == "plain-rpc" else 5)
                continue
            na = str(v.get("note", "")).startswith("n/a")
            r += [_tests_text(v, max_iter), "" if na else _db_text(v.get("nee5_db")),
                  "" if na else _db_text(v.get("nee10_db")),
                  f"{v['ident_s']:.1f}", "-" if v.get("peak") is None else f"{v['peak']:.2f}"]
            if c == "plain-rpc":
                r.append(f"{v['beta']:g}")
        r.append({True: "ok", False: "**no**", None: ""}[cell.get("passed")])
        rows.append(r)
    return _md_table(header, rows)


LEGEND = (
    "Tests: tests to −40 dB of the dynamic NEE on every output channel (at most {max_iter}; `>n`: not reached in "
    "the n tests played; n/a: the law refused the plant). @5, @10: the best worst-channel dynamic NEE [dB] over "
    "tests ≤ 5 and ≤ 10; runs stop at −40 dB, so a value ≤ −40 means done. id [s]: identification rig time "
    "(every sample played). peak: the largest drive excursion over the plant's declared input range of every play, "
    "identification and tests (≤ 1 inside; `-`: the plant declares no range). plain-rpc: its own identification "
    "(white pilot, drive-shaped noise, H1) and u += β·H⁺e (Tikhonov, λ = 1e-3·σ²max) with the best β of {betas}. "
    "Verdict: {default} reaches −40 dB in no more tests than plain RPC and is no more than {margin:g} dB worse at "
    "tests 5 and 10 (both floored at −40 dB).")


def _machine_line(wall_s: float) -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).resolve().parent, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=Path(__file__).resolve().parent).stdout.strip()
        commit += " (uncommitted changes)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return (f"Measured on {platform.platform()} ({os.cpu_count()} CPUs), {datetime.date.today().isoformat()}, "
            f"commit {commit}; bench wall time {wall_s:.0f} s.")


# --------------------------------------------------------------------------- main

def main(argv=None) -> int:
    from dfid_fmi.experiments.plain_rpc import RecordingRig
    from dfid_fmi.iterate import DEFAULT_LAW, DriveLimits
    from dfid_fmi.spec import IdentificationSpec, identify_model
    from dfid_fmi.zoo import ZOO, zoo_rig, zoo_targets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-iter", type=int, default=15)
    ap.add_argument("--duration", type=float, default=20.0, help="target length [s]")
    ap.add_argument("--laws", default=",".join([DEFAULT_LAW, "adaptive-frf", "pt-fxlms", "plain-rpc"]),
                    help="columns: registered laws (LAW@label allowed) and plain-rpc")
    ap.add_argument("--plants", default=",".join(ZOO))
    ap.add_argument("--betas", default="0.5,0.7,1", help="plain-RPC steps tried per cell (the best is shown)")
    ap.add_argument("--out", default="results/zoo")
    ap.add_argument("--write-results", action="store_true",
                    help=f"also write zoo.md, zoo.csv and identification.csv into {RESULTS}")
    ap.add_argument("--set", action="append", metavar="LAW:OPTION=VALUE",
                    help="a law option, repeatable (LAW may carry a label: inverse-frf@small-eps:epsilon=1e-6; "
                         "plain-rpc:epsilon=1e-4 sets its lambda)")
    args = ap.parse_args(argv)
    options = _law_options(args.set)
    columns = args.laws.split(",")
    project_laws = [c for c in columns if c != "plain-rpc"]
    betas = [float(b) for b in args.betas.split(",")]
    cells, rows, ident_rows = [], [], []
    t_all = time.perf_counter()
    for name in args.plants.split(","):
        rig = zoo_rig(name)
        limits = DriveLimits.with_declared(None, rig)
        targets = zoo_targets(name, duration_s=args.duration)
        for kind, target in targets.items():
            t_cell = time.perf_counter()
            cell = {"plant": name, "target": kind, "columns": {}}
            if project_laws:
                counting = RecordingRig(rig, limits)
                t0 = time.perf_counter()
                model = identify_model(IdentificationSpec(), counting, target, progress=False)
                wall = time.perf_counter() - t0
                ident_rows.append({"plant": name, "target": kind, "identification": "default",
                                   "model_nee_db": round(model.quality["fresh"], 1), "model_nee_on": "fresh",
                                   "n_taps": model.n_taps, "rig_time_s": round(counting.rig_time_s, 1),
                                   "plays": counting.plays, "peak": counting.peak_ratio, "wall_s": round(wall, 1)})
                print(f"[{name} {kind}] default identification: model {model.quality['fresh']:.1f} dB, "
                      f"{model.n_taps} taps, {counting.rig_time_s:.0f} s of rig time in {counting.plays} plays "
                      f"({wall:.1f} s)", file=sys.stderr, flush=True)
                for law in project_laws:
                    run = _project_law(rig, target, model, law, limits, args.max_iter, options.get(law))
                    run.update(ident_s=counting.rig_time_s, peak=_peak(counting.peak_ratio, run.get("test_peak")))
                    cell["columns"][law] = run
                    rows.append({"plant": name, "target": kind, "column": law, "beta": None, "chosen": True,
                                 "ident_rig_time_s": round(counting.rig_time_s, 1), "ident_plays": counting.plays,
                                 **{k: v for k, v in run.items() if k not in ("ident_s",)}})
                    print(f"  {law:16s} -> {_tests_text(run, args.max_iter):>4s}  @5 {_db_text(run.get('nee5_db'))}"
                          f"  @10 {_db_text(run.get('nee10_db'))}  {run.get('note', '')}  ({run['wall_s']:.1f} s)",
                          file=sys.stderr, flush=True)
            if "plain-rpc" in columns:
                ident, wall, runs = _plain_rpc(rig, target, limits, args.max_iter, betas, options.get("plain-rpc"))
                m = ident.model
                ident_rows.append({"plant": name, "target": kind, "identification": "plain-rpc",
                                   "model_nee_db": round(m.quality["identification"], 1),
                                   "model_nee_on": "its record", "n_taps": ident.info["nperseg"],
                                   "rig_time_s": round(ident.rig_time_s, 1), "plays": ident.plays,
                                   "peak": ident.peak_ratio, "wall_s": round(wall, 1)})
                best = min(runs, key=lambda r: _rank(r, args.max_iter))
                for r in runs:
                    r.update(ident_s=ident.rig_time_s, peak=_peak(ident.peak_ratio, r.get("test_peak")))
                    rows.append({"plant": name, "target": kind, "column": "plain-rpc", "chosen": r is best,
                                 "ident_rig_time_s": round(ident.rig_time_s, 1), "ident_plays": ident.plays,
                                 **{k: v for k, v in r.items() if k != "ident_s"}})
                cell["columns"]["plain-rpc"] = best
                print(f"  {'plain-rpc':16s} -> " + ", ".join(
                    f"β {r['beta']:g}: {_tests_text(r, args.max_iter)} (@5 {_db_text(r['nee5_db'])}, "
                    f"@10 {_db_text(r['nee10_db'])})" for r in runs)
                    + f"  [H1 {m.quality['identification']:.1f} dB on its record, {ident.info['nperseg']} "
                      f"samples per segment; {wall + sum(r['wall_s'] for r in runs):.1f} s]",
                    file=sys.stderr, flush=True)
            default = cell["columns"].get(DEFAULT_LAW)
            plain = cell["columns"].get("plain-rpc")
            if default is not None and plain is not None:
                cell["passed"], cell["reason"] = _verdict(default, plain, args.max_iter)
            cell["wall_s"] = time.perf_counter() - t_cell
            print(f"  cell {time.perf_counter() - t_cell:.1f} s", file=sys.stderr, flush=True)
            cells.append(cell)
    wall_all = time.perf_counter() - t_all

    table = _wide_table(cells, columns, args.max_iter)
    judged = [c for c in cells if c.get("passed") is not None]
    verdict = ""
    if judged:
        failed = [c for c in judged if not c["passed"]]
        verdict = (f"{DEFAULT_LAW} against plain RPC: {len(judged) - len(failed)} of {len(judged)} cells pass.\n"
                   + "".join(f"- {c['plant']} {c['target']}: {c['reason']}\n" for c in failed))
    ident = pd.DataFrame(ident_rows)
    ident_md = _md_table(list(ident.columns), [["" if v is None or (isinstance(v, float) and np.isnan(v)) else v
                                                for v in rec] for rec in ident.itertuples(index=False)]) \
        if len(ident) else ""
    legend = LEGEND.format(max_iter=args.max_iter, betas="{" + ", ".join(f"{b:g}" for b in betas) + "}",
                           default=DEFAULT_LAW, margin=MARGIN_DB)
    print(table)
    print(verdict)
    md = (f"{_machine_line(wall_all)}\n\n{legend}\n\n{table}\n{verdict}\n"
          f"Identification per cell (model NEE: the default's on a fresh excitation, plain RPC's H1 on its own "
          f"record; n_taps: the FIR length, plain RPC's Welch segment):\n\n{ident_md}")
    targets_out = [Path(args.out)] + ([RESULTS] if args.write_results else [])
    for out in targets_out:
        out.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(rows).to_csv(out / "zoo.csv", index=False)
        ident.to_csv(out / "identification.csv", index=False)
        (out / "zoo.md").write_text(md)
    print(f"\ntotal wall time {wall_all:.0f} s; per cell: " +
          ", ".join(f"{c['plant']} {c['target']} {c['wall_s']:.0f} s" for c in cells), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
