"""A concurrent.futures executor that runs every task in its own fresh process.

A task that crashes its process (a segfaulting or leaking FMU) fails only itself, with
:class:`WorkerCrashed`; the other tasks and the caller go on. Processes are started with the
``spawn`` method, so nothing of the parent's state (loaded FMU libraries, threads) is inherited.
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import traceback
from concurrent.futures import Executor, Future
from multiprocessing.connection import wait

__all__ = ["IsolatedProcessExecutor", "WorkerCrashed", "RemoteError"]


class WorkerCrashed(RuntimeError):
    """The process running a task died without returning (crash, kill, out of memory)."""


class RemoteError(RuntimeError):
    """A task raised; the message carries its traceback from the worker process."""


def _child(conn, fn, args, kwargs):
    try:
        result = fn(*args, **kwargs)
        conn.send(("ok", result))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"))
    finally:
        conn.close()


class IsolatedProcessExecutor(Executor):
    """Run each submitted call in a new process, at most ``max_workers`` at a time."""

    def __init__(self, max_workers: int = 1):
        if max_workers < 1:
            raise ValueError("max_workers must be >= 1")
        self.max_workers = int(max_workers)
        self._ctx = mp.get_context("spawn")
        self._queue: list = []
        self._running: dict = {}
        self._lock = threading.Condition()
        self._shutdown = False
        self._thread = threading.Thread(target=self._manage, name="dfid-executor", daemon=True)
        self._thread.start()

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut = Future()
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit after shutdown")
            self._queue.append((fut, fn, args, kwargs))
            self._lock.notify_all()
        return fut

    def _start_some(self):
        while self._queue and len(self._running) < self.max_workers:
            fut, fn, args, kwargs = self._queue.pop(0)
            if not fut.set_running_or_notify_cancel():
                continue
            parent, child = self._ctx.Pipe(duplex=False)
            proc = self._ctx.Process(target=_child, args=(child, fn, args, kwargs), daemon=True)
            proc.start()
            child.close()
            self._running[proc.sentinel] = [proc, parent, fut, None]

    def _manage(self):
        while True:
            with self._lock:
                self._start_some()
                if self._shutdown and not self._queue and not self._running:
                    return
                if not self._running:
                    self._lock.wait(timeout=0.2)
                    continue
                entries = dict(self._running)
            conns = {e[1]: key for key, e in entries.items() if e[3] is None}
            ready = wait(list(entries) + list(conns), timeout=0.2)
            for obj in ready:  # read results first: a child blocks on a full pipe until read
                if obj in conns:
                    entry = entries[conns[obj]]
                    try:
                        entry[3] = obj.recv()
                    except (EOFError, OSError):
                        entry[3] = ("eof",)
            for obj in ready:
                if obj in entries:
                    self._finish(obj)

    def _finish(self, key):
        with self._lock:
            proc, conn, fut, msg = self._running.pop(key)
        if msg is None:
            try:
                if conn.poll():
                    msg = conn.recv()
            except (EOFError, OSError):
                msg = None
        if msg == ("eof",):
            msg = None
        proc.join()
        conn.close()
        if msg is None:
            code = proc.exitcode
            how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
            fut.set_exception(WorkerCrashed(f"the worker process died ({how}) before returning"))
        elif msg[0] == "ok":
            fut.set_result(msg[1])
        else:
            fut.set_exception(RemoteError(msg[1]))

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False):
        with self._lock:
            self._shutdown = True
            if cancel_futures:
                for fut, *_ in self._queue:
                    fut.cancel()
                self._queue.clear()
            self._lock.notify_all()
        if wait:
            self._thread.join()
