"""A concurrent.futures executor whose worker processes are isolated and recycled.

Every worker is a fresh ``spawn``-ed process (nothing of the parent's state, loaded FMU libraries
or threads, is inherited) that runs at most ``tasks_per_worker`` tasks one after the other and is
then replaced, so a leaking FMU cannot accumulate. A task that kills its process (a segfaulting
FMU, the OOM killer) fails only itself, with :class:`WorkerCrashed`; a new worker takes its place
and the other tasks go on.

A worker ends quietly as soon as its parent is gone (killed with SIGKILL, say): a watcher thread
waits on the parent's sentinel and exits the process, so no orphan goes on computing a task nobody
will collect, nor prints a ``BrokenPipeError`` traceback when it tries to send the result back.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
import traceback
from concurrent.futures import Executor, Future
from multiprocessing.connection import wait

from .errors import RemoteError, WorkerCrashed

__all__ = ["IsolatedProcessExecutor", "WorkerCrashed", "RemoteError"]


def _exit_with_parent() -> None:
    """In a worker: exit at once, without a word, when the parent process is gone."""
    parent = mp.parent_process()
    if parent is None:
        return

    def watch():
        wait([parent.sentinel])
        os._exit(0)

    threading.Thread(target=watch, name="dfid-parent-watch", daemon=True).start()


def _worker_main(conn):
    _exit_with_parent()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        fn, args, kwargs = msg
        try:
            reply = ("ok", fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
            reply = ("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        try:
            conn.send(reply)
        except (BrokenPipeError, ConnectionResetError, EOFError):
            os._exit(0)                        # the parent is gone: nobody to tell
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
            try:
                conn.send(("error", f"cannot send the result back: {exc}"))
            except OSError:
                os._exit(0)


class _Worker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.future = None
        self.done = 0


class IsolatedProcessExecutor(Executor):
    """Run submitted calls in isolated worker processes, at most ``max_workers`` at a time.

    Parameters
    ----------
    max_workers : int
    tasks_per_worker : int
        Tasks a worker runs before it is replaced (1: a fresh process for every task).
    """

    def __init__(self, max_workers: int = 1, tasks_per_worker: int = 4):
        if max_workers < 1 or tasks_per_worker < 1:
            raise ValueError("max_workers and tasks_per_worker must be >= 1")
        self.max_workers = int(max_workers)
        self.tasks_per_worker = int(tasks_per_worker)
        self._ctx = mp.get_context("spawn")
        self._queue: list = []
        self._workers: list = []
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

    def _assign(self):
        while self._queue:
            idle = [w for w in self._workers if w.future is None]
            if not idle:
                if len(self._workers) >= self.max_workers:
                    return
                idle = [_Worker(self._ctx)]
                self._workers.append(idle[0])
            fut, fn, args, kwargs = self._queue.pop(0)
            if not fut.set_running_or_notify_cancel():
                continue
            w = idle[0]
            try:
                w.conn.send((fn, args, kwargs))
                w.future = fut
            except Exception as exc:  # noqa: BLE001 - unpicklable task or dead worker
                fut.set_exception(RemoteError(f"cannot send the task to a worker: {exc}"))

    def _retire(self, w):
        try:
            w.conn.send(None)
        except (OSError, EOFError):
            pass
        w.proc.join(timeout=10)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join()
        w.conn.close()
        self._workers.remove(w)

    def _manage(self):
        while True:
            with self._lock:
                self._assign()
                busy = [w for w in self._workers if w.future is not None]
                if self._shutdown and not self._queue and not busy:
                    for w in list(self._workers):
                        self._retire(w)
                    return
                if not busy:
                    self._lock.wait(timeout=0.2)
                    continue
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=0.2))
            with self._lock:
                for w in busy:
                    if w.conn in ready:
                        try:
                            status, value = w.conn.recv()
                        except (EOFError, OSError):
                            self._crashed(w)       # the pipe closed: the process is gone
                            continue
                        fut, w.future = w.future, None
                        w.done += 1
                        if status == "ok":
                            fut.set_result(value)
                        else:
                            fut.set_exception(RemoteError(value))
                        if w.done >= self.tasks_per_worker:
                            self._retire(w)
                    elif w.proc.sentinel in ready:
                        self._crashed(w)

    def _crashed(self, w):
        w.proc.join(timeout=10)
        if w.proc.is_alive():
            w.proc.kill()
            w.proc.join()
        code = w.proc.exitcode
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        fut, w.future = w.future, None
        w.conn.close()
        self._workers.remove(w)
        if fut is not None:
            fut.set_exception(WorkerCrashed(f"the worker process died ({how}) before returning"))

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
