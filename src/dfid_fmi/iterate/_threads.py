"""Independent pieces of one rig-sized computation run on the machine's cores, in threads.

The pieces are compiled loops (numba ``nogil``) or numpy/scipy calls that release the GIL, so they
run at once; the calling thread runs the first piece itself. No two pieces write the same memory,
and each piece does what the serial loop did in the same order, so the results do not depend on
the number of threads (bit for bit).

``DFID_THREADS`` (an integer ≥ 1) sets the number of threads; by default, numba's thread count
(``numba.get_num_threads()``: a campaign sets it to its workers' share of the cores), at most the
cores this process may run on. Ctrl-C reaches the caller once its own piece is done (seconds at
most on rig-sized records); the other pieces finish in the background.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

from ..errors import DfidConfigError

__all__ = ["n_threads", "run_all", "split"]

_pool: ThreadPoolExecutor | None = None
_pool_size = 0


def n_threads() -> int:
    """Threads a chunked computation uses: ``DFID_THREADS`` if set, else numba's thread count (a campaign's
    share of the cores per worker), at most the cores this process may use."""
    value = os.environ.get("DFID_THREADS", "").strip()
    if value:
        try:
            n = int(value)
        except ValueError:
            n = 0
        if n < 1:
            raise DfidConfigError(f"DFID_THREADS must be an integer >= 1, got {value!r}", field="DFID_THREADS")
        return n
    import numba

    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                     # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, numba.get_num_threads()))


def _executor(workers: int) -> ThreadPoolExecutor:
    global _pool, _pool_size
    if _pool is None or _pool_size < workers:
        if _pool is not None:
            _pool.shutdown(wait=False)
        _pool, _pool_size = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="dfid"), workers
    return _pool


def _forget_pool_in_child():
    """A forked child has none of the parent's threads: its pool starts afresh."""
    global _pool, _pool_size
    _pool, _pool_size = None, 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool_in_child)


def run_all(calls) -> list:
    """Run the callables ``calls`` (independent: no two write the same memory) at once, ``n_threads()``
    at a time, the first in this thread; their results in order. An exception of one is raised here."""
    calls = list(calls)
    threads = n_threads()
    if len(calls) <= 1 or threads == 1:
        return [call() for call in calls]
    futures = [_executor(threads - 1).submit(call) for call in calls[1:]]
    first = calls[0]()
    return [first] + [future.result() for future in futures]


def split(n: int, parts: int) -> list:
    """``parts`` contiguous ranges (lo, hi) covering 0 … n, as equal as can be (empty ones left out)."""
    parts = max(1, min(int(parts), n))
    edges = [round(i * n / parts) for i in range(parts + 1)]
    return [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:]) if hi > lo]
