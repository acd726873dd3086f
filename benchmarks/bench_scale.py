"""Scale: one MIMO DFID iteration on a 1 h record at 1 kHz (3.6 M samples), 4 inputs x 4 outputs.

    python benchmarks/bench_scale.py [--hours 1.0] [--sizes 25,300,3600]

Plant: four masses on springs and dampers to ground, neighbours coupled by springs, a force on
each mass and its displacement measured (a linear `PythonRig`: playback would otherwise dominate
the FMU case for reasons unrelated to the update laws). Model: the plant's exact 1000-tap FIR.
For each law (PT-Fx-LMS batch, regularized inverse FRF) and each record length, a fresh process
runs `run_dfid` for one update (iteration 0 + one iteration) and reports the seconds of the law's
set-up, of one play, of one correction, the whole wall time, and the process's peak resident
memory. Goal: <= 10 s per iteration (play + update) and <= 2 GB peak at 1 h.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import resource
import time

import numpy as np


def _plant():
    from dfid_fmi.rig.python_plants import linear_plant

    n = 4
    m, k, c, kc = 100.0, 4.0e4, 800.0, 1.5e4
    K = np.diag([k + 2 * kc] * n) - kc * (np.eye(n, k=1) + np.eye(n, k=-1))
    K[0, 0] -= kc
    K[-1, -1] -= kc
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m, -c / m * np.eye(n)]])
    b = np.vstack([np.zeros((n, n)), np.eye(n) / m])
    cc = np.hstack([np.eye(n), np.zeros((n, n))])
    return linear_plant(a, b, cc, inputs=[f"F{i + 1}" for i in range(n)], outputs=[f"x{i + 1}" for i in range(n)])


def _run(law_name, seconds, queue):
    from dfid_fmi import PythonRig
    from dfid_fmi.identify import LinearModel, numeric_linearization
    from dfid_fmi.iterate import InverseFRF, PTFxLMS, run_dfid

    h = 0.001
    rig = PythonRig(_plant())
    model = numeric_linearization(rig, n_taps=1000, amplitude=1.0)
    model = LinearModel(taps=model.taps, step_size=h, inputs=rig.inputs, outputs=rig.outputs)
    n = int(seconds / h)
    rng = np.random.default_rng(0)
    from scipy import signal

    sos = signal.butter(4, 5.0, fs=1 / h, output="sos")
    target = signal.sosfilt(sos, rng.standard_normal((n, 4)), axis=0) * 0.01
    law = PTFxLMS(1.0) if law_name == "pt-fxlms" else InverseFRF(1.0)
    rig.play(target[:10] * 0)            # compile outside the timing
    t1 = time.perf_counter()
    law.setup(model, target)
    t_setup = time.perf_counter() - t1
    t0 = time.perf_counter()
    res = run_dfid(rig, target, law, model=model, max_iter=1, threshold_db=-np.inf, progress=False)
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    response = rig.play(res.drive)
    t_play = time.perf_counter() - t1
    error = target - response
    del response
    t1 = time.perf_counter()
    law.correction(res.drive, error)
    t_corr = time.perf_counter() - t1
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    queue.put(dict(law=law_name, record_s=seconds, samples=n, setup_s=t_setup, play_s=t_play,
                   correction_s=t_corr, iteration_s=t_play + t_corr, run_dfid_wall_s=wall,
                   peak_rss_mb=peak_mb, nee_db=[round(float(v), 2) for v in res.log["nee_db"]]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="25,300,3600", help="record lengths in seconds")
    args = ap.parse_args(argv)
    ctx = mp.get_context("spawn")
    rows = []
    for seconds in [float(s) for s in args.sizes.split(",")]:
        for law in ("pt-fxlms", "inverse-frf"):
            q = ctx.Queue()
            p = ctx.Process(target=_run, args=(law, seconds, q))
            p.start()
            row = q.get()
            p.join()
            rows.append(row)
            print(f"{law:12s} {seconds:7.0f} s ({row['samples']:>9d} samples): set-up {row['setup_s']:6.2f} s, "
                  f"play {row['play_s']:6.2f} s, correction {row['correction_s']:6.2f} s -> iteration "
                  f"{row['iteration_s']:6.2f} s; run_dfid(1 update) {row['run_dfid_wall_s']:6.2f} s; "
                  f"peak RSS {row['peak_rss_mb']:7.0f} MB; NEE {row['nee_db']}", flush=True)
    big = [r for r in rows if r["record_s"] >= 3600]
    if big:
        ok = all(r["iteration_s"] <= 10 and r["peak_rss_mb"] <= 2048 for r in big)
        print(f"goal at 1 h (<= 10 s per iteration, <= 2 GB peak): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
