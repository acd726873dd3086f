"""Iterations to -40 dB (dynamic NEE) for every update law x zoo plant x target, with the
identification's cost — on plants the project was never tuned on.

    python benchmarks/bench_zoo.py [--max-iter 15] [--duration 20] [--laws a,b] [--plants a,b]
                                   [--out results/zoo]

Every cell starts the way `dfid run` does without `--model`: the default identification
(`spec.IdentificationSpec()`: excitation derived from the target), then the law from a zero
drive, threshold -40 dB on the dynamic NEE (target mean removed). The identification cost is
the rig time it played (seconds of excitation, probes included) and the number of plays.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd


class _Counting:
    """A rig proxy that counts the plays and the samples played (identification cost)."""

    def __init__(self, rig):
        self.rig, self.plays, self.samples = rig, 0, 0

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive, *args, **kwargs):
        self.plays += 1
        self.samples += int(np.shape(drive)[0])
        return self.rig.play(drive, *args, **kwargs)


def _identify(rig, target):
    from dfid_fmi.spec import IdentificationSpec, identify_model

    counting = _Counting(rig)
    t0 = time.perf_counter()
    model = identify_model(IdentificationSpec(), counting, target, progress=False)
    return model, counting.samples * rig.step_size, counting.plays, time.perf_counter() - t0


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


def _cell(rig, target, model, law, max_iter, options=None):
    from dfid_fmi.errors import DfidError
    from dfid_fmi.iterate import make_law, run_dfid

    t0 = time.perf_counter()
    try:
        res = run_dfid(rig, target, make_law(law.split("@")[0], rig=rig, model=model, **(options or {})), model=model,
                       max_iter=max_iter,
                       threshold_db=-40.0, threshold_on="nee_dyn", progress=False)
    except DfidError as exc:
        return {"iterations": "n/a", "best_nee_dyn_db": np.nan, "note": str(exc).split(";")[0][:80],
                "wall_s": round(time.perf_counter() - t0, 2)}
    it = res.iterations_to_threshold
    return {"iterations": it if it is not None else f">{len(res.log) - 1}",
            "best_nee_dyn_db": round(float(res.log["nee_dyn_db"].min()), 1), "note": res.stop_event or "",
            "wall_s": round(time.perf_counter() - t0, 2)}


def main(argv=None) -> int:
    from dfid_fmi.iterate import LAWS
    from dfid_fmi.report import markdown_table
    from dfid_fmi.zoo import ZOO, zoo_rig, zoo_targets

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-iter", type=int, default=15)
    ap.add_argument("--duration", type=float, default=20.0, help="target length [s]")
    ap.add_argument("--laws", default=",".join(sorted(LAWS)))
    ap.add_argument("--plants", default=",".join(ZOO))
    ap.add_argument("--out", default="results/zoo")
    ap.add_argument("--set", action="append", metavar="LAW:OPTION=VALUE",
                    help="a law option, repeatable (LAW may carry a label: inverse-frf@small-eps:epsilon=1e-6)")
    args = ap.parse_args(argv)
    options = _law_options(args.set)
    rows, ident_rows = [], []
    t_all = time.perf_counter()
    for name in args.plants.split(","):
        rig = zoo_rig(name)
        targets = zoo_targets(name, duration_s=args.duration)
        for kind, target in targets.items():
            model, rig_s, plays, wall = _identify(rig, target)
            ident_rows.append({"plant": name, "target": kind, "model_nee_fresh_db": round(model.quality["fresh"], 1),
                               "n_taps": model.n_taps, "rig_time_s": round(rig_s, 1), "plays": plays,
                               "wall_s": round(wall, 1)})
            print(f"[{name} {kind}] model {model.quality['fresh']:.1f} dB, {model.n_taps} taps, identification "
                  f"{rig_s:.0f} s of rig time in {plays} plays", file=sys.stderr, flush=True)
            for law in args.laws.split(","):
                row = {"plant": name, "target": kind, "law": law,
                       **_cell(rig, target, model, law, args.max_iter, options.get(law))}
                rows.append(row)
                print(f"  {law:16s} -> {row['iterations']} ({row['best_nee_dyn_db']} dB) {row['note']}",
                      file=sys.stderr, flush=True)
    table, ident = pd.DataFrame(rows), pd.DataFrame(ident_rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "zoo.csv", index=False)
    ident.to_csv(out / "identification.csv", index=False)
    wide = table.pivot_table(index=["plant", "target"], columns="law", values="iterations", aggfunc="first")
    print(markdown_table(wide.reset_index()))
    print()
    print(markdown_table(ident))
    print(f"\ntotal wall time {time.perf_counter() - t_all:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
