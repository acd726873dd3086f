"""MIMO DFID on the bundled 2x2 half car: per-method iterations to -40 dB and per-channel figures.

    python examples/halfcar_2x2.py [--out results/halfcar] [--duration 25]

Targets: front and rear suspension displacement, two independent `paper-like` presets (seeds 0
and 1). Model: MIMO least-squares FIR (2000 taps) from 60 s of uncorrelated 0-40 Hz noise at
2000 N rms on both actuators. Stop rule: every channel at or below -40 dB.
"""

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import dfid_fmi  # noqa: E402
from dfid_fmi.identify import identify  # noqa: E402
from dfid_fmi.iterate import InverseFRF, PTFxLMS, run_dfid  # noqa: E402
from dfid_fmi.iterate.stopping import StopRule  # noqa: E402
from dfid_fmi.report import markdown_table  # noqa: E402
from dfid_fmi.targets import preset_target  # noqa: E402


def per_channel_figure(res, title, path):
    t = res.time
    fig, ax = plt.subplots(4, 2, figsize=(13, 10), constrained_layout=True)
    for j, name in enumerate(res.inputs):
        ax[0, j].plot(t, res.drive[:, j], lw=0.7)
        ax[0, j].set_title(f"drive {name}")
        ax[0, j].set_ylabel("N")
    for j, name in enumerate(res.outputs):
        ax[1, j].plot(t, 1e3 * res.target[:, j], "k", lw=0.8, label="target")
        ax[1, j].plot(t, 1e3 * res.response[:, j], "--", lw=0.8, label="response")
        ax[1, j].set_title(f"{name}")
        ax[1, j].set_ylabel("mm")
        ax[1, j].legend(fontsize=8)
        ax[2, j].plot(t, 1e3 * (res.target[:, j] - res.response[:, j]), lw=0.7)
        ax[2, j].set_title(f"error {name}")
        ax[2, j].set_ylabel("mm")
        ax[2, j].set_xlabel("time [s]")
        ax[3, j].plot(res.log["iteration"], res.log[f"nee_db[{name}]"], "o-", ms=3, label=name)
        ax[3, j].plot(res.log["iteration"], res.log["nee_db"], "s--", ms=2, label="total")
        ax[3, j].axhline(-40, color="r", ls="--")
        ax[3, j].set_xlabel("iteration")
        ax[3, j].set_ylabel("NEE [dB]")
        ax[3, j].legend(fontsize=8)
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/halfcar")
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--max-iter", type=int, default=100)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    h = 0.001
    target = np.hstack([preset_target("paper-like", args.duration, h, seed=0),
                        preset_target("paper-like", args.duration, h, seed=1)])
    rows = []
    for plant, linear in (("nonlinear", False), ("linear", True)):
        with dfid_fmi.FmuRig(dfid_fmi.bundled_fmu("halfcar"), outputs=["y_front", "y_rear"],
                             start_values={"linear": linear}) as rig:
            model = identify(rig, "ls", rms=2000.0, duration_s=60.0, band_hz=(0, 40), n_taps=2000)
            for name, law in (("pt-fxlms", PTFxLMS(1.0)), ("inverse-frf (Tikhonov)", InverseFRF(1.0)),
                              ("inverse-frf (SVD)", InverseFRF(1.0, regularization="svd"))):
                t0 = time.perf_counter()
                res = run_dfid(rig, target, law, model=model, stop=StopRule(max_iter=args.max_iter, rule="every"))
                i = res.iterations_to_threshold
                best = res.log.iloc[res.best_iteration]
                rows.append({"plant": plant, "method": name, "model NEE [dB]": round(model.quality["fresh"], 1),
                             "iterations to -40 dB (every channel)": i if i is not None else f"not in {len(res.log) - 1}",
                             "NEE y_front [dB]": round(best["nee_db[y_front]"], 2),
                             "NEE y_rear [dB]": round(best["nee_db[y_rear]"], 2),
                             "wall [s]": round(time.perf_counter() - t0, 2)})
                slug = f"{plant}_{name.split()[0]}{'_svd' if 'SVD' in name else ''}"
                per_channel_figure(res, f"half car 2x2, {plant} plant, {name}", out / f"halfcar_{slug}.png")
    table = pd.DataFrame(rows)
    md = markdown_table(table)
    (out / "halfcar_2x2.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
