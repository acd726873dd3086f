"""FMU archives: soundness and safety checks, the model description, extraction.

Every FMU a user brings is checked before anything is extracted or loaded: the file exists, is a
valid zip whose entries pass their CRC check, holds ``modelDescription.xml`` at its root, and has
no entry that could write outside the extraction folder (absolute paths, ``..``, drive letters)
or that is not a plain file or folder (symbolic links, device files, FIFOs, sockets).

Before anything is decompressed (the CRC check reads every entry, extraction writes it) the
archive's central directory is held to :class:`ArchiveLimits`, so that a zip bomb — a few MB that
unpack to GBs — is refused at once instead of filling the temporary folder:

* total uncompressed size at most 2 GB (``DFID_FMU_MAX_BYTES``);
* at most 100 000 entries (``DFID_FMU_MAX_ENTRIES``);
* a compression ratio of at most 200 for every entry that unpacks to more than 16 MB, and for
  the archive as a whole once it unpacks to more than that (``DFID_FMU_MAX_RATIO``).

Real FMUs are far inside these: binaries and sources compress a few times, XML some tens of times,
and an FMU carries at most thousands of files; deflate itself cannot exceed a ratio of about 1030,
which is what a bomb made of zeros reaches. The environment variables raise (or lower) a limit,
e.g. ``DFID_FMU_MAX_BYTES=8G`` (K, M, G, T: powers of 1000) for an FMU with large resources; ``inf`` turns one off. Python's
zipfile never writes more than an entry's declared size, so limits on the declared sizes hold for
what is extracted. Extraction also needs the total size free in the temporary folder (``TMPDIR``).
"""

from __future__ import annotations

import math
import os
import shutil
import stat
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from ..errors import DfidConfigError, FmuLoadError

__all__ = ["ArchiveLimits", "check_fmu_archive", "read_fmu_description", "extract_fmu"]

_UNITS = {"": 1, "K": 1e3, "M": 1e6, "G": 1e9, "T": 1e12}


def _env_number(name: str, default: float, *, sizes: bool = False) -> float:
    """The positive number in environment variable ``name`` (K/M/G/T suffixes when ``sizes``), or ``default``."""
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    body, unit = text.upper().rstrip("IB"), ""
    if sizes and body[-1:] in _UNITS:
        body, unit = body[:-1], body[-1:]
    try:
        value = float(body) * _UNITS[unit]
    except ValueError:
        value = math.nan
    if not value > 0:
        raise DfidConfigError(f"the environment variable {name}={text!r} must be a positive number"
                              + (" (a size in bytes: 2000000000, 500M, 2G, or inf)" if sizes else " (or inf)"), field=name)
    return value


def _size(n: float) -> str:
    return "unlimited" if math.isinf(n) else f"{n / 1e9:.1f} GB" if n >= 1e9 else f"{n / 1e6:.1f} MB"


@dataclass(frozen=True)
class ArchiveLimits:
    """What an FMU archive may unpack to (see the module docstring; :meth:`from_env` for the defaults).

    Attributes
    ----------
    max_bytes : float
        Total uncompressed size of all entries [bytes].
    max_entries : float
        Number of entries.
    max_ratio : float
        Uncompressed / compressed size of an entry larger than ``ratio_above`` bytes (and of the
        whole archive once it unpacks to more than that).
    ratio_above : int
        Entries at most this large [bytes] are not held to ``max_ratio`` (small files may compress
        very well and cannot hurt).
    """

    max_bytes: float = 2e9
    max_entries: float = 100_000
    max_ratio: float = 200.0
    ratio_above: int = 16_000_000

    @classmethod
    def from_env(cls) -> "ArchiveLimits":
        """The defaults, each overridden by ``DFID_FMU_MAX_BYTES``, ``DFID_FMU_MAX_ENTRIES``, ``DFID_FMU_MAX_RATIO``."""
        d = cls()
        return cls(max_bytes=_env_number("DFID_FMU_MAX_BYTES", d.max_bytes, sizes=True),
                   max_entries=_env_number("DFID_FMU_MAX_ENTRIES", d.max_entries),
                   max_ratio=_env_number("DFID_FMU_MAX_RATIO", d.max_ratio), ratio_above=d.ratio_above)

    def check(self, path: Path, infos) -> int:
        """Refuse an archive beyond the limits, from its central directory alone; its total uncompressed size."""
        refuse = f"{path} is refused before extraction (a zip bomb?):"
        if len(infos) > self.max_entries:
            raise FmuLoadError(f"{refuse} it has {len(infos)} entries, more than the limit of {self.max_entries:.0f}; "
                               "if this FMU is genuine, raise it with DFID_FMU_MAX_ENTRIES=N")
        for info in infos:
            ratio = info.file_size / max(info.compress_size, 1)
            if info.file_size > self.ratio_above and ratio > self.max_ratio:
                raise FmuLoadError(f"{refuse} its entry {info.filename!r} would unpack to {_size(info.file_size)} from "
                                   f"{_size(info.compress_size)} (ratio {ratio:.0f}, the limit is {self.max_ratio:g} for "
                                   f"entries over {_size(self.ratio_above)}); if this FMU is genuine, raise it with "
                                   "DFID_FMU_MAX_RATIO=N")
        total = sum(i.file_size for i in infos)
        if total > self.max_bytes:
            raise FmuLoadError(f"{refuse} it would unpack to {_size(total)}, more than the limit of "
                               f"{_size(self.max_bytes)}; if this FMU is genuine, raise it with DFID_FMU_MAX_BYTES=SIZE "
                               "(e.g. 8G)")
        packed = sum(i.compress_size for i in infos)
        if total > self.ratio_above and total / max(packed, 1) > self.max_ratio:
            raise FmuLoadError(f"{refuse} its {len(infos)} entries would unpack to {_size(total)} from {_size(packed)} "
                               f"(ratio {total / max(packed, 1):.0f}, the limit is {self.max_ratio:g}); if this FMU is "
                               "genuine, raise it with DFID_FMU_MAX_RATIO=N")
        return total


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


def check_fmu_archive(path: Path, limits: ArchiveLimits | None = None) -> list[str]:
    """Reject missing, corrupt, unsafe or oversized FMU archives; return the member names ([] for a folder).

    ``limits`` (default :meth:`ArchiveLimits.from_env`) are checked on the central directory before
    any entry is decompressed, the CRC check included.

    Raises
    ------
    FmuLoadError
        The file is missing, not a zip, beyond the limits (the message names the entry, the
        limit and its environment variable), fails a CRC check, has an entry that is unsafe to
        extract (the message names the entry), or has no ``modelDescription.xml``.
    """
    if not path.exists():
        raise FmuLoadError(f"FMU file not found: {path}")
    if path.is_dir():
        return []
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            (limits or ArchiveLimits.from_env()).check(path, infos)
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
    try:
        with zipfile.ZipFile(path) as zf:
            need = sum(i.file_size for i in zf.infolist())
            free = shutil.disk_usage(tmpdir).free
            if need > free:
                raise FmuLoadError(f"{path} unpacks to {_size(need)} but the temporary folder {tempfile.gettempdir()} "
                                   f"has {_size(free)} free; free some space or point TMPDIR elsewhere")
            zf.extractall(tmpdir)
    except OSError as exc:
        shutil.rmtree(tmpdir, ignore_errors=True)
        raise FmuLoadError(f"cannot extract {path} into {tmpdir}: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(tmpdir, ignore_errors=True)
        raise
    return tmpdir, tmpdir
