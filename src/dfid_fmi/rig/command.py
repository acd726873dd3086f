"""A rig that is an external program: any test controller or simulator, run once per test.

``CommandRig("play {drive} {response}", ...)`` writes each drive to a file (CSV with ``time``
first, or RPC III ``.drv`` when the command's ``{drive}`` is asked for as ``{drive_drv}``), runs
the command with the file names substituted (no shell: the command is split like a shell line),
and reads the response file it wrote (CSV or RPC III, by suffix), validated like any measured
response: channels, time step, length and finite values.
"""

from __future__ import annotations

import shlex
import subprocess
from pathlib import Path

from ..errors import DfidConfigError, StepError
from .base import Rig

__all__ = ["CommandRig"]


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
        Longest a play may take [s].
    """

    def __init__(self, command: str, inputs, outputs, step_size: float, workdir, *, start_time: float = 0.0,
                 timeout_s: float | None = None):
        try:
            self.argv = shlex.split(command)
        except ValueError as exc:
            raise DfidConfigError(f"--rig-command {command!r}: {exc}", field="rig_command") from None
        text = " ".join(self.argv)
        if not self.argv or "{response" not in text or "{drive" not in text:
            raise DfidConfigError(f"--rig-command must name {{drive}} (or {{drive_drv}}) and {{response}} (or "
                                  f"{{response_rsp}}), got {command!r}", field="rig_command")
        self.command = command
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)
        self.step_size, self.start_time = float(step_size), float(start_time)
        self.workdir = Path(workdir)
        self.timeout_s = timeout_s
        self.plays = 0

    def _play(self, drive):
        from ..io import read_response, write_timeseries

        self.workdir.mkdir(parents=True, exist_ok=True)
        n = self.plays
        text = " ".join(self.argv)
        drive_path = self.workdir / f"play_{n:04d}_drive.{'drv' if '{drive_drv}' in text else 'csv'}"
        resp_path = self.workdir / f"play_{n:04d}_response.{'rsp' if '{response_rsp}' in text else 'csv'}"
        resp_path.unlink(missing_ok=True)
        write_timeseries(drive_path, self.time(drive.shape[0]), drive, self.inputs)
        names = {"drive": drive_path, "drive_drv": drive_path, "response": resp_path, "response_rsp": resp_path}
        argv = [arg.format(**{k: str(v) for k, v in names.items()}) for arg in self.argv]
        try:
            proc = subprocess.run(argv, capture_output=True, text=True, timeout=self.timeout_s)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise StepError(f"the rig command {argv[0]!r} could not play test {n}: {exc}") from None
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            raise StepError(f"the rig command {argv[0]!r} failed on test {n} (exit {proc.returncode}): "
                            + " | ".join(tail))
        if not resp_path.is_file():
            raise StepError(f"the rig command {argv[0]!r} wrote no response file {resp_path} for test {n}")
        self.plays += 1
        return read_response(resp_path, self.outputs, self.step_size, drive.shape[0])

    def close(self):
        pass
