"""A rig that is an external program: any test controller or simulator, run once per test.

``CommandRig("play {drive} {response}", ...)`` writes each drive to a file (CSV with ``time``
first, or RPC III ``.drv`` when the command's ``{drive}`` is asked for as ``{drive_drv}``), runs
the command with the file names substituted (no shell: the command is split like a shell line),
and reads the response file it wrote (CSV or RPC III, by suffix), validated like any measured
response: channels, time step, length and finite values.

Every way the command can fail — it cannot be started, exits non-zero, writes no response file
or a malformed one, or runs longer than its timeout — is a :class:`RigCommandError` naming the
command, the test and the files, so that a run can say it in one line and keep every test played
before it. The command runs in a session of its own (its own process group): on a timeout or
Ctrl-C the whole group is killed, so a shell script's children do not outlive it. Its stdout and
stderr go to ``play_NNNN_log.txt`` next to the drive (a file, not a pipe, so a child that keeps
the pipe open cannot hold up the run). Without an explicit timeout a play may take
:func:`default_timeout` of the drive's duration: a hung controller ends the run instead of
waiting forever, and any real test (which plays in about its duration) fits many times over.
"""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import time as _time
from pathlib import Path

from ..errors import DfidConfigError, RigCommandError, StepError, TimeSeriesError
from .base import Rig

__all__ = ["CommandRig", "RigCommandError", "default_timeout", "TIMEOUT_FACTOR", "TIMEOUT_MARGIN_S"]

#: a play may last this many times the drive's duration, plus :data:`TIMEOUT_MARGIN_S`, unless told otherwise
TIMEOUT_FACTOR = 10.0
#: the fixed part of the default timeout [s]: the controller's start-up, loading the drive, writing the response
TIMEOUT_MARGIN_S = 60.0
#: after a timeout the group is sent SIGTERM, then SIGKILL when it is still there this much later [s]
_KILL_GRACE_S = 2.0


def default_timeout(duration_s: float) -> float:
    """The longest a play of a drive of ``duration_s`` seconds may take by default [s]:
    ``TIMEOUT_FACTOR × duration + TIMEOUT_MARGIN_S``."""
    return TIMEOUT_FACTOR * float(duration_s) + TIMEOUT_MARGIN_S


def _kill_group(proc: subprocess.Popen) -> None:
    """End the command's whole process group: SIGTERM, then SIGKILL after a grace period."""
    for sig, grace in ((signal.SIGTERM, _KILL_GRACE_S), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            continue
        if sig == signal.SIGTERM:          # the leader is gone; its children may not be
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        return


def _tail(path: Path, n: int = 3, width: int = 200) -> str:
    """The last ``n`` non-empty lines of the command's log, joined, at most ``width`` characters."""
    try:
        with open(path, "rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 4096))
            lines = [ln.strip() for ln in f.read().decode("utf-8", "replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    text = " | ".join(lines[-n:])
    return text if len(text) <= width else "..." + text[-(width - 3):]


_INTERPRETERS = ("python", "sh", "bash", "dash", "zsh", "env", "perl", "ruby", "node", "rscript", "matlab", "octave")


def _program(argv) -> str:
    """The command's program by its file name, with its script when the program is an interpreter."""
    name = Path(argv[0]).name
    if len(argv) > 1 and name.lower().rstrip("0123456789.").startswith(_INTERPRETERS):
        return f"{name} {Path(argv[1]).name}"
    return name


class CommandRig(Rig):
    """Play each drive by running an external command.

    Parameters
    ----------
    command : str
        Command line with ``{drive}`` (a CSV drive file to read), or ``{drive_drv}`` (the same as
        RPC III .drv), and ``{response}`` (the CSV — or ``{response_rsp}``: RPC III .rsp — file to write).
    inputs, outputs : sequence of str
        Drive and response channel names.
    step_size : float
        Time step [s]; ``start_time`` the time of row 0 [s].
    workdir : path
        Where the drive and response files of every play are kept (``play_NNNN_drive.csv`` ...).
    timeout_s : float, optional
        Longest a play may take [s] (default: :func:`default_timeout` of the drive's duration).
    first_test : int
        The number of the first test this rig plays (the tests recorded before it): names its files
        and messages.
    """

    def __init__(self, command: str, inputs, outputs, step_size: float, workdir, *, start_time: float = 0.0,
                 timeout_s: float | None = None, first_test: int = 0):
        try:
            self.argv = shlex.split(command)
        except ValueError as exc:
            raise DfidConfigError(f"--rig-command {command!r}: {exc}", field="rig_command") from None
        text = " ".join(self.argv)
        if not self.argv or "{response" not in text or "{drive" not in text:
            raise DfidConfigError(f"--rig-command must name {{drive}} (or {{drive_drv}}) and {{response}} (or "
                                  f"{{response_rsp}}), got {command!r}", field="rig_command")
        if timeout_s is not None and not (float(timeout_s) > 0 and float(timeout_s) < float("inf")):
            raise DfidConfigError(f"--timeout must be a positive number of seconds, got {timeout_s}", field="timeout")
        self.command = command
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)
        self.step_size, self.start_time = float(step_size), float(start_time)
        self.workdir = Path(workdir)
        self.timeout_s = None if timeout_s is None else float(timeout_s)
        self.plays = int(first_test)

    def timeout_for(self, n_rows: int) -> float:
        """The longest the play of a drive of ``n_rows`` rows may take [s]."""
        return self.timeout_s if self.timeout_s is not None else default_timeout(n_rows * self.step_size)

    def _play(self, drive):
        from ..io import read_response, write_timeseries

        self.workdir.mkdir(parents=True, exist_ok=True)
        n = self.plays
        text = " ".join(self.argv)
        drive_path = self.workdir / f"play_{n:04d}_drive.{'drv' if '{drive_drv}' in text else 'csv'}"
        resp_path = self.workdir / f"play_{n:04d}_response.{'rsp' if '{response_rsp}' in text else 'csv'}"
        log_path = self.workdir / f"play_{n:04d}_log.txt"
        resp_path.unlink(missing_ok=True)
        write_timeseries(drive_path, self.time(drive.shape[0]), drive, self.inputs)
        names = {"drive": drive_path, "drive_drv": drive_path, "response": resp_path, "response_rsp": resp_path}
        argv = [arg.format(**{k: str(v) for k, v in names.items()}) for arg in self.argv]
        timeout = self.timeout_for(drive.shape[0])
        who = f"the rig command {_program(argv)!r}"

        def fail(status, message):
            return RigCommandError(message, test=n, drive=drive, status=status, time=self.start_time)

        with open(log_path, "wb") as log:
            try:
                proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                        start_new_session=True)
            except OSError as exc:
                raise fail("not started", f"{who} could not be started for test {n}: "
                                          f"{exc.strerror or exc}") from None
            t0 = _time.monotonic()
            try:
                code = proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                raise fail("timeout", f"{who} did not finish test {n} within {timeout:g} s and was killed (with its "
                                      f"child processes); raise --timeout if a test takes longer; its output is in "
                                      f"{log_path}") from None
            except BaseException:          # Ctrl-C: the command runs in its own session and would go on
                _kill_group(proc)
                raise
        if code != 0:
            tail = _tail(log_path)
            how = f"was killed by signal {-code}" if code < 0 else f"exited with status {code}"
            raise fail(f"exit {code}", f"{who} {how} on test {n} after {_time.monotonic() - t0:.1f} s"
                                       + (f": {tail}" if tail else f" (no output; see {log_path})"))
        if not resp_path.is_file():
            raise fail("no response", f"{who} exited 0 on test {n} but wrote no response file {resp_path} "
                                      "(the file named by {response} in --rig-command)")
        try:
            response = read_response(resp_path, self.outputs, self.step_size, drive.shape[0])
        except TimeSeriesError as exc:
            raise fail("bad response", f"{who} wrote a response to test {n} that does not fit: {exc}") from None
        self.plays += 1
        return response

    def close(self):
        pass
