"""Playback speed on the tool-exported FMUs of tests/tool_fmus: FmuRig's C fast loop against fmpy's.

For every FMU of tests/test_tool_fmus.py (same step, inputs and drive levels) plays one drive of
``--samples`` rows with ``playback="fast"`` and with ``playback="fmpy"`` (after one warm-up play
each), keeps the best of ``--repeats`` wall times, checks that the two responses are identical,
and writes benchmarks/results/tool_fmus.md and .csv (machine, date, commit, load average at the
start) with the time per step, the ratio fmpy / fast per FMU and its median per kind (the
exporting tool). Not a test: run it by hand,

    python benchmarks/bench_tool_fmus.py [--samples 20000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import importlib.util
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import commit  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def _cases():
    spec = importlib.util.spec_from_file_location("test_tool_fmus", ROOT / "tests" / "test_tool_fmus.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _best(fn, repeats):
    fn()  # warm-up (the first play of some FMUs pays a one-off set-up)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        y = fn()
        best = min(best, time.perf_counter() - t0)
    return best, y


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)

    load0 = os.getloadavg()
    started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    mod = _cases()
    rows = []
    for case in mod.CASES:
        kind = case.rel.split("/")[0]
        rec = {"fmu": case.rel, "kind": kind}
        try:
            times, ys = {}, {}
            for mode in ("fast", "fmpy"):
                with mod._rig(case, playback=mode) as rig:
                    drive = mod._drive(case, len(rig.inputs), a.samples, rig.step_size, seed=5)
                    times[mode], ys[mode] = _best(lambda: rig.play(drive), a.repeats)
            rec.update(samples=a.samples, fast_us_per_step=1e6 * times["fast"] / a.samples,
                       fmpy_us_per_step=1e6 * times["fmpy"] / a.samples, ratio=times["fmpy"] / times["fast"],
                       identical=bool(np.array_equal(ys["fast"], ys["fmpy"])), error="")
        except Exception as exc:  # noqa: BLE001 - record it and go on
            rec.update(samples=a.samples, fast_us_per_step=float("nan"), fmpy_us_per_step=float("nan"),
                       ratio=float("nan"), identical=False, error=f"{type(exc).__name__}: {exc}"[:200])
        rows.append(rec)
        print(f"{rec['fmu']:45s} fast {rec['fast_us_per_step']:9.2f} us/step  fmpy {rec['fmpy_us_per_step']:9.2f} "
              f"us/step  x{rec['ratio']:7.1f}  identical={rec['identical']} {rec['error']}", flush=True)
    load1 = os.getloadavg()

    OUT.mkdir(parents=True, exist_ok=True)
    fields = ["fmu", "kind", "samples", "fast_us_per_step", "fmpy_us_per_step", "ratio", "identical", "error"]
    with open(OUT / "tool_fmus.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.4g}" if isinstance(r[k], float) else r[k]) for k in fields})

    kinds = {}
    for r in rows:
        if np.isfinite(r["ratio"]):
            kinds.setdefault(r["kind"], []).append(r["ratio"])
    lines = [
        "# Playback speed on tool-exported FMUs: fast loop vs fmpy's loop",
        "",
        f"`python benchmarks/bench_tool_fmus.py --samples {a.samples} --repeats {a.repeats}`: best of {a.repeats} "
        f"plays of one {a.samples}-row drive per FMU (after a warm-up play), `FmuRig(playback=\"fast\")` against "
        "`FmuRig(playback=\"fmpy\")`.",
        "",
        f"- machine: {platform.node()}, {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}, "
        f"{platform.platform()}",
        f"- date: {started}; commit: {commit()}",
        f"- load average at start: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}; at the end: "
        f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} (a shared machine: the times are indicative)",
        "",
        "## Per kind (median ratio fmpy / fast)",
        "",
        "| kind | FMUs | median ratio | range |",
        "| --- | ---: | ---: | --- |",
    ]
    for kind, rs in kinds.items():
        lines.append(f"| {kind} | {len(rs)} | {statistics.median(rs):.1f} | {min(rs):.1f} – {max(rs):.1f} |")
    lines += ["", "## Per FMU", "",
              "| FMU | fast µs/step | fmpy µs/step | ratio | identical | error |",
              "| --- | ---: | ---: | ---: | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['fmu']} | {r['fast_us_per_step']:.2f} | {r['fmpy_us_per_step']:.2f} | {r['ratio']:.1f} | "
                     f"{'yes' if r['identical'] else 'no'} | {r['error']} |")
    (OUT / "tool_fmus.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT / 'tool_fmus.md'} and {OUT / 'tool_fmus.csv'}")


if __name__ == "__main__":
    main()
