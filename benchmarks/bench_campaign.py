"""Campaign scaling on Dask: the same N-case campaign on a loopback cluster of 1 and of 2 workers.

    python benchmarks/bench_campaign.py [--out DIR] [--cases 50] [--duration-s 40] [--max-iter 25]
                                        [--workers 1,2] [--repeats 1] [--wait-quiet 300] [--control]
                                        [--no-warmup]

The campaign (written to ``DIR/campaign.toml``): the bundled ``suspension`` FMU (copied to
``DIR/Suspension.fmu``, so that a rebuild of ``fmus/`` meanwhile cannot change its bytes) as two plants
(the cubic-spring one and ``linear = true``), ``ceil(N / 10)`` targets (``paper-like`` and
``broadband`` presets, each with its own seed, ``--duration-s`` long) and five update laws
(pt-fxlms, inverse-fir, inverse-frf, adaptive-frf, norm-optimal), as the first N explicit
``[[cases]]`` of plant x target x method: no two cases are the same. The threshold (-60 dB) is
reached by some cases and not by others, so a case plays 3 .. ``--max-iter`` + 1 tests (about
0.5 to 2 s each on an idle core); two models are identified (one per plant), in the campaign's
first phase.

Each worker count gets a fresh ``distributed.LocalCluster(n_workers=k, threads_per_worker=1,
processes=True, dashboard_address=None)`` with its scheduler on 127.0.0.1 and a fresh output
folder ``DIR/workers-k``; the time measured is that of ``run_campaign(..., scheduler=address)``
alone (the cluster is up before; its worker processes have not imported dfid_fmi yet, so each
pays that once inside the measured time, as on a real cluster). Before the first measurement a
one-case campaign runs (``--no-warmup`` skips it) so that on-disk caches (the FMU build, numba's
cache) are not charged to whichever run comes first. With ``--repeats R`` the worker counts are
interleaved R times and the ratio is given for the best and the median runs.

A ratio on a shared machine means nothing if other processes hold the CPUs: before each run the
benchmark waits (``--wait-quiet``, up to 300 s by default) until processes outside its own tree
use < 0.15 core, and for each run it reports the CPU used, in average cores, by its own main
process (client + scheduler + nannies), by its worker processes, and by every other process on
the machine (from psutil: the machine's busy time minus its own tree's).

``--control`` adds, for comparison, the same cases without Dask: the models identified first (not
timed), then the cases split round-robin over k fresh spawned processes calling the campaign's
own ``_case_task`` (numba threads per case as ``run_campaign``'s local pool sets them): the
machine's own speed-up on this work.

Prints one Markdown table: run (dask / plain), workers, wall seconds, cases ok (status not
``failed``), the sum of the cases' own wall_s, utilization = that sum / (workers x wall), the three
CPU loads and t / t1; the ratio t_k / t_1 of the best and of the median runs; then checks that
every run gives the same results frame (every column but ``wall_s``). Exit status 1 if they differ.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

PLANTS = {"nonlinear": "", "linear": "start = { linear = true }\n"}
METHODS = {"pt": 'law = "pt-fxlms"\nstep = 1.0\n', "fir": 'law = "inverse-fir"\nstep = 1.0\n',
           "frf": 'law = "inverse-frf"\nstep = 0.8\n', "afrf": 'law = "adaptive-frf"\n',
           "no": 'law = "norm-optimal"\n'}


def campaign_toml(n_cases: int, duration_s: float, max_iter: int, fmu: str = "suspension") -> str:
    """A campaign of ``n_cases`` distinct explicit cases (plant x target x method, in that order)."""
    per_target = len(PLANTS) * len(METHODS)
    n_targets = max(1, math.ceil(n_cases / per_target))
    parts = [f'[campaign]\nname = "bench"\nthreshold_db = -60.0\nmax_iter = {max_iter}\n']
    for name, extra in PLANTS.items():
        parts.append(f'[plants.{name}]\nfmu = "{fmu}"\ninputs = ["F"]\noutputs = ["y"]\n{extra}')
    targets = []
    for i in range(n_targets):
        preset = "paper-like" if i % 2 == 0 else "broadband"
        targets.append(f"t{i:02d}")
        parts.append(f'[targets.t{i:02d}]\npreset = "{preset}"\nduration_s = {duration_s}\nseed = {11 + i}\n')
    parts.append('[identification]\nmethod = "ls"\nrms = 2500.0\nduration_s = 20.0\nn_taps = 800\n')
    for name, body in METHODS.items():
        parts.append(f"[methods.{name}]\n{body}")
    combos = [(t, p, m) for t in targets for p in PLANTS for m in METHODS][:n_cases]
    for t, p, m in combos:
        parts.append(f'[[cases]]\nplant = "{p}"\ntarget = "{t}"\nmethod = "{m}"\n')
    return "\n".join(parts)


def _warmup(out: Path, duration_s: float) -> None:
    from dfid_fmi.campaign import run_campaign

    text = campaign_toml(1, min(duration_s, 5.0), 2, fmu="Suspension.fmu")
    path = out / "warmup.toml"
    path.write_text(text)
    run_campaign(path, out / "warmup", workers=1, progress=False)


def _cpu_s(t) -> float:
    return t.user + t.system


def _ours_cpu(me) -> float:
    """CPU seconds of this process and every process under it (live ones, and reaped children)."""
    import psutil

    t = me.cpu_times()
    total = _cpu_s(t) + t.children_user + t.children_system
    for child in me.children(recursive=True):
        try:
            c = child.cpu_times()
            total += _cpu_s(c) + c.children_user + c.children_system
        except psutil.Error:
            pass
    return total


def _busy_s() -> float:
    """CPU seconds the whole machine has spent busy (all cores)."""
    import psutil

    t = psutil.cpu_times()
    return sum(t) - t.idle - getattr(t, "iowait", 0.0)


class CpuMeter:
    """Over an interval: this process's CPU, its descendants' CPU, and the rest of the machine's (foreign)."""

    def __init__(self):
        import psutil

        self.me = psutil.Process()

    def __enter__(self):
        self.t0, self.busy0 = time.perf_counter(), _busy_s()
        self.main0, self.all0 = _cpu_s(self.me.cpu_times()), _ours_cpu(self.me)
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t0
        self.main = _cpu_s(self.me.cpu_times()) - self.main0
        self.ours = _ours_cpu(self.me) - self.all0
        self.foreign = max(0.0, _busy_s() - self.busy0 - self.ours)
        return False


def wait_quiet(max_wait_s: float, threshold: float = 0.15, window_s: float = 2.0) -> tuple[float, float]:
    """Wait (up to ``max_wait_s``) until other processes use less than ``threshold`` cores over ``window_s``.

    Returns (seconds waited, the last foreign load seen [cores])."""
    t0 = time.perf_counter()
    said = False
    while True:
        with CpuMeter() as m:
            time.sleep(window_s)
        load = m.foreign / m.wall
        waited = time.perf_counter() - t0
        if load < threshold or waited >= max_wait_s:
            return waited, load
        if not said:
            print(f"  other processes use {load:.2f} core(s): waiting (up to {max_wait_s:.0f} s) for a quiet "
                  "machine", file=sys.stderr, flush=True)
            said = True


def run_on_cluster(path: Path, out: Path, n_workers: int) -> tuple[CpuMeter, pd.DataFrame]:
    """The campaign on a fresh loopback LocalCluster of ``n_workers`` single-threaded worker processes."""
    from distributed import LocalCluster

    from dfid_fmi.campaign import run_campaign

    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as cluster:
        with CpuMeter() as meter:
            df = run_campaign(path, out, scheduler=cluster.scheduler_address, progress=False)
    return meter, df


def _plain_worker(toml: str, out: str, indices: list, threads: int, queue) -> None:
    """Control: cases run one after the other by ``_case_task`` in this (spawned) process, no Dask."""
    t0 = time.perf_counter()
    from dfid_fmi.campaign import _case_dir, _case_task, _resolve, load_campaign

    campaign = load_campaign(toml)
    _resolve(campaign)
    busy = 0.0
    for i in indices:
        case = campaign.cases[i]
        model = Path(out) / "models" / f"{case.model_key}.npz"
        busy += _case_task(case.spec, str(_case_dir(Path(out), case).resolve()), str(model), threads)["wall_s"]
    queue.put((time.perf_counter() - t0, busy))


def run_plain(path: Path, out: Path, n_procs: int) -> tuple[CpuMeter, float, pd.DataFrame]:
    """Control without Dask: the models identified first (not timed), then the cases split round-robin
    over ``n_procs`` fresh spawned processes started together (their imports timed, as a worker's)."""
    import multiprocessing as mp

    from dfid_fmi.campaign import _identify_task, _resolve, _results_frame, load_campaign

    campaign = load_campaign(path)
    _resolve(campaign)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    for case in campaign.cases:
        model = out / "models" / f"{case.model_key}.npz"
        if not model.is_file():
            _identify_task(case.spec, str(model))
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    idx = list(range(len(campaign.cases)))
    threads = max(1, (os.cpu_count() or 1) // n_procs)       # numba's threads per case: as run_campaign's pool
    procs = [ctx.Process(target=_plain_worker, args=(str(path), str(out), idx[j::n_procs], threads, queue))
             for j in range(n_procs)]
    with CpuMeter() as meter:
        for proc in procs:
            proc.start()
        results = [queue.get() for _ in procs]
        for proc in procs:
            proc.join()
    return meter, sum(r[1] for r in results), _results_frame(campaign, out)


def deterministic(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=["wall_s"]).sort_values("case").reset_index(drop=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: a temporary one)")
    parser.add_argument("--cases", type=int, default=50)
    parser.add_argument("--duration-s", type=float, default=40.0, help="target length [s]")
    parser.add_argument("--max-iter", type=int, default=25)
    parser.add_argument("--workers", default="1,2", help="worker counts, comma-separated (first = reference)")
    parser.add_argument("--repeats", type=int, default=1, help="rounds of all worker counts, interleaved")
    parser.add_argument("--wait-quiet", type=float, default=300.0, metavar="SECONDS",
                        help="before each run, wait up to this long for other processes to leave the CPUs "
                             "(0: do not wait); their load during each run is reported either way")
    parser.add_argument("--no-warmup", action="store_true")
    parser.add_argument("--control", action="store_true",
                        help="also run the cases without Dask, in as many plain spawned processes (the "
                             "machine's own parallel speed-up on this work, for comparison)")
    args = parser.parse_args(argv)
    try:
        import distributed  # noqa: F401
        import psutil  # noqa: F401  (a dependency of distributed)
    except ImportError:
        print("bench_campaign needs Dask distributed: pip install 'dfid-fmi[dask]'", file=sys.stderr)
        return 2
    tmp = None
    if args.out is None:
        tmp = tempfile.TemporaryDirectory(prefix="bench_campaign_")
        args.out = Path(tmp.name)
    args.out.mkdir(parents=True, exist_ok=True)
    # a copy of the bundled FMU next to the campaign file: a `dfid fmu build` elsewhere meanwhile (its zip
    # entries carry the build time) would change the FMU's bytes, hence every case's key, between runs
    import shutil

    from dfid_fmi.bundled import bundled_fmu

    shutil.copyfile(bundled_fmu("suspension", 2), args.out / "Suspension.fmu")
    path = args.out / "campaign.toml"
    path.write_text(campaign_toml(args.cases, args.duration_s, args.max_iter, fmu="Suspension.fmu"))
    counts = [int(w) for w in args.workers.split(",")]
    if not args.no_warmup:
        _warmup(args.out, args.duration_s)
    rows, frames = [], []
    kinds = ["dask"] + (["plain"] if args.control else [])
    for rep in range(args.repeats):
        for kind in kinds:
            for k in counts:
                out = args.out / f"{kind}-{k}"
                if out.exists():
                    shutil.rmtree(out)
                waited = wait_quiet(args.wait_quiet)[0] if args.wait_quiet > 0 else 0.0
                if kind == "dask":
                    meter, df = run_on_cluster(path, out, k)
                    busy = float(df["wall_s"].sum())
                else:
                    meter, busy, df = run_plain(path, out, k)
                frames.append((f"{kind} {k}", df))
                ok = int((df["status"] != "failed").sum())
                rows.append({"kind": kind, "workers": k, "wall_s": meter.wall, "cases_ok": f"{ok}/{len(df)}",
                             "busy_s": busy, "utilization": busy / (k * meter.wall),
                             "main_cpu": meter.main / meter.wall, "workers_cpu": (meter.ours - meter.main) / meter.wall,
                             "foreign": meter.foreign / meter.wall, "waited": waited})
                print(f"  round {rep + 1}, {kind}, {k} worker(s): {meter.wall:.1f} s, {ok}/{len(df)} ok, other "
                      f"processes {meter.foreign / meter.wall:.2f} core(s)", file=sys.stderr, flush=True)

    def walls(kind, k):
        return [r["wall_s"] for r in rows if r["kind"] == kind and r["workers"] == k]

    print(f"\n{args.cases} cases, targets {args.duration_s:g} s, max_iter {args.max_iter}; LocalCluster on "
          f"127.0.0.1, 1 thread per worker process; {os.cpu_count()} CPU(s)\n")
    print("| run | workers | wall s | cases ok | Σ case wall_s | utilization | CPU: main process "
          "| CPU: workers | CPU: other processes | ratio t/t1 |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        t1 = min(walls(r["kind"], counts[0]))
        print(f"| {r['kind']} | {r['workers']} | {r['wall_s']:.1f} | {r['cases_ok']} | {r['busy_s']:.1f} | "
              f"{r['utilization']:.0%} | {r['main_cpu']:.2f} | {r['workers_cpu']:.2f} | {r['foreign']:.2f} | "
              f"{r['wall_s'] / t1:.3f} |")
    print("\n(CPU columns: average cores busy during the run (main process: client + scheduler + nannies); "
          "utilization = Σ case wall_s / (workers × wall); ratio against the best run of the first worker count)")
    for kind in kinds:
        for k in counts[1:]:
            best = min(walls(kind, k)) / min(walls(kind, counts[0]))
            med = float(np.median(walls(kind, k)) / np.median(walls(kind, counts[0])))
            print(f"{kind}: ratio t{k}/t{counts[0]} = {best:.3f} (best of {args.repeats}), {med:.3f} (median)")
    ref = deterministic(frames[0][1])
    same = True
    for k, df in frames[1:]:
        try:
            pd.testing.assert_frame_equal(deterministic(df), ref)
        except AssertionError as exc:
            same = False
            print(f"\nresults differ between the runs {frames[0][0]} and {k}: {str(exc)[:2000]}")
    if same:
        print(f"results frames identical (all columns but wall_s) over all {len(frames)} runs")
    print(f"output: {args.out}" if tmp is None else "output: temporary folder, removed")
    if tmp is not None:
        tmp.cleanup()
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
