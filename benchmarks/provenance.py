"""Where a benchmark's figures come from: the commit (and whether the tree had uncommitted changes), the load.

The benchmarks write these next to their results, so a figure in the documentation can be traced to the run
that measured it on a machine that may be shared.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


#: what the benchmarks write: a change there does not change what they measure
RESULTS = "benchmarks/results/"


def commit() -> str:
    """``abc1234``, ``abc1234 (uncommitted changes)`` when tracked files other than the results files differ from
    it, or ``unknown``."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                capture_output=True, text=True).stdout.splitlines()
        dirty = [ln for ln in status if not ln[3:].startswith(RESULTS)]
        return rev + (" (uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def load_average() -> str:
    """The 1, 5 and 15 min load averages, e.g. ``0.52 1.10 1.83`` (other jobs on a shared machine slow a run)."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def single_threaded_numerics() -> None:
    """One BLAS/OpenMP thread per process (unless the environment sets it): a benchmark that plays cells in several
    processes on as many cores would otherwise run threads on top of them, which spin and wait for each other.
    Call before numpy is imported."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
