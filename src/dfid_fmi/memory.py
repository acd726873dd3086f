"""How much memory a run needs, said before anything is played, and refused when the machine has less.

A run holds its time histories whole: the target, the current drive and response, the error, the
best and the last test, the update law's spectra (complex, on a zero-padded grid) and the copies
made while the CSV files are written — each an array of ``rows`` float64 per channel. The estimate
is ``rows × (inputs + outputs) × 8 bytes × RUN_ARRAYS``, plus every test's drive and response when
the run keeps them all. It is a deliberately generous round figure, not a measurement: its job is to
turn a target that cannot fit (tens of millions of rows on many channels) into one line before the
rig is touched, instead of an out-of-memory kill halfway through. The budget is the memory the
system says is available (``MemAvailable`` in /proc/meminfo, else ``os.sysconf``);
``DFID_MEMORY_LIMIT`` sets another (``8G``, ``500M``; ``inf`` turns the check off).
"""

from __future__ import annotations

import math
import os
import sys

from .errors import DfidConfigError

__all__ = ["RUN_ARRAYS", "SAY_ABOVE_BYTES", "available_memory", "run_memory", "check_run_memory"]

#: arrays of ``rows`` float64 per channel a run holds at once (see the module docstring)
RUN_ARRAYS = 32
#: an estimate at least this large is said on stderr (smaller runs need no word)
SAY_ABOVE_BYTES = 100_000_000
_UNITS = {"": 1, "K": 1e3, "M": 1e6, "G": 1e9, "T": 1e12}


def available_memory() -> float | None:
    """Bytes of memory the system says are available now (None when it does not say)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _budget() -> tuple[float | None, str]:
    text = os.environ.get("DFID_MEMORY_LIMIT", "").strip()
    if not text:
        return available_memory(), "available"
    body = text.upper().rstrip("B")
    unit = body[-1:] if body[-1:] in _UNITS and body[-1:] else ""
    try:
        value = float(body[:-1] if unit else body) * _UNITS[unit]
    except ValueError:
        value = math.nan
    if not value > 0:
        raise DfidConfigError(f"the environment variable DFID_MEMORY_LIMIT={text!r} must be a size in bytes "
                              "(8000000000, 500M, 8G, or inf)", field="DFID_MEMORY_LIMIT")
    return value, "allowed by DFID_MEMORY_LIMIT"


def run_memory(rows: int, inputs: int, outputs: int, *, kept_tests: int = 0) -> float:
    """Estimated bytes a run of a ``rows``-row target needs (``kept_tests``: tests whose drive and response it keeps)."""
    per_array = float(rows) * (inputs + outputs) * 8
    return per_array * (RUN_ARRAYS + kept_tests)


def _gb(n: float) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e9 else f"{n / 1e6:.0f} MB"


def check_run_memory(rows: int, inputs: int, outputs: int, *, where: str, kept_tests: int = 0,
                     progress: bool = True) -> float:
    """Say the run's memory estimate (when large) and refuse a run the machine cannot hold; the estimate.

    Raises
    ------
    DfidConfigError
        The estimate exceeds the available memory (or ``DFID_MEMORY_LIMIT``); the message names the
        target (``where``), its rows and channels, both figures and what to change.
    """
    need = run_memory(rows, inputs, outputs, kept_tests=kept_tests)
    budget, what = _budget()
    shape = f"{rows:,} rows x {inputs + outputs} channels"
    if budget is not None and need > budget:
        raise DfidConfigError(f"{where}: the run needs about {_gb(need)} of memory ({shape}) but {_gb(budget)} are "
                              f"{what}; shorten the target (or play it in parts), or set DFID_MEMORY_LIMIT to allow "
                              "more", field="target")
    if progress and need >= SAY_ABOVE_BYTES:
        print(f"memory: the run needs about {_gb(need)} ({shape}"
              + (f"; {_gb(budget)} {what})" if budget is not None else ")"), file=sys.stderr, flush=True)
    return need
