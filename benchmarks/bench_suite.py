"""How long the test suite takes here: the whole suite (what CI runs) and the fast subset (``-m "not slow"``).

Runs ``python -m pytest`` and ``python -m pytest -m "not slow"`` in this checkout, one after the other, and
writes benchmarks/results/suite.md (machine, date, commit, load average at the start and the end of each run,
wall time, pytest's own count line). Not a test: run it by hand on a quiet machine,

    python benchmarks/bench_suite.py [--fast-only]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import ROOT, commit, load_average  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "suite.md"
RUNS = {"whole suite": [], "fast subset": ["-m", "not slow"]}


def _time(args: list[str]) -> dict:
    """Wall time, pytest's last line and its exit code for ``python -m pytest ARGS`` in the checkout."""
    load = load_average()
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args], cwd=ROOT,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    for ln in proc.stdout.splitlines():              # what did not pass, named on the console
        if ln.startswith(("FAILED ", "ERROR ")):
            print(f"bench_suite:   {ln}", file=sys.stderr, flush=True)
    lines = [ln.strip("= ") for ln in proc.stdout.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
    return {"wall_s": wall, "summary": lines[-1] if lines else "(no summary line)", "rc": proc.returncode,
            "load_start": load, "load_end": load_average()}


def _write(started: str, revision: str, rows: list[str]) -> None:
    OUT.write_text("\n".join([
        f"Measured on {platform.platform()} ({os.cpu_count()} CPUs, Python {platform.python_version()}), "
        f"{started}, commit {revision}, by `python benchmarks/bench_suite.py`. The load averages (1, 5, 15 min) "
        "say whether other jobs shared the machine.",
        "",
        "| run | command | wall [s] | pytest says | load at start | load at end |",
        "|---|---|---:|---|---|---|",
        *rows, ""]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast-only", action="store_true", help="time the fast subset only")
    a = ap.parse_args(argv)
    started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    revision = commit()                              # what the suite runs: before this bench writes anything
    runs = {k: v for k, v in RUNS.items() if not a.fast_only or v}
    rows = []
    for name, args in runs.items():
        print(f"bench_suite: timing the {name} (python -m pytest {' '.join(args)})", file=sys.stderr, flush=True)
        r = _time(args)
        print(f"bench_suite: {name}: {r['wall_s']:.0f} s, {r['summary']}", file=sys.stderr, flush=True)
        command = "python -m pytest" + "".join(f' {x}' if x.startswith("-") else f' "{x}"' for x in args)
        rows.append(f"| {name} | `{command}` | {r['wall_s']:.0f} | {r['summary']} | {r['load_start']} | "
                    f"{r['load_end']} |")
        _write(started, revision, rows)              # after every run: a later failure loses nothing measured
    print(f"bench_suite: wrote {OUT}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
