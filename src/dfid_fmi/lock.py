"""One process writes a folder at a time: an advisory lock on ``DIR/.dfid-lock``.

A command that writes a run folder (``dfid run``, ``dfid iterate init / next / run``, a campaign
on its folder and every case on its case folder) holds the lock exclusively for the whole
command; ``dfid report`` holds it shared while it reads, so a report is never drawn from a folder
another process is writing. A second process is refused at once (no waiting) with one line naming
the holder: the exclusive holder writes its pid, host, start time and command into the lock file,
which thereby is the lock's sidecar.

The lock is ``flock(2)``: the kernel releases it when its process ends, however it ends (SIGKILL
included), so a lock file left behind by a dead process holds nothing; the next command takes it
over and says so once (it clears the dead holder's record). A holder removes the lock file when it
releases it; a process that opened the file just before that notices, by its inode, that it locked
a removed file and tries again on the path. Locks are re-entrant within one process (a campaign
run in-process locks its folder, then every case folder). Where ``fcntl`` is missing (Windows) the
lock does nothing.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import threading
import time
from pathlib import Path

from .errors import FolderBusyError, OutputError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["LOCK_NAME", "lock_folder", "holder"]

LOCK_NAME = ".dfid-lock"

_HELD: dict = {}                 # resolved folder -> [fd, shared, count] for this process
_GUARD = threading.Lock()


def _proc_start(pid: int):
    """Start time of process ``pid`` (epoch seconds, from /proc), or None where it cannot be read."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        ticks = int(stat.rsplit(")", 1)[1].split()[19])
        btime = next(int(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                     if line.startswith("btime"))
        return round(btime + ticks / os.sysconf("SC_CLK_TCK"), 1)
    except (OSError, ValueError, IndexError, StopIteration):
        return None


def _alive(info: dict) -> bool:
    """Whether the process a lock record names still runs (the same process: its start time matches)."""
    pid = info.get("pid")
    if not isinstance(pid, int) or info.get("host") != socket.gethostname():
        return True                             # another host's process: cannot tell, assume it runs
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    started, now = info.get("process_start"), _proc_start(pid)
    return started is None or now is None or abs(started - now) < 2.0


def _describe(info: dict) -> str:
    when = info.get("process_start") or info.get("locked_at")
    stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(when)) if isinstance(when, (int, float)) else "?"
    command = str(info.get("command", ""))
    if len(command) > 48:
        command = command[:45] + "..."
    host = f" on {info['host']}" if info.get("host") and info.get("host") != socket.gethostname() else ""
    return f"pid {info.get('pid')}{host} (started {stamp}" + (f": {command})" if command else ")")


def _read_info(fd: int) -> dict:
    try:
        text = os.pread(fd, 65536, 0).decode("utf-8", "replace").strip()
        info = json.loads(text) if text else {}
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}


def holder(folder) -> dict:
    """The record of the process holding ``folder``'s lock ({} when none is recorded)."""
    path = Path(folder) / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return {}
    try:
        return _read_info(fd)
    finally:
        os.close(fd)


def _open(path: Path, shared: bool):
    """An fd of the lock file (made when missing); None for a reader of a folder it cannot write and that has
    no lock file (no writer is there: a writer would have made one)."""
    import errno

    try:
        return os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        if shared and exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
            try:
                return os.open(path, os.O_RDONLY)
            except FileNotFoundError:
                return None
            except OSError:
                pass
        raise OutputError(f"cannot lock {path.parent}: {exc.strerror or exc} (cannot create {LOCK_NAME} in it)",
                          path=path.parent) from None


def _open_locked(path: Path, shared: bool):
    """An fd of ``path`` locked as asked; FolderBusyError naming the holder when another process has it."""
    mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
    for _ in range(20):
        fd = _open(path, shared)
        if fd is None:
            return None
        try:
            fcntl.flock(fd, mode | fcntl.LOCK_NB)
        except BlockingIOError:
            info = _read_info(fd)
            for _ in range(40):                 # a writer that has just locked writes its record next: wait for it
                if info or shared:
                    break
                time.sleep(0.05)
                info = _read_info(fd)
            os.close(fd)
            raise FolderBusyError(_busy_message(path.parent, info, shared), path=path.parent) from None
        try:
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)                            # the holder removed the file as we locked it: again
    raise FolderBusyError(f"{path.parent}: its lock file {LOCK_NAME} keeps being replaced; another dfid process "
                          "is starting and ending there", path=path.parent)


def _busy_message(folder: Path, info: dict, shared: bool) -> str:
    doing = "read" if shared else "written"
    if not info:
        return (f"{folder} is in use by another dfid process (a report reading it, or a command just starting); it "
                f"cannot be {doing} now: try again when that ends")
    if info.get("pid") == os.getpid():
        who = "this process"
    elif _alive(info):
        who = _describe(info)
    else:
        who = f"a child of {_describe(info)} (which has ended)"
    return f"{folder} is in use by {who}; wait for it to end, or use another folder"


def _acquire(folder: Path, shared: bool, command: str) -> int:
    path = folder / LOCK_NAME
    fd = _open_locked(path, shared)
    if fd is None:
        return None
    old = _read_info(fd)
    if old and not (shared and old.get("mode") == "shared" and _alive(old)):
        # we hold the lock, so the process this record names does not: it ended without releasing it
        print(f"dfid: note: {folder}: taking over the lock left by {_describe(old)}, which no longer runs",
              file=sys.stderr, flush=True)
        with contextlib.suppress(OSError):      # a reader's read-only fd cannot clear it: the next writer does
            os.ftruncate(fd, 0)
    if not shared:
        info = {"pid": os.getpid(), "host": socket.gethostname(), "process_start": _proc_start(os.getpid()),
                "locked_at": round(time.time(), 1), "mode": "exclusive", "command": command}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
    return fd


def _release(folder: Path, fd, shared: bool) -> None:
    if fd is None:
        return
    path = folder / LOCK_NAME
    try:
        if shared:
            try:                                # the last reader removes the file; others leave it
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return
        os.ftruncate(fd, 0)
        with contextlib.suppress(FileNotFoundError):
            if os.fstat(fd).st_ino == os.stat(path).st_ino:
                path.unlink()
    except OSError:
        pass                                    # the folder went away: nothing left to release but the fd
    finally:
        os.close(fd)


@contextlib.contextmanager
def lock_folder(folder, *, shared: bool = False, command: str | None = None):
    """Hold ``folder``'s lock (exclusive, or ``shared`` for readers) for the ``with`` block.

    Parameters
    ----------
    folder : path
        An existing folder.
    shared : bool
        A reader's lock: any number of readers, no writer.
    command : str, optional
        What the holder is, for the message another process gets (default: this process's command line).

    Raises
    ------
    FolderBusyError
        Another process holds the lock (the message names it); nothing was done to the folder.
    """
    folder = Path(folder)
    if fcntl is None:
        yield folder
        return
    key = str(folder.resolve())
    with _GUARD:
        held = _HELD.get(key)
        if held is not None:
            held[2] += 1
        else:
            name = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
            argv = ["dfid" if name in ("cli.py", "__main__.py") else name, *sys.argv[1:]]
            fd = _acquire(folder, shared, command or " ".join(argv))
            _HELD[key] = [fd, shared, 1]
    try:
        yield folder
    finally:
        with _GUARD:
            held = _HELD[key]
            held[2] -= 1
            if held[2] == 0:
                del _HELD[key]
                _release(folder, held[0], held[1])
