"""How long the README's two set-up commands take here: the install, the whole suite (what CI runs), the fast subset.

Installs the checkout into a new virtual environment in a temporary folder (``python3 -m venv`` and
``pip install -e ".[test]"``, the README's first line), then runs ``python -m pytest`` and
``python -m pytest -m "not slow"`` in this checkout, one after the other, and writes
benchmarks/results/suite.md (machine, date, commit, load average at the start and the end of each
run, wall time, what the command said) and the README's sentence on these times (between its
``<!-- bench_suite -->`` markers). Not a test: run it by hand on a quiet machine,

    python benchmarks/bench_suite.py [--fast-only] [--no-setup]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import ROOT, commit, load_average  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "suite.md"
PARTIAL = OUT.with_name("suite.md.partial")         # the rows measured so far, while the bench runs
README = ROOT / "README.md"
RUNS = {"whole suite": [], "fast subset": ["-m", "not slow"]}
SETUP = 'python3 -m venv .venv && . .venv/bin/activate && pip install -e ".[test]"'
#: the README's lines that this bench rewrites
MARK = ("<!-- bench_suite -->", "<!-- /bench_suite -->")


def _setup() -> dict:
    """Wall time of the README's set-up line, into a new virtual environment in a temporary folder."""
    load = load_average()
    with tempfile.TemporaryDirectory(prefix="bench_suite_venv_") as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run(f'python3 -m venv {tmp}/.venv && . {tmp}/.venv/bin/activate && '
                              f'pip install --quiet -e "{ROOT}[test]"', shell=True, executable="/bin/bash",
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
    said = f"exit {proc.returncode}" + (f": {proc.stderr.strip().splitlines()[-1]}" if proc.returncode else "")
    return {"wall_s": wall, "summary": said, "rc": proc.returncode, "load_start": load, "load_end": load_average()}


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


def _write(started: str, revision: str, rows: list[str], path: Path = OUT) -> None:
    path.write_text("\n".join([
        f"Measured on {platform.platform()} ({os.cpu_count()} CPUs, Python {platform.python_version()}), "
        f"{started}, commit {revision}, by `python benchmarks/bench_suite.py`. The load averages (1, 5, 15 min) "
        "say whether other jobs shared the machine.",
        "",
        "| run | command | wall [s] | the command says | load at start | load at end |",
        "|---|---|---:|---|---|---|",
        *rows, ""]))


def _minutes(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m} min {s} s" if m else f"{s} s"


def _readme(started: str, revision: str, walls: dict) -> None:
    """The README's sentence on the set-up's and the suite's times, from this run."""
    text = README.read_text(encoding="utf-8")
    if MARK[0] not in text or MARK[1] not in text:
        print(f"bench_suite: README.md has no {MARK[0]} ... {MARK[1]} lines: not rewritten", file=sys.stderr)
        return
    said = {"set-up": "the first line took {}", "whole suite": "the second {}",
            "fast subset": 'the fast subset (`-m "not slow"`) {}'}
    parts = [said[k].format(_minutes(v)) for k, v in walls.items()]
    sentence = (f"On {os.cpu_count()} cores {', '.join(parts)} (`python benchmarks/bench_suite.py`, commit "
                f"{revision}, {started[:10]}; the load averages and the rest: "
                "[benchmarks/results/suite.md](benchmarks/results/suite.md)).")
    head, rest = text.split(MARK[0], 1)
    _, tail = rest.split(MARK[1], 1)
    README.write_text(f"{head}{MARK[0]}\n{sentence}\n{MARK[1]}{tail}", encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast-only", action="store_true", help="time the fast subset only")
    ap.add_argument("--no-setup", action="store_true", help="do not time the install into a new environment")
    a = ap.parse_args(argv)
    started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    revision = commit()                              # what the suite runs: before this bench writes anything
    runs = {k: v for k, v in RUNS.items() if not a.fast_only or v}
    rows, walls = [], {}
    if not (a.no_setup or a.fast_only):
        print(f"bench_suite: timing the set-up ({SETUP}, in a temporary folder)", file=sys.stderr, flush=True)
        r = _setup()
        print(f"bench_suite: set-up: {r['wall_s']:.0f} s, {r['summary']}", file=sys.stderr, flush=True)
        rows.append(f"| set-up | `{SETUP}` | {r['wall_s']:.0f} | {r['summary']} | {r['load_start']} | "
                    f"{r['load_end']} |")
        walls["set-up"] = r["wall_s"]
        _write(started, revision, rows, PARTIAL)
    for name, args in runs.items():
        print(f"bench_suite: timing the {name} (python -m pytest {' '.join(args)})", file=sys.stderr, flush=True)
        r = _time(args)
        print(f"bench_suite: {name}: {r['wall_s']:.0f} s, {r['summary']}", file=sys.stderr, flush=True)
        command = "python -m pytest" + "".join(f' {x}' if x.startswith("-") else f' "{x}"' for x in args)
        rows.append(f"| {name} | `{command}` | {r['wall_s']:.0f} | {r['summary']} | {r['load_start']} | "
                    f"{r['load_end']} |")
        walls[name] = r["wall_s"]
        _write(started, revision, rows, PARTIAL)     # after every run: a later failure loses nothing measured
    # suite.md and the README's sentence change together, at the end (the suite holds one to the other)
    PARTIAL.replace(OUT)
    if "set-up" in walls and "whole suite" in walls:
        _readme(started, revision, walls)
    print(f"bench_suite: wrote {OUT}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
