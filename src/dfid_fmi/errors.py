"""Every exception (and warning) class raised on purpose by dfid-fmi.

Every error names what it is about (file, variable, channel, field or parameter) so that a test
engineer can act on the message without reading a traceback. The ``dfid`` command prints a
:class:`DfidError` as one line; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

__all__ = [
    "DfidError",
    "DfidInterrupted",
    "OutputError",
    "RunFolderError",
    "FolderBusyError",
    "ResponseNeeded",
    "DfidConfigError",
    "FmuLoadError",
    "FmuKindError",
    "NotRepeatableError",
    "VariableError",
    "DriveError",
    "TimeSeriesError",
    "StepError",
    "RigCommandError",
    "DivergenceError",
    "ExcitationError",
    "DfidAborted",
    "CampaignError",
    "BuildError",
    "CompilerNotFoundError",
    "WorkerCrashed",
    "RemoteError",
    "DfidWarning",
    "CoherenceWarning",
    "StepSizeWarning",
    "TargetTimeWarning",
]


class DfidError(Exception):
    """Base class of every error raised on purpose by dfid-fmi."""


class DfidConfigError(DfidError, ValueError):
    """A setting (option, spec field, campaign key, function argument) is invalid.

    The message names the field; for a campaign file also the file and line.

    Attributes
    ----------
    field : str or None
        Dotted name of the setting (``"plant.start.m"``, ``"step"``), when known: a campaign
        loader turns it into the file, line and key of the TOML entry.
    """

    def __init__(self, message: str, *, field: str | None = None):
        super().__init__(message)
        self.field = field


class FmuLoadError(DfidError):
    """An FMU file is missing, corrupt, unsafe, or has no binary for this platform."""


class FmuKindError(FmuLoadError):
    """The FMU is of a kind the rig cannot play (model exchange only, FMI 1.0, ...)."""


class NotRepeatableError(FmuLoadError):
    """The FMU does not give the same response to the same drive twice, even from a new instance.

    Raised by :class:`dfid_fmi.FmuRig` when it is opened (see :mod:`dfid_fmi.rig.repeat`): a rig
    whose second play of a drive differs from its first cannot be iterated on. The message names
    the FMU and the first differing sample.

    Attributes
    ----------
    step : int
        The first drive row whose response differs.
    time : float
        Its time [s].
    channel : str or None
        The first response channel that differs at that row (None when the second play failed).
    values : tuple of float
        (first play, second play) of that channel at that row.
    """

    def __init__(self, message: str, *, step: int, time: float, channel: str | None = None,
                 values: tuple = ()):
        super().__init__(message)
        self.step = step
        self.time = time
        self.channel = channel
        self.values = tuple(values)


class VariableError(DfidConfigError):
    """A variable name (input, output, parameter) does not exist or has the wrong causality/type."""


class DriveError(DfidError, ValueError):
    """A drive array has the wrong shape or holds NaN/inf."""


class TimeSeriesError(DfidError, ValueError):
    """A time-history file (CSV or RPC III) is missing, malformed, or does not fit the rig."""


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


class DivergenceError(StepError):
    """The plant's response (or an integrated state) diverged while playing a drive.

    Raised by :class:`dfid_fmi.FmuRig` when a response value becomes NaN/inf, when it grows
    orders of magnitude beyond what the plant's scale and the drive justify (see
    :mod:`dfid_fmi.rig.divergence` for the rule), or when a model-exchange state becomes
    non-finite. The message names the row, time, channel and the likely cause (usually a
    solver step too large for the plant, else unstable parameters).

    Attributes
    ----------
    channel : str
        The response channel (or model-exchange state) that diverged.
    value : float
        Its value at :attr:`step`.
    (and those of :class:`StepError`; ``status`` is ``"diverged"``)
    """

    def __init__(self, message: str, *, step: int, time: float, channel: str, value: float,
                 messages: list[str] | None = None, partial_response=None):
        super().__init__(message, step=step, time=time, status="diverged", messages=messages,
                         partial_response=partial_response)
        self.channel = channel
        self.value = value


class ExcitationError(DfidError):
    """The identification excitation made the rig fail (usually: too large)."""


class DfidAborted(DfidError):
    """The rig failed during a DFID run; ``.result`` holds everything computed before it."""

    def __init__(self, message: str, result):
        super().__init__(message)
        self.result = result


class DfidInterrupted(DfidAborted):
    """The run was interrupted (Ctrl-C); ``.result`` holds everything computed before it (or None)."""


class OutputError(DfidError, OSError):
    """An output file or folder cannot be written (read-only, full disk, ...); ``.path`` names it."""

    def __init__(self, message: str, path=None):
        super().__init__(message)
        self.path = path


class RunFolderError(DfidConfigError):
    """The output folder holds another run, or a run that cannot be resumed."""


class FolderBusyError(DfidError):
    """Another process holds the folder's lock (:mod:`dfid_fmi.lock`); the message names it, ``.path`` the folder."""

    def __init__(self, message: str, path=None):
        super().__init__(message)
        self.path = path


class ResponseNeeded(DfidError):
    """A replayed run reached a test that has no recorded response yet: ``.drive`` is to be played."""

    def __init__(self, test: int, drive):
        super().__init__(f"test {test} has no response yet")
        self.test = test
        self.drive = drive


class CampaignError(DfidConfigError):
    """The campaign file is invalid; the message names the file, line and key."""


class BuildError(DfidError):
    """Building a bundled FMU from its C sources failed."""


class CompilerNotFoundError(BuildError):
    """No C compiler is available to build a bundled FMU."""


class WorkerCrashed(DfidError, RuntimeError):
    """A campaign worker process died without returning (crash, kill, out of memory)."""


class RemoteError(DfidError, RuntimeError):
    """A campaign task raised in its worker; the message carries the worker's traceback."""


class DfidWarning(UserWarning):
    """Base class of every warning issued on purpose by dfid-fmi (the ``dfid`` command prints one as
    one line, ``dfid: warning: ...``, without the source line Python's default format adds)."""


class CoherenceWarning(DfidWarning):
    """An FRF estimate has low coherence inside the excited band (the frequencies are named)."""


class StepSizeWarning(DfidWarning):
    """The step size disagrees with what the FMU declares (its default step, its fixed internal
    step, or that it cannot handle another communication step); the message names both."""


class TargetTimeWarning(DfidWarning):
    """A target's time column does not start at 0: the run plays its first row at t = 0, and every
    file the run writes (``target.csv``, drives, responses) starts at 0."""


class RigCommandError(StepError):
    """The rig command failed on a test (not started, non-zero exit, no or malformed response, timeout).

    Attributes
    ----------
    test : int
        The test (iteration) being played.
    drive : numpy.ndarray
        The drive it was asked to play (to be played again, or by hand).
    (and those of :class:`StepError`; ``status`` is ``"not started"``, ``"exit N"``,
    ``"no response"``, ``"bad response"`` or ``"timeout"``)
    """

    def __init__(self, message: str, *, test: int, drive, status: str, time: float = 0.0):
        super().__init__(message, step=0, time=time, status=status)
        self.test = test
        self.drive = drive
