"""Iterations to -40 dB (target mean removed) per method x plant x target x case, in one run.

    python benchmarks/bench_convergence.py [--max-iter 20] [--seed 7] [--out results/convergence]
                                           [--noise-db 40] [--quick]

Plants: the bundled FMU with `linear=true` (k_J) and with the cubic spring (nonlinear), plus a
native-Python suspension with a smooth bump stop (not a polynomial: a check that the black-box
NARX approach is not riding on the cubic spring being exactly polynomial). Targets: the
`paper-like` and `broadband` presets with a seed not used while developing (default 7). Cases:
1 from a zero drive; 2 the converged case-1 drive zeroed over 5-7 s and 12-15 s; 3 the
converged case-1 drive with the target zeroed (returned to the ride height) there. The
threshold is on the *dynamic* NEE (`nee_dyn_db`). Every method sees the same LMS model (1000
taps, 60 s of 0-40 Hz noise at 2500 N rms) and the same identification record; none reads the
plant's equations. Locality: "outside Δ" is the change of the dynamic NEE outside the intervals
from the start drive to the final one (negative = better outside too, ~0 = untouched).

With --noise-db, case 1 is also run on a rig with seeded sensor noise at that SNR (40 dB: noise
RMS 1 % of the response RMS) and the NEE floor each method reaches is reported.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

INTERVALS = [(5.0, 7.0), (12.0, 15.0)]
METHODS = ["pt-fxlms", "inverse-fir", "inverse-frf", "pt-linesearch", "pt-cg", "norm-optimal", "refit-inverse",
           "nonlinear-model"]
BASELINES = {"pt-fxlms", "inverse-fir", "inverse-frf"}


def _outside_dyn_db(target, response, outside):
    d = target[outside] - target.mean(axis=0)
    e = (target - response)[outside]
    return float(10 * np.log10(np.sum(e ** 2) / np.sum(d ** 2)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-iter", type=int, default=20)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--noise-db", type=float, default=40.0, help="SNR of the noise table (0: skip it)")
    ap.add_argument("--out", default="results/convergence")
    ap.add_argument("--quick", action="store_true", help="8 s targets, 20 s identification: a smoke test")
    args = ap.parse_args(argv)

    import dfid_fmi
    from dfid_fmi.identify import identify
    from dfid_fmi.identify.narx import narx_for_rig
    from dfid_fmi.iterate import make_law, run_dfid
    from dfid_fmi.report import markdown_table
    from dfid_fmi.rig import NoisyRig
    from dfid_fmi.targets import blend_intervals, preset_target

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    h = 0.001
    dur = 8.0 if args.quick else args.duration
    intervals = [(2.0, 3.0), (5.0, 6.0)] if args.quick else INTERVALS
    id_s = 20.0 if args.quick else 60.0
    fmu = dfid_fmi.bundled_fmu("suspension")
    plants = {"linear": lambda: dfid_fmi.FmuRig(fmu, outputs=["y"], start_values={"linear": True}),
              "nonlinear": lambda: dfid_fmi.FmuRig(fmu, outputs=["y"]),
              "bump-stop (Python)": lambda: dfid_fmi.PythonRig("bump-stop")}
    targets = {p: preset_target(p, dur, h, seed=args.seed) for p in ("paper-like", "broadband")}
    rows, noise_rows = [], []
    t_all = time.perf_counter()
    for plant, make_rig in plants.items():
        rig = make_rig()
        model = identify(rig, "lms", rms=2500.0, duration_s=id_s, band_hz=(0, 40), n_taps=1000,
                         epochs=100 if not args.quick else 10)
        narx = narx_for_rig(rig, model)
        print(f"[{plant}] linear model NEE {model.quality['fresh']:.1f} dB, NARX model NEE "
              f"{narx.info['nee_db']:.1f} dB on the identification record", file=sys.stderr, flush=True)

        def law(name):
            extra = {"narx": narx} if name == "nonlinear-model" else {}
            if name == "inverse-frf":
                extra["band_hz"] = None   # correct at every frequency, like the other laws here
            return make_law(name, rig=rig, model=model, **extra)

        for preset, target in targets.items():
            base = None
            for case in ("1", "2", "3"):
                outside = np.ones(target.shape[0], dtype=bool)
                tgt, drive0 = target, None
                if case != "1":
                    t = np.arange(target.shape[0]) * h
                    for a, b in intervals:
                        outside &= ~((t >= a) & (t <= b))
                    if case == "2":
                        drive0 = blend_intervals(base, h, intervals, taper_s=0.25, baseline=0.0)
                    else:
                        drive0 = base
                        tgt = blend_intervals(target, h, intervals, taper_s=0.25, baseline=-0.05)
                case1 = {}
                for name in METHODS:
                    t0 = time.perf_counter()
                    res = run_dfid(rig, tgt, law(name), model=model, drive0=drive0, max_iter=args.max_iter,
                                   threshold_db=-40.0, threshold_on="nee_dyn", progress=False)
                    wall = time.perf_counter() - t0
                    row = {"plant": plant, "target": preset, "case": case, "method": name,
                           "iterations": res.iterations_to_threshold if res.converged
                           else f">{len(res.log) - 1}",
                           "best nee_dyn [dB]": round(float(res.log["nee_dyn_db"].min()), 1),
                           "wall [s]": round(wall, 2)}
                    if case != "1":
                        start = rig.play(drive0)
                        row["outside Δ [dB]"] = round(_outside_dyn_db(tgt, res.response, outside)
                                                      - _outside_dyn_db(tgt, start, outside), 1)
                    rows.append(row)
                    case1[name] = res
                    print(f"  {plant:20s} {preset:10s} case {case} {name:16s} -> {row['iterations']} "
                          f"({row['best nee_dyn [dB]']} dB, {wall:.1f} s)", file=sys.stderr, flush=True)
                if case == "1":
                    conv = [r for r in case1.values() if r.converged]
                    pool = conv or list(case1.values())
                    base = min(pool, key=lambda r: float(r.log["nee_dyn_db"].min())).drive
        if args.noise_db and plant == "nonlinear":
            for preset, target in targets.items():
                ref = np.sqrt(np.mean((target - target.mean(axis=0)) ** 2, axis=0))
                noisy = NoisyRig(rig, snr_db=args.noise_db, reference_rms=ref, seed=1)
                for name in METHODS:
                    # no threshold: run to max_iter to see the floor and whether it holds
                    res = run_dfid(noisy, target, law(name), model=model, max_iter=args.max_iter,
                                   threshold_db=-np.inf, progress=False)
                    nd = res.log["nee_dyn_db"].to_numpy()
                    first = next((i for i, v in enumerate(nd) if v <= -40), None)
                    clean_e = target - rig.play(res.drive)
                    noise_rows.append({"target": preset, "method": name,
                                       "first ≤ −40 dB (measured)": first if first is not None else f">{len(nd) - 1}",
                                       "measured NEE, median of last 5 [dB]": round(float(np.median(nd[-5:])), 1),
                                       "best drive, noise-free NEE [dB]": round(
                                           10 * np.log10(np.sum(clean_e ** 2) / np.sum((target - target.mean()) ** 2)), 1),
                                       "rollbacks": int(res.log["event"].fillna("").str.contains("rollback").sum())})
        rig.close()
    table = pd.DataFrame(rows)
    table.to_csv(out / "convergence.csv", index=False)
    pivot = table.pivot_table(index="method", columns=["plant", "target", "case"], values="iterations",
                              aggfunc="first").reindex(METHODS)
    pivot.columns = [f"{p} / {t} / case {c}" for p, t, c in pivot.columns]
    md = ["# Iterations to −40 dB NEE (target mean removed), max " + str(args.max_iter),
          "", markdown_table(table), "", "## method × cell", "",
          markdown_table(pivot, index=True, formatter=lambda v: str(v))]
    if noise_rows:
        md += ["", f"## Nonlinear plant, case 1, sensor noise at {args.noise_db:g} dB SNR", "",
               markdown_table(pd.DataFrame(noise_rows))]
    text = "\n".join(md)
    (out / "convergence.md").write_text(text)
    print(text)
    nl = table[table.plant == "nonlinear"]
    best = {m: nl[nl.method == m]["iterations"].tolist() for m in METHODS}
    ok = {m: all(isinstance(v, (int, np.integer)) and v <= 4 for v in its) for m, its in best.items()}
    print(f"\nmethods with <= 4 iterations on every nonlinear cell: {[m for m, v in ok.items() if v] or 'none'}")
    print(f"total wall time {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    main()
