"""Run ``dfid`` commands as processes of their own without paying Python's start-up for each one.

A process starting ``dfid`` imports numpy, scipy, pandas, numba and fmpy before the command does
anything: seconds of CPU that a test starting dozens of commands pays dozens of times. The server
here (``python -c`` with this worktree's ``src`` first on ``PYTHONPATH``) imports the command once
and forks one child per command; the child sets its working folder, sends its stdout and stderr
(file descriptors 1 and 2) to files, reads stdin from ``/dev/null`` and runs the console entry point
:func:`dfid_fmi.cli.console` with the command's arguments. Every command is thus a process of its
own with the exit code, output and signal handling it would have as ``dfid ...``: a test may
SIGKILL or SIGINT it by its pid (:meth:`ForkServer.start` returns it).

Protocol: one JSON line per command on the server's stdin, answered ``started <pid>`` on its stdout;
``exit <pid> <code>`` follows when the child ends (code as :func:`os.waitstatus_to_exitcode`:
negative for a signal).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
from concurrent.futures import Future
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

_SERVER = textwrap.dedent(r"""
    import json, os, selectors, sys, time, traceback
    import dfid_fmi.cli, dfid_fmi.spec, dfid_fmi.runner, dfid_fmi.campaign, dfid_fmi.external, dfid_fmi.report
    import dfid_fmi.describe, dfid_fmi.rig.fmu, dfid_fmi.identify, dfid_fmi.rpc, pandas

    def child(job):
        os.chdir(job["cwd"])
        os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
        for fd, name in ((1, "stdout"), (2, "stderr")):
            os.dup2(os.open(job[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
        sys.stdin = open(0, closefd=False)
        sys.argv = ["dfid"] + job["argv"]
        try:
            rc = dfid_fmi.cli.console()
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if exc.code is not None and not isinstance(exc.code, int):
                print(exc.code, file=sys.stderr)
        except BaseException:
            traceback.print_exc()
            rc = 1
        sys.stdout.flush(); sys.stderr.flush()
        os._exit(rc if isinstance(rc, int) else 0)

    answer = os.fdopen(os.dup(1), "w", buffering=1)         # the protocol's replies; fd 1 itself is the child's
    sel = selectors.DefaultSelector()
    sel.register(0, selectors.EVENT_READ)
    running, reading, pending = set(), True, b""
    while reading or running:
        if not reading:
            time.sleep(0.02)
        elif sel.select(timeout=0.02):
            data = os.read(0, 1 << 16)
            reading, pending = bool(data), pending + data
            while b"\n" in pending:
                line, pending = pending.split(b"\n", 1)
                sys.stdout.flush(); sys.stderr.flush()
                pid = os.fork()
                if pid == 0:
                    os.close(answer.fileno())
                    child(json.loads(line))
                running.add(pid)
                answer.write(f"started {pid}\n")
        while running:
            pid, status = os.waitpid(-1, os.WNOHANG)
            if pid == 0:
                break
            running.discard(pid)
            answer.write(f"exit {pid} {os.waitstatus_to_exitcode(status)}\n")
""")


def env() -> dict:
    """The environment of a ``dfid`` process in the tests: this worktree's package, one BLAS thread, no display."""
    return dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""),
                OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MPLBACKEND="Agg",
                PYTHONFAULTHANDLER="1")


class ForkServer:
    """A server process that forks ``dfid`` commands (see the module's docstring); use it as a context manager."""

    def __init__(self):
        self._proc = subprocess.Popen([sys.executable, "-c", _SERVER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      text=True, env=env())
        self._lock = threading.Lock()
        self._started: list[Future] = []
        self._exits: dict[int, Future] = {}
        self._reader = threading.Thread(target=self._read, name="forkserver reader", daemon=True)
        self._reader.start()

    def ended(self, pid: int) -> Future:
        """A future of the child's exit code (see :meth:`wait`)."""
        with self._lock:
            return self._exits.setdefault(pid, Future())

    def _read(self):
        for line in self._proc.stdout:
            kind, pid, *rest = line.split()
            if kind == "started":
                with self._lock:
                    self._exits[int(pid)] = Future()     # a new child (its pid may be an earlier child's, reaped)
                    self._started.pop(0).set_result(int(pid))
            else:
                self.ended(int(pid)).set_result(int(rest[0]))
        with self._lock:                       # the server is gone: nothing more will be answered
            for fut in self._started + [f for f in self._exits.values() if not f.done()]:
                fut.set_exception(RuntimeError(f"the fork server exited with {self._proc.wait()}"))
            self._started.clear()

    def start(self, argv, cwd, stdout, stderr) -> int:
        """Fork ``dfid argv...`` in ``cwd``, its output to the files ``stdout`` and ``stderr``: the child's pid."""
        fut = Future()
        with self._lock:
            self._started.append(fut)
            self._proc.stdin.write(json.dumps({"argv": [str(a) for a in argv], "cwd": str(cwd),
                                               "stdout": str(stdout), "stderr": str(stderr)}) + "\n")
            self._proc.stdin.flush()
        return fut.result(timeout=60)

    def done(self, pid: int) -> bool:
        """Whether the child has ended (and been reaped: its pid may belong to another process now)."""
        return self.ended(pid).done()

    def wait(self, pid: int, timeout: float | None = None) -> int:
        """The child's exit code (negative: the signal that ended it); TimeoutError when it runs longer."""
        return self.ended(pid).result(timeout=timeout)

    def close(self):
        """No more commands: the server exits once its children have."""
        if self._proc.stdin and not self._proc.stdin.closed:
            self._proc.stdin.close()
        self._proc.wait(timeout=120)
        self._reader.join(timeout=10)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
