"""Case 1 on a simple filtered-noise target: iterations to -40 dB per method and plant.

    python examples/case1_filtered_noise.py [--rms 0.015] [--cutoff 4] [--max-iter 100]

Target: 25 s at 1 kHz of zero-phase low-passed Gaussian noise around y_B = -0.05 m (energy
below --cutoff Hz). Model: the paper's way, normalized LMS FIR (1000 taps, 100 epochs) from 60 s
of 0-40 Hz noise at 2500 N rms on the plant itself. Laws at their defaults (mu_n = 1, beta = 1).
"""

import argparse
import time

import pandas as pd

import dfid_fmi
from dfid_fmi.identify import identify
from dfid_fmi.iterate import InverseFIR, InverseFRF, PTFxLMS, run_dfid
from dfid_fmi.iterate.stopping import StopRule
from dfid_fmi.report import markdown_table
from dfid_fmi.targets import filtered_noise_target


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rms", type=float, default=0.015, help="target dynamic rms [m]")
    ap.add_argument("--cutoff", type=float, default=4.0, help="target low-pass corner [Hz]")
    ap.add_argument("--max-iter", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    target = filtered_noise_target(25.0, 0.001, cutoff_hz=args.cutoff, rms=args.rms, seed=args.seed)
    rows = []
    for plant, linear in (("nonlinear", False), ("linear (k_J)", True)):
        with dfid_fmi.FmuRig(dfid_fmi.bundled_fmu(), inputs=["F"], outputs=["y"],
                             start_values={"linear": linear}) as rig:
            model = identify(rig, "lms", rms=2500.0, duration_s=60.0, band_hz=(0, 40), n_taps=1000, epochs=100)
            laws = (("pt-fxlms", PTFxLMS(1.0)), ("inverse-fir (LS inverse)", InverseFIR(1.0)),
                    ("inverse-fir (LMS inverse, paper)", InverseFIR(1.0, method="lms")),
                    ("inverse-frf", InverseFRF(1.0)))
            for name, law in laws:
                t0 = time.perf_counter()
                res = run_dfid(rig, target, law, model=model, stop=StopRule(max_iter=args.max_iter))
                rows.append({"plant": plant, "method": name, "model NEE [dB]": round(model.quality["fresh"], 1),
                             "iterations to -40 dB": (res.iterations_to_threshold if res.converged
                                                      else f"not in {len(res.log) - 1}"),
                             "best NEE [dB]": round(res.best_nee_db, 2),
                             "best NEE, mean removed [dB]": round(float(res.log.nee_dyn_db.min()), 2),
                             "rollbacks": int(res.log.event.fillna("").str.contains("rollback").sum()),
                             "wall [s]": round(time.perf_counter() - t0, 2)})
    print(f"target: {args.rms} m rms around -0.05 m, low-pass {args.cutoff} Hz, 25 s at 1 kHz (seed {args.seed})")
    print(markdown_table(pd.DataFrame(rows)))


if __name__ == "__main__":
    main()
