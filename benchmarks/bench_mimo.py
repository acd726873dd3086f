"""MIMO plants through the default `dfid run`: tests to −40 dB of the dynamic NEE on *every* channel.

    python benchmarks/bench_mimo.py [--out DIR] [--max-iter 15] [--duration 20]

Plants: the bundled FMUs `halfcar` (2×2: F_front, F_rear → y_front, y_rear) and `fullcar`
(4×4: F_fl, F_fr, F_rl, F_rr → y_fl, y_fr, y_rl, y_rr), both with cubic springs. Targets are made
the way the zoo's are (:mod:`dfid_fmi.zoo.targets`): the response of the FMU to a known drive
shaped so the response has the zoo's ``paper-like`` (content to 3 Hz) or ``broadband`` (to 15 Hz)
spectrum at a realistic suspension-travel level (RMS about rest: 12 mm paper-like, 6 mm
broadband, per output), faded in and out — an exact solution exists. Each cell is then one
`dfid run --fmu NAME --target CSV --stop-rule every` with nothing else (identification from the
target, the default law), and the table gives the tests to −40 dB (every channel), the model's
fresh-data NEE, its FIR length and the identification's rig time (seconds played, counted by
repeating the same deterministic identification on a counting rig).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

PLANTS = {
    "halfcar": (("F_front", "F_rear"), ("y_front", "y_rear"), 2000.0),
    "fullcar": (("F_fl", "F_fr", "F_rl", "F_rr"), ("y_fl", "y_fr", "y_rl", "y_rr"), 600.0),
}
LEVEL_M = {"paper-like": 0.012, "broadband": 0.006}
LOW_HZ = 0.3


class _Counting:
    """Counts the samples a rig plays."""

    def __init__(self, rig):
        self.rig, self.samples = rig, 0

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive):
        self.samples += np.asarray(drive).shape[0]
        return self.rig.play(drive)


def make_targets(name: str, duration_s: float, seed: int = 0) -> dict:
    """kind -> (drive, target) on the FMU ``name`` (see the module docstring)."""
    from dfid_fmi.runner import open_rig
    from dfid_fmi.spec import PlantSpec
    from dfid_fmi.zoo import targets as zt

    inputs, outputs, drive_rms = PLANTS[name]
    rig = open_rig(PlantSpec(name, inputs=inputs, outputs=outputs))
    n = int(round(duration_s / rig.step_size))
    rest_y = rig.play(np.zeros((64, len(inputs))))[0]
    zp = SimpleNamespace(inputs=inputs, outputs=outputs, drive_rms=[drive_rms] * len(inputs), low_hz=LOW_HZ,
                         rest=dict(zip(outputs, rest_y)),
                         response_rms={k: [v] * len(outputs) for k, v in LEVEL_M.items()})
    streams = np.random.SeedSequence([seed, 11]).spawn(1 + len(zt.TARGET_KINDS))
    h = zt._pilot_bla(zp, rig, n, np.random.default_rng(streams[0]))
    return {kind: zt._shaped(zp, rig, kind, h, n=n, rng=np.random.default_rng(s))
            for kind, s in zip(zt.TARGET_KINDS, streams[1:])}, rig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="folder for the targets and runs (default: a temporary one)")
    ap.add_argument("--max-iter", type=int, default=15)
    ap.add_argument("--duration", type=float, default=20.0, help="target length [s]")
    args = ap.parse_args(argv)
    from dfid_fmi.cli import main as dfid
    from dfid_fmi.io import write_timeseries_csv
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec

    out = Path(args.out or tempfile.mkdtemp(prefix="bench_mimo_"))
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    t_all = time.perf_counter()
    for name, (inputs, outputs, _) in PLANTS.items():
        made, rig = make_targets(name, args.duration)
        for kind, (_, target) in made.items():
            csv = write_timeseries_csv(out / f"{name}_{kind}.csv", np.arange(target.shape[0]) * rig.step_size,
                                       target, list(outputs))
            run = out / f"{name}_{kind}"
            t0 = time.perf_counter()
            code = dfid(["run", "--fmu", name, "--target", str(csv), "--stop-rule", "every",
                         "--max-iter", str(args.max_iter), "--out", str(run), "--overwrite"])
            wall = time.perf_counter() - t0
            summary = json.loads((run / "summary.json").read_text())
            counting = _Counting(rig)
            identify_model(IdentificationSpec(), counting, target, progress=False)
            import pandas as pd

            log = pd.read_csv(run / "log.csv")
            worst = log[[f"nee_dyn_db[{o}]" for o in outputs]].max(axis=1)
            rows.append({"plant": f"{name} ({len(inputs)}×{len(outputs)})", "target": kind,
                         "tests to -40 dB (every channel)": summary.get("iterations_to_threshold") or
                         f">{args.max_iter}",
                         "worst channel per test [dB]": " ".join(f"{v:.1f}" for v in worst),
                         "model fresh NEE [dB]": round(summary["model"]["quality"]["fresh"], 1),
                         "n_taps": summary["model"]["n_taps"],
                         "identification rig time [s]": round(counting.samples * rig.step_size, 1),
                         "exit": code, "wall [s]": round(wall, 1)})
            print(rows[-1], file=sys.stderr, flush=True)
    cols = list(rows[0])
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(str(r[c]) for c in cols) + " |")
    print(f"\ntotal wall {time.perf_counter() - t_all:.0f} s; runs in {out}")


if __name__ == "__main__":
    main()
