import numpy as np
import pytest

from dfid_fmi.io import TimeSeriesError, read_timeseries_csv, write_timeseries_csv


def test_round_trip_exact(tmp_path):
    t = np.arange(100) * 0.001
    data = np.random.default_rng(0).normal(size=(100, 2))
    path = write_timeseries_csv(tmp_path / "x.csv", t, data, ["y", "v"])
    t2, d2, names = read_timeseries_csv(path, step_size=0.001)
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(d2, data)
    assert names == ("y", "v")
    _, only_v, _ = read_timeseries_csv(path, channels=["v"])
    np.testing.assert_array_equal(only_v[:, 0], data[:, 1])


@pytest.mark.parametrize("text, match", [
    ("", "empty"),
    ("a,b\n1,2\n2,3\n", "first column must be 'time'"),
    ("time,y\n0,1\n", "at least 2"),
    ("time,y\n0,1\n0.001,nan\n", r"'y' has 1 NaN/inf"),
    ("time,y\n0,1\n0.001,2\n0.003,3\n", "not uniform"),
    ("time,y\n0,1\n0.001,x\n", "non-numeric"),
])
def test_bad_files(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(TimeSeriesError, match=match):
        read_timeseries_csv(path)


def test_missing_column_and_step(tmp_path):
    path = write_timeseries_csv(tmp_path / "x.csv", np.arange(10) * 0.002, np.zeros(10), ["y"])
    with pytest.raises(TimeSeriesError, match=r"no column\(s\) \['z'\]; its columns are \['y'\]"):
        read_timeseries_csv(path, channels=["z"])
    with pytest.raises(TimeSeriesError, match="time step of 0.002 s but the rig's step is 0.001 s"):
        read_timeseries_csv(path, step_size=0.001)
    with pytest.raises(TimeSeriesError, match="not found"):
        read_timeseries_csv(tmp_path / "none.csv")
