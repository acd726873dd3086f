"""A run's output folder: every completed test on disk before the next is played, one run per folder.

Layout of ``DIR`` (every file written atomically, see :mod:`dfid_fmi.files`)::

    run.json        what run this is: its fingerprint and its specification (written first)
    tests/          drive_0000.npy, response_0000.npy, ... : every completed test, exactly
    log.csv         one row per completed test
    drive.csv       the best drive so far, response.csv its response (rewritten at most once a second
                    while tests come faster; exact at the end, and the best test's files are in tests/)
    model.npz       the model the law runs on; target.csv the target
    state.json      the commit record: tests completed, best test, status, digests of the files, and the
                    sha256 of every test file ("tests": {"drive_0000.npy": hex, ...}): a resumed run, an
                    external-rig step and a report refuse a test file changed after it was recorded
    .dfid-lock      while a command writes the folder (or a report reads it): who holds it (dfid_fmi.lock)
    summary.json    written when the run ends (status converged / not converged / interrupted / aborted)

A test counts as completed once ``state.json`` says so: a kill at any instant leaves a folder
whose ``state.json`` names tests whose files are all on disk. :meth:`RunFolder.claim` refuses a
folder that holds another run (other target, FMU or options), unless told to overwrite it or to
resume the same run; a resumed run replays the recorded tests (:class:`~dfid_fmi.rig.ReplayRig`).
:meth:`RunFolder.session` holds the folder's lock for a whole command and removes what a refused
command made (the folder too, when it made it), so a corrected rerun finds no half-made folder.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import time as _time
from pathlib import Path

import numpy as np

from .errors import DfidInterrupted, OutputError, RunFolderError
from .files import atomic_write

__all__ = ["RunFolder", "digest", "OUTPUT_FILES"]

FORMAT = "dfid-fmi run folder 1"
#: every file a run writes into its folder (besides ``tests/``)
OUTPUT_FILES = ("run.json", "state.json", "log.csv", "drive.csv", "response.csv", "target.csv", "model.npz",
                "drive.drv", "summary.json", "report.html")
#: the best drive's CSV files are rewritten at most this often [s] (writing a long record's CSV is nothing
#: next to a physical test, but longer than a simulated test of ``dfid paper``);
#: the best test's drive is in tests/ at every commit, and state.json names it
CSV_INTERVAL_S = 1.0
#: files whose digests state.json keeps (a report checks them)
_TRACKED = ("log.csv", "drive.csv", "response.csv", "target.csv", "model.npz", "drive.drv", "summary.json")


def digest(*parts) -> str:
    """SHA-256 (hex) of arrays, bytes, file paths (their contents) and JSON-able values, in order."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            arr = np.ascontiguousarray(part)
            h.update(f"{arr.dtype.str}{arr.shape}".encode())
            h.update(arr.tobytes())
        elif isinstance(part, (bytes, bytearray)):
            h.update(part)
        elif isinstance(part, Path):
            if part.is_dir():
                for f in sorted(p for p in part.rglob("*") if p.is_file()):
                    h.update(str(f.relative_to(part)).encode())
                    h.update(f.read_bytes())
            else:
                h.update(part.read_bytes())
        else:
            h.update(json.dumps(part, sort_keys=True, default=str).encode())
        h.update(b"\0")
    return h.hexdigest()


def _npy_bytes(array) -> bytes:
    """The bytes ``numpy.save`` writes for ``array`` (a test file's content, hashed before it is written)."""
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _differences(old, new, prefix="") -> list:
    """Dotted keys whose values differ between two JSON-like dicts."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new), key=str):
            out += _differences(old.get(key), new.get(key), f"{prefix}{key}.")
        return out
    return [] if old == new else [f"{prefix[:-1]} ({old!r} there, {new!r} now)"]


def _what_differs(old_run: dict, description: dict) -> str:
    diff = _differences(old_run.get("spec", {}), description) or ["the FMU, target, drive0 or model contents"]
    return "; ".join(diff[:5])


class RunFolder:
    """The output folder of one run (see the module docstring)."""

    def __init__(self, path):
        self.path = Path(path)
        self.tests = self.path / "tests"
        self.fingerprint = None
        self.state: dict = {}
        self._digests: dict = {}            # name -> (stat key, sha256): unchanged files are not re-read
        self._best_unwritten, self._csv_at = False, -float("inf")
        self.created = False                # claim() wrote a new run.json in this session

    # ------------------------------------------------------------------ one command's hold on the folder

    @contextlib.contextmanager
    def session(self, *, create: bool = True):
        """Hold the folder's lock for a command that writes it; undo what a refused command made.

        ``create``: make the folder (else it must exist). When the block raises (anything but an
        interrupt) before a test is recorded, the files of the run it claimed are removed, and so is
        the folder when this session made it and nothing else is in it.

        Raises
        ------
        FolderBusyError
            Another process holds the folder (the message names its pid, start time and command).
        RunFolderError
            ``create`` is false and the folder does not exist.
        """
        from .lock import lock_folder

        made = []                                   # the folders preflight creates, deepest first
        p = self.path
        while not p.exists() and p != p.parent:
            made.append(p)
            p = p.parent
        if create:
            self.preflight()
        elif not self.path.is_dir():
            raise RunFolderError(f"folder not found: {self.path}", field="folder")
        try:
            with lock_folder(self.path):
                try:
                    yield self
                except DfidInterrupted:
                    raise                           # the folder says how to resume it
                except Exception:
                    if self.created and not self.state.get("completed_tests"):
                        self.clear()
                    raise
        except BaseException:
            for folder in made:
                with contextlib.suppress(OSError):
                    folder.rmdir()                  # only when empty: another process's files stay
            raise

    # ------------------------------------------------------------------ before the first test

    def preflight(self) -> None:
        """The folder exists (or is created) and a file can be written in it; else OutputError."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the output folder {self.path}: {exc.strerror or exc}",
                              path=self.path) from None
        probe = self.path / f".dfid-write-probe.{os.getpid()}"     # per process: two may probe at once
        atomic_write(probe, lambda tmp: tmp.write_text("probe"))
        probe.unlink()

    def check_space(self, n_bytes: int) -> None:
        """At least ``n_bytes`` free on the folder's disk (the planned output), else OutputError."""
        free = shutil.disk_usage(self.path).free
        if free < n_bytes:
            raise OutputError(f"{self.path}: {free / 1e6:.1f} MB free on the disk but the run plans to write "
                              f"{n_bytes / 1e6:.1f} MB (every test's drive and response); free some space or "
                              "lower --max-iter", path=self.path)

    def holds_run(self) -> bool:
        return any((self.path / name).exists() for name in OUTPUT_FILES) or self.tests.exists()

    def read_json(self, name: str) -> dict:
        path = self.path / name
        try:
            return json.loads(path.read_text())
        except FileNotFoundError:
            return {}
        except (OSError, ValueError) as exc:
            raise RunFolderError(f"{path} is unreadable: {exc}", field="out") from None

    def claim(self, fingerprint: str, description: dict, *, resume: bool = False, overwrite: bool = False) -> int:
        """Make the folder this run's; returns the number of completed tests to replay (0 for a new run).

        Parameters
        ----------
        fingerprint : str
            Digest of everything that determines the run (specification, FMU, target, drive0, model).
        description : dict
            JSON-able specification, kept in ``run.json`` (and used to name what differs).
        resume : bool
            Continue the run in the folder, which must be this one (an empty folder: start it; a run
            killed before it wrote ``run.json`` had played nothing).
        overwrite : bool
            Empty the folder of a previous run's files first.

        Raises
        ------
        RunFolderError
            The folder holds another run (the message names what differs), or an unfinished run of
            this one without ``resume``, or nothing to resume.
        """
        self.preflight()
        self.fingerprint = fingerprint
        description = json.loads(json.dumps(description, default=str))     # as run.json holds it
        old = self.read_json("run.json")
        if overwrite:
            self.clear()
        elif resume and (old or self.holds_run()):
            if not old:
                raise RunFolderError(f"nothing to resume in {self.path}: it holds no run.json", field="resume")
            if old.get("fingerprint") != fingerprint:
                raise RunFolderError(f"{self.path} holds another run; cannot resume it with these settings: differs "
                                     f"in {_what_differs(old, description)}", field="resume")
            self.state = self.read_json("state.json")
            return int(self.state.get("completed_tests", 0))
        elif self.holds_run():
            if old and old.get("fingerprint") != fingerprint:
                what = f"another run (differs in {_what_differs(old, description)})"
            elif old:
                status = self.read_json("state.json").get("status", "unknown")
                what = f"a run of the same settings (status: {status}); --resume {self.path} continues it"
            else:
                what = "output files of a run of an earlier version"
            raise RunFolderError(f"the output folder {self.path} holds {what}; use --overwrite to empty it, or "
                                 "another --out", field="out")
        run = {"format": FORMAT, "fingerprint": fingerprint, "spec": description}
        atomic_write(self.path / "run.json", lambda tmp: tmp.write_text(json.dumps(run, indent=2, default=str)))
        self.created = True
        self.state = {"format": FORMAT, "fingerprint": fingerprint, "status": "running", "completed_tests": 0}
        self._write_state()
        return 0

    def clear(self) -> None:
        """Remove every file a run writes (and the recorded tests); other files stay."""
        for name in OUTPUT_FILES:
            (self.path / name).unlink(missing_ok=True)
        for stray in self.path.glob(".*.tmp*"):
            stray.unlink(missing_ok=True)
        shutil.rmtree(self.tests, ignore_errors=True)

    # ------------------------------------------------------------------ the record

    def recorded(self, n: int) -> tuple[list, list]:
        """The drives and responses of the first ``n`` completed tests, each checked against its digest.

        Raises
        ------
        RunFolderError
            A test file is unreadable, or its sha256 is not the one ``state.json`` recorded (the message
            names the file).
        """
        drives, responses = [], []
        for i in range(n):
            for kind, out in (("drive", drives), ("response", responses)):
                path = self.tests / f"{kind}_{i:04d}.npy"
                try:
                    data = path.read_bytes()
                except OSError as exc:
                    data, error = None, exc
                if data is not None:
                    self._check_test_file(path, data)
                    try:
                        out.append(np.load(io.BytesIO(data), allow_pickle=False))
                    except (OSError, ValueError) as exc:
                        data, error = None, exc
                if data is None:
                    raise RunFolderError(f"{self.path}: test {i} is recorded as completed but {path.name} is "
                                         f"unreadable ({error}); start again with --overwrite", field="resume")
        return drives, responses

    def _check_test_file(self, path: Path, data: bytes) -> None:
        expected = self.state.get("tests", {}).get(path.name)
        if expected is not None and _sha256(data) != expected:
            raise RunFolderError(f"{path} was changed after the run recorded it (its sha256 is not the one in "
                                 f"{self.path / 'state.json'}); put the original back, or start again with "
                                 "--overwrite", field="resume")

    def _save_test(self, name: str, array) -> None:
        """Write ``tests/<name>`` (exactly the array) and keep its sha256 for the next state.json."""
        data = _npy_bytes(array)
        atomic_write(self.tests / name, lambda tmp: tmp.write_bytes(data), suffix=".tmp.npy")
        self.state.setdefault("tests", {})[name] = _sha256(data)

    def same_response(self, response, n: int):
        """The first of the first ``n`` tests whose recorded response is bit-identical to ``response``, or None."""
        h = _sha256(_npy_bytes(np.asarray(response)))
        recorded = self.state.get("tests", {})
        for i in range(n):
            name = f"response_{i:04d}.npy"
            known = recorded.get(name)
            if known is None and (self.tests / name).is_file():
                known = _sha256((self.tests / name).read_bytes())     # a folder of an earlier version
            if known == h:
                return i
        return None

    def saved_model(self):
        """The model saved by the run being resumed, or None."""
        from .identify import LinearModel

        path = self.path / "model.npz"
        return LinearModel.load(path) if path.is_file() else None

    def commit(self, it: int, drive, response, best, *, time, inputs, outputs, plays=None) -> None:
        """Put test ``it`` on disk (its drive and response, the :class:`~dfid_fmi.iterate.loop.Best` test so far),
        then record it as done."""
        from .io import write_timeseries_csv

        self.tests.mkdir(exist_ok=True)
        self._save_test(f"drive_{it:04d}.npy", drive)
        self._save_test(f"response_{it:04d}.npy", response)
        self._best_unwritten = self._best_unwritten or best.iteration == it
        now = _time.monotonic()
        if self._best_unwritten and now - self._csv_at >= CSV_INTERVAL_S:
            write_timeseries_csv(self.path / "drive.csv", time, best.drive, inputs)
            write_timeseries_csv(self.path / "response.csv", time, best.response, outputs)
            self._best_unwritten, self._csv_at = False, now
        self.state.update(completed_tests=it + 1, best_iteration=int(best.iteration), best_nee_db=float(best.nee_db))
        if plays is not None:
            self.state["rig_plays"] = int(plays)
        self._write_state()

    def reopen(self) -> int:
        """Read the state of the run in the folder (for a step of an external-rig iteration): tests completed."""
        self.state = self.read_json("state.json")
        if not self.state:
            raise RunFolderError(f"{self.path} holds no run state (state.json)", field="folder")
        self.fingerprint = self.state.get("fingerprint")
        return int(self.state.get("completed_tests", 0))

    def record(self, it: int, drive, response) -> None:
        """Record test ``it`` measured outside dfid (its drive and response), then count it as completed."""
        self.reopen()
        if it != self.state.get("completed_tests", 0):
            raise RunFolderError(f"{self.path}: test {it} is not the next one (completed: "
                                 f"{self.state.get('completed_tests', 0)})", field="tests")
        self.tests.mkdir(exist_ok=True)
        self._save_test(f"drive_{it:04d}.npy", drive)
        self._save_test(f"response_{it:04d}.npy", response)
        self.state["completed_tests"] = it + 1
        self._write_state()

    def finish(self, status: str) -> None:
        """Record the run's status (its end, after summary.json is written; or what it waits for)."""
        self.state["status"] = status
        self._write_state()

    def _file_digest(self, name: str) -> str:
        path = self.path / name
        st = path.stat()
        key = (st.st_size, st.st_mtime_ns, st.st_ino)     # every write is a new file (atomic rename)
        if self._digests.get(name, (None,))[0] != key:
            self._digests[name] = (key, digest(path))
        return self._digests[name][1]

    def _write_state(self) -> None:
        self.state["files"] = {name: self._file_digest(name) for name in _TRACKED if (self.path / name).is_file()}
        text = json.dumps(self.state, indent=2)
        atomic_write(self.path / "state.json", lambda tmp: tmp.write_text(text))

    # ------------------------------------------------------------------ reading a folder

    def check_consistent(self) -> None:
        """Every output file in the folder belongs to the run its state.json records (for reports).

        Raises
        ------
        RunFolderError
            A file is newer or older than the run (another run's leftover, a half-finished rerun).
        """
        state = self.read_json("state.json")
        if not state:
            return                                      # a folder of an earlier version: nothing to check
        recorded = state.get("files", {})
        for name in _TRACKED:
            path = self.path / name
            if not path.is_file():
                continue
            if name not in recorded:
                raise RunFolderError(f"{path} is not from the run recorded in {self.path / 'state.json'} (a leftover "
                                     "of another run?); rerun with --overwrite", field="folder")
            if digest(path) != recorded[name]:
                raise RunFolderError(f"{path} was changed after the run recorded in {self.path / 'state.json'} "
                                     "wrote it (another run wrote into this folder?)", field="folder")
        for name, expected in state.get("tests", {}).items():
            path = self.tests / name
            if not path.is_file():
                raise RunFolderError(f"{path} is missing: {self.path / 'state.json'} records it as a completed "
                                     "test", field="folder")
            if _sha256(path.read_bytes()) != expected:
                raise RunFolderError(f"{path} was changed after the run recorded it (its sha256 is not the one in "
                                     f"{self.path / 'state.json'})", field="folder")
