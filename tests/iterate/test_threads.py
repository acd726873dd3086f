"""Threads for the rig-sized loops: results in order, errors raised, the same bits whatever the thread count."""

import multiprocessing
import os
import threading

import numpy as np
import pytest

from dfid_fmi.iterate import _threads
from dfid_fmi.errors import DfidConfigError


def test_run_all_returns_results_in_order_and_runs_the_first_call_in_this_thread(monkeypatch):
    monkeypatch.setenv("DFID_THREADS", "2")
    where = []

    def call(i):
        where.append((i, threading.current_thread() is threading.main_thread()))
        return i * i

    assert _threads.run_all([lambda i=i: call(i) for i in range(5)]) == [0, 1, 4, 9, 16]
    assert (0, True) in where and all(not main for i, main in where if i > 0)


def test_an_error_in_a_piece_is_raised_to_the_caller(monkeypatch):
    monkeypatch.setenv("DFID_THREADS", "2")

    def bad():
        raise RuntimeError("piece 2 failed")

    with pytest.raises(RuntimeError, match="piece 2 failed"):
        _threads.run_all([lambda: 1, bad])


@pytest.mark.parametrize("value", ["0", "two", "-3"])
def test_a_bad_thread_count_names_the_variable(monkeypatch, value):
    monkeypatch.setenv("DFID_THREADS", value)
    with pytest.raises(DfidConfigError, match="DFID_THREADS must be an integer >= 1"):
        _threads.n_threads()


def test_split_covers_the_range_in_contiguous_pieces():
    assert _threads.split(10, 3) == [(0, 3), (3, 7), (7, 10)]
    assert _threads.split(2, 5) == [(0, 1), (1, 2)]
    assert _threads.split(0, 2) == []


def _in_child(queue):
    queue.put(_threads.run_all([lambda: 1, lambda: 2, lambda: 3]))


def test_a_forked_child_gets_a_pool_of_its_own(monkeypatch):
    """A forked process (a local campaign pool) has none of the parent's threads: without a fresh pool
    its pieces would wait for ever."""
    monkeypatch.setenv("DFID_THREADS", "2")
    _threads.run_all([lambda: 0, lambda: 0])                   # the parent's pool exists
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_in_child, args=(queue,))
    child.start()
    child.join(30)
    assert child.exitcode == 0 and queue.get(timeout=1) == [1, 2, 3]


def test_a_campaign_workers_share_of_the_cores_sets_the_thread_count(monkeypatch):
    """Without DFID_THREADS, numba's thread count (which a campaign task sets to its worker's share of
    the cores) caps the threads, so two workers on two cores do not run four."""
    import numba

    monkeypatch.delenv("DFID_THREADS", raising=False)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        assert _threads.n_threads() == 1
    finally:
        numba.set_num_threads(old)
    assert _threads.n_threads() == min(old, len(os.sched_getaffinity(0)))
