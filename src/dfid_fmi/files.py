"""Atomic output files: every file the project writes appears whole or not at all.

A write goes to a temporary file beside the destination, which is renamed over it only once it
is complete, so a crash, a kill or a full disk never leaves half a file — and never a stray
temporary one: a failed write removes it and raises :class:`~dfid_fmi.errors.OutputError`
naming the file and the reason (``No space left on device``, ``Permission denied``, ...).
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Callable

from .errors import OutputError

__all__ = ["atomic_write", "atomic_save_npy", "defer_interrupt", "hold_interrupt", "interrupt_held",
           "raise_held_interrupt"]


def atomic_write(path: str | os.PathLike, write: Callable[[Path], object], *, suffix: str = ".tmp") -> Path:
    """Call ``write(tmp)`` to produce the file, then rename ``tmp`` over ``path``.

    Parameters
    ----------
    path : path
        The destination.
    write : callable
        Writes the whole content to the temporary path it is given.
    suffix : str
        Suffix of the temporary file (some writers insist on one, e.g. ``.npz``).

    Raises
    ------
    OutputError
        The file could not be written (the temporary file is removed).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}{suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        reason = os.strerror(exc.errno) if exc.errno else str(exc)
        hint = " (the disk is full)" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else ""
        raise OutputError(f"cannot write {path}: {reason}{hint}", path=path) from None
    finally:
        if tmp.exists():
            try:
                tmp.unlink()
            except OSError:
                pass
    return path


def atomic_save_npy(path: str | os.PathLike, array) -> Path:
    """``numpy.save`` through :func:`atomic_write` (exactly the array, bit for bit)."""
    import numpy as np

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.save(fh, array, allow_pickle=False)

    return atomic_write(path, write, suffix=".tmp.npy")


class defer_interrupt:
    """Context manager: a Ctrl-C (SIGINT) inside the block is held back and raised when it ends.

    Writing one test's files is one step: an interrupt must not leave the log with a test whose
    drive is not on disk. Outside the main thread (where signal handlers cannot be set) it does
    nothing.
    """

    def __enter__(self):
        import signal
        import threading

        self.hit = False
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._hold)
        return self

    def _hold(self, signum, frame):
        self.hit = True

    def __exit__(self, *exc):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        if self.hit and exc[0] is None:
            raise KeyboardInterrupt
        return False


_HELD = {"interrupt": False}


def hold_interrupt() -> None:
    """Note a Ctrl-C that could not be raised where it landed (the console's handler found it in a
    finalizer or in numba's own Python code): :func:`raise_held_interrupt` raises it at the next safe
    point, so it is never deferred past the test being played."""
    _HELD["interrupt"] = True


def interrupt_held() -> bool:
    """Whether a held Ctrl-C is waiting."""
    return _HELD["interrupt"]


def raise_held_interrupt() -> None:
    """Raise a held Ctrl-C now (KeyboardInterrupt), if there is one; a no-op otherwise."""
    if _HELD["interrupt"]:
        _HELD["interrupt"] = False
        raise KeyboardInterrupt
