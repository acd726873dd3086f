"""The rig interface shared by :class:`FmuRig` and :class:`PythonRig`.

Sample convention
-----------------
Row ``k`` of a drive and row ``k`` of its response both belong to the instant
``t_k = start_time + k * step_size``:

* drive row ``k`` is set at ``t_k`` and held constant (zero-order hold) over ``[t_k, t_k+1)``;
* response row ``k`` is the output read at ``t_k`` *after* drive row ``k`` has been set, so an
  output with direct feedthrough (an acceleration) shows drive row ``k`` in the same row, while a
  strictly proper output (a displacement) depends on drive rows ``0 .. k-1`` only and row 0 is the
  initial output.

A target row ``k`` is therefore the desired output at ``t_k``; CSV files carry ``time = t_k``.
The last drive row only influences feedthrough outputs. Every part of dfid-fmi (targets, logs,
metrics, identification) uses this one convention.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Sequence

import numpy as np

from ..errors import DfidConfigError, DriveError, VariableError

__all__ = ["Rig", "select_channels", "as_seconds"]


class Rig(ABC):
    """A plant that plays a drive (time x input) and returns its response (time x output).

    Every :meth:`play` starts from the same initial state and returns the same response for the
    same drive, bit for bit.
    """

    #: names of the drive channels, in column order
    inputs: tuple[str, ...]
    #: names of the response channels, in column order
    outputs: tuple[str, ...]
    #: time step of drive and response [s]
    step_size: float
    #: time of row 0 [s]
    start_time: float = 0.0

    @property
    def input_range(self) -> dict[str, tuple[float, float]]:
        """``{input: (min, max)}`` for the inputs whose range the plant declares (an FMU's ``min``/``max``).

        Inputs without a declared bound are left out; a one-sided range has ``-inf`` or ``inf`` on the
        other side. The run turns these into drive limits unless they are overridden.
        """
        return {}

    def time(self, n_samples: int) -> np.ndarray:
        """Instants ``t_k`` [s] of rows ``0 .. n_samples-1``."""
        return self.start_time + self.step_size * np.arange(int(n_samples), dtype=np.float64)

    def _check_drive(self, drive) -> np.ndarray:
        arr = np.asarray(drive)
        if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
            raise DriveError(f"drive must be a real numeric array, got dtype {arr.dtype}")
        arr = np.asarray(arr, dtype=np.float64)
        m = len(self.inputs)
        if arr.ndim == 1:
            if m == 0:
                raise DriveError("this rig has no inputs: pass a drive of shape (K, 0), or "
                                 "play(n_samples=K), to play K rows")
            if m != 1:
                raise DriveError(f"a 1-D drive fits a rig with one input; this rig has {m} inputs "
                                 f"{list(self.inputs)}: pass an array of shape (K, {m})")
            arr = arr[:, None]
        if arr.ndim != 2:
            raise DriveError(f"drive must have shape (K, {m}) (time x input), got shape {arr.shape}")
        if arr.shape[1] != m:
            raise DriveError(f"drive has {arr.shape[1]} columns but the rig has {m} inputs "
                             f"{list(self.inputs)}; expected shape (K, {m})")
        if arr.shape[0] < 1:
            raise DriveError("drive has no rows")
        bad = ~np.isfinite(arr)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise DriveError(f"drive holds {int(bad.sum())} non-finite value(s); the first is "
                             f"{arr[k, j]} at row {k} (t = {self.start_time + k * self.step_size:g} s), "
                             f"channel {self.inputs[j]!r}")
        return np.ascontiguousarray(arr)

    def play(self, drive=None, *, n_samples: int | None = None) -> np.ndarray:
        """Play a drive from the initial state and return the response.

        Parameters
        ----------
        drive : array_like, shape (K, M) or (K,)
            Input values, one column per name in :attr:`inputs` (a 1-D array for one input), in
            the inputs' units; row ``k`` is held over ``[t_k, t_k+1)``. A rig without inputs
            takes a drive of shape (K, 0), or none and ``n_samples=K``.
        n_samples : int, optional
            Instead of ``drive``, for a rig without inputs: the number of rows K to play.

        Returns
        -------
        numpy.ndarray, shape (K, P)
            Outputs read at ``t_k`` (see the module's sample convention), one column per name in
            :attr:`outputs`.

        Raises
        ------
        DriveError
            Wrong shape, non-numeric or non-finite values.
        StepError
            The plant failed; the exception names the row and time and carries the rows computed.
        """
        if drive is None:
            drive = self._empty_drive(n_samples)
        elif n_samples is not None:
            raise DriveError("pass either a drive or n_samples, not both")
        arr = self._check_drive(drive)
        return self._play(arr)

    def _empty_drive(self, n_samples) -> np.ndarray:
        if n_samples is None:
            raise DriveError("play needs a drive (or, for a rig without inputs, n_samples)")
        if self.inputs:
            raise DriveError(f"n_samples alone plays a rig without inputs; this rig has inputs "
                             f"{list(self.inputs)}: pass a drive of shape (K, {len(self.inputs)})")
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
            raise DriveError(f"n_samples must be a whole number >= 1, got {n_samples!r}")
        return np.zeros((int(n_samples), 0))

    @abstractmethod
    def _play(self, drive: np.ndarray) -> np.ndarray:
        """Play a validated (K, M) float64 C-contiguous drive."""

    def close(self) -> None:
        """Release the plant's resources (idempotent)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(inputs={list(self.inputs)}, outputs={list(self.outputs)}, "
                f"step_size={self.step_size})")


def select_channels(names: Sequence[str] | str | None, available: Sequence[str], kind: str, where: str,
                    others: dict[str, Sequence[str]] | None = None) -> tuple[str, ...]:
    """Validate requested channel names against those a plant offers.

    A rig implementation calls this to turn its ``inputs=`` / ``outputs=`` argument into the
    tuple of channel names it plays.

    Parameters
    ----------
    names : sequence of str, str or None
        The requested names, in column order; one name may be given as a string. ``None`` means
        every available channel.
    available : sequence of str
        The channels the plant has, in its own order.
    kind : str
        What the channels are, for messages: ``"input"`` or ``"output"``.
    where : str
        What the plant is, for messages, e.g. ``"FMU Suspension.fmu"``.
    others : dict, optional
        Other channel lists to show in the message when a name is not found, by kind (e.g.
        ``{"output": [...]}`` so a misplaced output name is easy to spot).

    Returns
    -------
    tuple of str
        The selected names, in the requested order.

    Raises
    ------
    VariableError
        A name does not exist, is repeated, none is given, or the plant has no such channels.
    """
    if names is None:
        if not available:
            raise VariableError(f"{where} declares no {kind}s")
        return tuple(available)
    if isinstance(names, str):
        names = [names]
    names = list(names)
    if not names:
        raise VariableError(f"at least one {kind} name is needed; {where} has {kind}s {list(available)}")
    for n in names:
        if n not in available:
            extra = ""
            if others:
                extra = "".join(f"; {k}s: {list(v)}" for k, v in others.items())
            raise VariableError(f"{where} has no {kind} named {n!r}; its {kind}s are {list(available)}{extra}")
    if len(set(names)) != len(names):
        raise VariableError(f"duplicate {kind} names in {names}")
    return tuple(names)


def as_seconds(value, name: str, *, positive: bool = False) -> float:
    """A time argument (``step_size``, ``start_time`` ...) as a float number of seconds.

    Parameters
    ----------
    value : float or str
        The value given.
    name : str
        The argument's name, for the message.
    positive : bool
        Also require a finite value > 0.

    Raises
    ------
    DfidConfigError
        ``value`` is not a number (or not a positive one); the message names ``name``.
    """
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise DfidConfigError(f"{name} must be a number of seconds, got {value!r}") from None
    if positive and not (np.isfinite(value) and value > 0):
        raise DfidConfigError(f"{name} must be a positive number of seconds, got {value}")
    return value
