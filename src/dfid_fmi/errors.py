"""Exceptions raised by dfid-fmi.

Every error names what it is about (file, variable, channel or parameter) so that a test engineer
can act on the message without reading a traceback.
"""

from __future__ import annotations

__all__ = [
    "DfidError",
    "FmuLoadError",
    "FmuKindError",
    "VariableError",
    "DriveError",
    "StepError",
    "BuildError",
    "CompilerNotFoundError",
]


class DfidError(Exception):
    """Base class of every error raised on purpose by dfid-fmi."""


class FmuLoadError(DfidError):
    """An FMU file is missing, corrupt, unsafe, or has no binary for this platform."""


class FmuKindError(FmuLoadError):
    """The FMU is of a kind the rig cannot play (model exchange only, FMI 1.0, ...)."""


class VariableError(DfidError, ValueError):
    """A variable name (input, output, parameter) does not exist or has the wrong causality/type."""


class DriveError(DfidError, ValueError):
    """A drive array has the wrong shape or holds NaN/inf."""


class StepError(DfidError, RuntimeError):
    """The plant failed while playing a drive.

    Attributes
    ----------
    step : int
        Index of the drive row being played when the failure happened.
    time : float
        Simulation time of that row [s].
    status : str
        The FMU's status name (``"error"``, ``"fatal"`` ...) or a short reason.
    messages : list of str
        The last log messages of the plant.
    partial_response : numpy.ndarray or None
        Response rows ``0 .. step-1`` that were computed before the failure (nothing is lost).
    """

    def __init__(self, message: str, *, step: int, time: float, status: str,
                 messages: list[str] | None = None, partial_response=None):
        super().__init__(message)
        self.step = step
        self.time = time
        self.status = status
        self.messages = list(messages or [])
        self.partial_response = partial_response


class BuildError(DfidError):
    """Building a bundled FMU from its C sources failed."""


class CompilerNotFoundError(BuildError):
    """No C compiler is available to build a bundled FMU."""
