"""FMU archives: soundness and safety checks, the model description, extraction.

Every FMU a user brings is checked before anything is extracted or loaded: the file exists, is a
valid zip whose entries pass their CRC check, holds ``modelDescription.xml`` at its root, and has
no entry that could write outside the extraction folder (absolute paths, ``..``, drive letters)
or that is not a plain file or folder (symbolic links, device files, FIFOs, sockets).
"""

from __future__ import annotations

import os
import stat
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from ..errors import FmuLoadError

__all__ = ["check_fmu_archive", "read_fmu_description", "extract_fmu"]

_SPECIAL = {stat.S_IFLNK: "a symbolic link", stat.S_IFCHR: "a character device file",
            stat.S_IFBLK: "a block device file", stat.S_IFIFO: "a FIFO (named pipe)",
            stat.S_IFSOCK: "a socket"}


def _entry_problem(info: zipfile.ZipInfo) -> str | None:
    """Why zip entry ``info`` must not be extracted, or None when it is a plain file or folder."""
    name = info.filename
    p = PurePosixPath(name.replace("\\", "/"))
    if p.is_absolute() or ".." in p.parts or (p.parts and p.parts[0].endswith(":")):
        return "would be extracted outside the extraction folder (absolute path or '..')"
    mode = info.external_attr >> 16   # the Unix mode, when the archive was made on Unix
    kind = _SPECIAL.get(stat.S_IFMT(mode))
    if kind is not None:
        return f"is {kind}, not a regular file"
    return None


def check_fmu_archive(path: Path) -> list[str]:
    """Reject missing, corrupt or unsafe FMU archives; return the member names ([] for a folder).

    Raises
    ------
    FmuLoadError
        The file is missing, not a zip, fails a CRC check, has an entry that is unsafe to
        extract (the message names the entry), or has no ``modelDescription.xml``.
    """
    if not path.exists():
        raise FmuLoadError(f"FMU file not found: {path}")
    if path.is_dir():
        return []
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            bad = zf.testzip()
    except zipfile.BadZipFile as exc:
        raise FmuLoadError(f"{path} is not an FMU: not a valid zip archive ({exc})") from exc
    except OSError as exc:
        raise FmuLoadError(f"cannot read FMU {path}: {exc}") from exc
    if bad is not None:
        raise FmuLoadError(f"{path} is corrupt: the zip entry {bad!r} fails its CRC check")
    for info in infos:
        problem = _entry_problem(info)
        if problem is not None:
            raise FmuLoadError(f"{path} is unsafe: the zip entry {info.filename!r} {problem}; "
                               "refusing to extract it")
    names = [i.filename for i in infos]
    if "modelDescription.xml" not in names:
        raise FmuLoadError(f"{path} is not an FMU: it has no modelDescription.xml at its root")
    return names


def read_fmu_description(path: str | os.PathLike):
    """Read an FMU's model description after checking the archive is sound and safe.

    Raises
    ------
    FmuLoadError
        Missing file, not a zip, CRC failure, unsafe entries (escaping the folder, symbolic
        links, device files), bad XML.
    """
    from fmpy import read_model_description

    path = Path(path)
    check_fmu_archive(path)
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds; name the file
        raise FmuLoadError(f"cannot read the model description of {path}: {exc}") from exc


def _sweep_orphans() -> None:
    """Remove extraction folders left by dfid processes that were killed (their pid is gone)."""
    import re
    import shutil

    for folder in Path(tempfile.gettempdir()).glob("dfid_fmu_*_*"):
        m = re.match(r"dfid_fmu_(\d+)_", folder.name)
        if not m or int(m.group(1)) == os.getpid():
            continue
        try:
            os.kill(int(m.group(1)), 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
        except (PermissionError, OSError):
            pass                                   # alive (another user's), or not ours to judge


def extract_fmu(path: Path) -> tuple[str, str | None]:
    """``(folder, temporary folder or None)``: the extracted FMU (a folder FMU is used in place).

    The archive must have passed :func:`check_fmu_archive`.
    """
    if path.is_dir():
        return str(path), None
    _sweep_orphans()
    tmpdir = tempfile.mkdtemp(prefix=f"dfid_fmu_{os.getpid()}_")
    with zipfile.ZipFile(path) as zf:
        zf.extractall(tmpdir)
    return tmpdir, tmpdir
