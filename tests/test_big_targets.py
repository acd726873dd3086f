"""Large targets: the CSV is read in chunks, a large one announced at once and then a progress line on stderr
every second; its names alone are read from the header, and a run's memory estimate is said before anything is
played — or the run is refused in one line when the estimate exceeds the machine (or DFID_MEMORY_LIMIT)."""

import sys
import time

import numpy as np
import pytest

from dfid_fmi import io as dio
from dfid_fmi.cli import main
from dfid_fmi.errors import DfidConfigError
from dfid_fmi.identify import LinearModel
from dfid_fmi.memory import available_memory, check_run_memory, run_memory

ROWS = 2_000_000


@pytest.fixture(scope="module")
def big_csv(tmp_path_factory):
    """A 2-million-row target CSV (time, y), written in blocks."""
    path = tmp_path_factory.mktemp("big") / "big.csv"
    k = np.arange(ROWS)
    with open(path, "w") as f:
        f.write("time,y\n")
        f.write("\n".join(map("{:.3f},{:.6f}".format, (k * 0.001).tolist(), (0.01 * np.sin(k * 0.007)).tolist())))
        f.write("\n")
    return path


class _Stamped:
    """A stderr that remembers when each line was written."""

    def __init__(self):
        self.lines = []

    def write(self, text):
        for line in text.splitlines():
            if line.strip():
                self.lines.append((time.monotonic(), line))

    def flush(self):
        pass


def test_a_big_csv_says_its_progress_within_a_second_or_two(big_csv, monkeypatch):
    err = _Stamped()
    monkeypatch.setattr(sys, "stderr", err)
    t0 = time.monotonic()
    t, d, names = dio.read_timeseries_csv(big_csv)
    assert d.shape == (ROWS, 1) and names == ("y",) and t[-1] == pytest.approx((ROWS - 1) * 0.001)
    assert big_csv.stat().st_size > dio.ANNOUNCE_BYTES
    progress = [(at, line) for at, line in err.lines if line.startswith(f"reading {big_csv}")]
    assert progress and progress[0][0] - t0 < 2.0, err.lines
    assert progress[0][1].endswith(" MB) ...")


def test_progress_lines_come_every_interval_and_a_small_file_says_nothing(big_csv, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(dio, "CSV_CHUNK_ROWS", 200_000)
    dio.read_timeseries_csv(big_csv, progress_interval_s=0.0)
    lines = capsys.readouterr().err.splitlines()[1:]                # after the announcement
    assert len(lines) == ROWS // 200_000 and lines[-1].startswith(f"reading {big_csv}: 2,000,000 rows, ")
    small = dio.write_timeseries_csv(tmp_path / "small.csv", np.arange(100) * 0.01, np.ones((100, 1)), ["y"])
    dio.read_timeseries_csv(small)
    assert capsys.readouterr().err == ""
    dio.read_timeseries_csv(big_csv, progress=False, progress_interval_s=0.0)
    assert capsys.readouterr().err == ""


def test_a_large_file_is_announced_when_its_reading_starts(big_csv, monkeypatch, capsys):
    monkeypatch.setattr(dio, "ANNOUNCE_BYTES", 1_000_000)
    monkeypatch.setattr(dio, "PROGRESS_INTERVAL_S", 1000.0)
    dio.read_timeseries_csv(big_csv)
    first = capsys.readouterr().err.splitlines()[0]
    assert first.startswith(f"reading {big_csv} (") and first.endswith(" MB) ...")


def test_chunked_reading_keeps_its_errors(tmp_path, monkeypatch):
    monkeypatch.setattr(dio, "CSV_CHUNK_ROWS", 10)
    rows = "\n".join(f"{k * 0.1},{k}" for k in range(35)) + "\n3.5,oops\n"
    path = tmp_path / "bad.csv"
    path.write_text("time,y\n" + rows)
    with pytest.raises(dio.TimeSeriesError, match="non-numeric"):
        dio.read_timeseries_csv(path)
    (tmp_path / "header.csv").write_text("time,y\n")
    with pytest.raises(dio.TimeSeriesError, match="has 0 data row"):
        dio.read_timeseries_csv(tmp_path / "header.csv")


def test_the_names_come_from_the_header_alone(big_csv, tmp_path):
    t0 = time.monotonic()
    assert dio.read_channel_names(big_csv) == ("y",)
    assert time.monotonic() - t0 < 1.0
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n3,4\n")
    with pytest.raises(dio.TimeSeriesError, match="the first column must be 'time'"):
        dio.read_channel_names(bad)


def test_the_estimate_and_the_refusal(monkeypatch, capsys):
    assert run_memory(10_000_000, 1, 1) == 10_000_000 * 2 * 8 * 32
    assert run_memory(1000, 1, 2, kept_tests=10) == 1000 * 3 * 8 * 42
    assert available_memory() > 0
    monkeypatch.setenv("DFID_MEMORY_LIMIT", "inf")
    check_run_memory(10_000_000, 1, 1, where="t.csv")
    assert capsys.readouterr().err.startswith("memory: the run needs about 5.1 GB (10,000,000 rows x 2 channels")
    check_run_memory(1000, 1, 1, where="t.csv")
    assert capsys.readouterr().err == ""              # a small run needs no word
    monkeypatch.setenv("DFID_MEMORY_LIMIT", "1G")
    with pytest.raises(DfidConfigError, match=r"^t.csv: the run needs about 5.1 GB of memory \(10,000,000 rows x 2 "
                                              r"channels\) but 1.0 GB are allowed by DFID_MEMORY_LIMIT"):
        check_run_memory(10_000_000, 1, 1, where="t.csv")
    monkeypatch.delenv("DFID_MEMORY_LIMIT")
    with pytest.raises(DfidConfigError, match="are available"):
        check_run_memory(10 ** 12, 4, 4, where="t.csv")
    monkeypatch.setenv("DFID_MEMORY_LIMIT", "lots")
    with pytest.raises(DfidConfigError, match="DFID_MEMORY_LIMIT='lots' must be a size"):
        check_run_memory(1000, 1, 1, where="t.csv")


def test_iterate_init_says_the_estimate_or_refuses_before_writing_anything(big_csv, tmp_path, monkeypatch, capsys):
    model = tmp_path / "model.npz"
    LinearModel(taps=np.array([0.5, 0.3]), step_size=0.001, inputs=("u",), outputs=("y",)).save(model)
    monkeypatch.setenv("DFID_MEMORY_LIMIT", "100M")
    out = tmp_path / "it"
    assert main(["iterate", "init", "--target", str(big_csv), "--model", str(model), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"dfid: error: {big_csv}: the run needs about 1.0 GB of memory (2,000,000 rows x 2 "
                              "channels) but 100 MB are allowed by DFID_MEMORY_LIMIT")
    assert not out.exists()
