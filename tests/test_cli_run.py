"""`dfid run` end to end on the bundled FMU, and its error handling."""

import json

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.cli import main
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.targets import filtered_noise_target


@pytest.fixture(scope="module")
def target_csv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("target")
    d = filtered_noise_target(8.0, 0.001, cutoff_hz=4.0, rms=0.01, seed=5)
    return write_timeseries_csv(folder / "target.csv", np.arange(len(d)) * 0.001, d, ["y"])


@pytest.mark.parametrize("method", ["pt-fxlms", "inverse-fir", "inverse-frf", "norm-optimal", "refit-inverse",
                                    "nonlinear-model"])
def test_run_round_trip(method, target_csv, tmp_path, capsys):
    out = tmp_path / method
    rc = main(["run", "--fmu", "suspension", "--input", "F", "--output", "y", "--target", str(target_csv),
               "--method", method, "--max-iter", "30", "--out", str(out)]
              # the paper's law on the paper's criterion: on the dynamic NEE (the default) it needs more than 30
              + (["--threshold-on", "nee"] if method == "pt-fxlms" else []))
    assert rc == 0
    text = capsys.readouterr().out
    assert f"{method}: converged;" in text and "not converged" not in text
    log = pd.read_csv(out / "log.csv")
    drive = pd.read_csv(out / "drive.csv")
    response = pd.read_csv(out / "response.csv")
    assert list(drive.columns) == ["time", "F"] and list(response.columns) == ["time", "y"]
    target = pd.read_csv(target_csv)
    np.testing.assert_allclose(drive["time"], target["time"])
    e = target["y"].to_numpy() - response["y"].to_numpy()
    nee = 10 * np.log10(np.sum(e ** 2) / np.sum(target["y"].to_numpy() ** 2))
    assert nee <= -40 and nee == pytest.approx(log["nee_db"].min(), abs=1e-9)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["iterations_to_threshold"] == len(log) - 1
    assert (out / "model.npz").is_file()


def test_run_with_given_model_and_slices(target_csv, tmp_path, capsys):
    assert main(["identify", "--fmu", "suspension", "--output", "y", "--method", "ls", "--rms", "900",
                 "--band", "0:12", "--duration", "20", "--out", str(tmp_path / "m.npz")]) == 0
    out = tmp_path / "sliced"
    rc = main(["run", "--fmu", "suspension", "--target", str(target_csv), "--model", str(tmp_path / "m.npz"),
               "--method", "pt-fxlms", "--slice", "2:3", "--slice", "5:6", "--max-iter", "3",
               "--threshold-db", "-100", "--out", str(out)])
    assert rc == 0
    drive = pd.read_csv(out / "drive.csv")
    t = drive["time"].to_numpy()
    outside = ~(((t >= 2) & (t <= 3)) | ((t >= 5) & (t <= 6)))
    assert np.all(drive["F"].to_numpy()[outside] == 0.0)
    assert np.any(drive["F"].to_numpy()[~outside] != 0.0)


def test_swap_in_plant_in_other_units_needs_no_tuning(tmp_path, capsys):
    """The same suspension with the force in kN (all force parameters / 1000): defaults still work."""
    d = filtered_noise_target(8.0, 0.001, cutoff_hz=4.0, rms=0.01, seed=6)
    csv = write_timeseries_csv(tmp_path / "t.csv", np.arange(len(d)) * 0.001, d, ["y"])
    starts = ["m=0.2", "b=3", "c1=95", "c2=1200", "c3=12000", "F_static=-3.25"]
    args = ["run", "--fmu", "suspension", "--target", str(csv), "--method", "inverse-frf", "--max-iter", "20",
            "--out", str(tmp_path / "kN")]
    for s in starts:
        args += ["--start", s]
    assert main(args) == 0
    drive = pd.read_csv(tmp_path / "kN" / "drive.csv")["F"].to_numpy()
    assert 0.05 < np.sqrt(np.mean(drive ** 2)) < 5  # kN, not N
    assert json.loads((tmp_path / "kN" / "summary.json").read_text())["status"] == "converged"


@pytest.mark.parametrize("content, match", [
    ("time,y\n0,-0.05\n0.001,nan\n0.002,-0.05\n", "NaN"),
    ("time,y\n0,-0.05\n0.001,-0.05\n0.003,-0.05\n", "not uniform"),
    ("time,y\n0,-0.05\n0.002,-0.05\n0.004,-0.05\n", "time step of 0.002 s but the rig's step is 0.001 s"),
    ("time,z\n0,-0.05\n0.001,-0.05\n", "no output named 'z'"),
    ("", "empty"),
])
def test_bad_targets_are_clean_errors(content, match, tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text(content)
    rc = main(["run", "--fmu", "suspension", "--target", str(csv), "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert match in err


def test_missing_output_column(target_csv, tmp_path, capsys):
    rc = main(["run", "--fmu", "suspension", "--output", "v", "--target", str(target_csv), "--out", str(tmp_path)])
    assert rc == 2 and "no column(s) ['v']" in capsys.readouterr().err


def test_slice_outside_record(target_csv, tmp_path, capsys):
    rc = main(["run", "--fmu", "suspension", "--target", str(target_csv), "--slice", "7:12",
               "--out", str(tmp_path / "o")])
    assert rc == 2 and "outside the record" in capsys.readouterr().err


def test_unknown_method(target_csv, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--fmu", "suspension", "--target", str(target_csv), "--method", "magic", "--out", str(tmp_path)])
    assert info.value.code == 2
    assert "invalid choice: 'magic'" in capsys.readouterr().err


def test_diverging_step_rolls_back_and_keeps_log(target_csv, tmp_path, capsys):
    out = tmp_path / "div"
    rc = main(["run", "--fmu", "suspension", "--target", str(target_csv), "--method", "pt-fxlms",
               "--step", "6", "--max-iter", "10", "--threshold-db", "-100", "--out", str(out)])
    assert rc == 0
    log = pd.read_csv(out / "log.csv")
    assert log["event"].fillna("").str.contains("rollback").any()
    drive = pd.read_csv(out / "drive.csv")["F"].to_numpy()
    best = log["nee_db"].idxmin()
    assert len(drive) == 8000 and np.isfinite(drive).all()
    assert json.loads((out / "summary.json").read_text())["best_iteration"] == int(log.loc[best, "iteration"])


def test_target_command(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["target", "--preset", "broadband", "--duration", "5", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "8-16 Hz" in text and "% of dynamic energy" in text
    df = pd.read_csv(out)
    assert list(df.columns) == ["time", "y"] and len(df) == 5000


@pytest.mark.slow
def test_run_mimo_halfcar_with_multi_column_target(tmp_path, capsys):
    from dfid_fmi.targets import preset_target

    d = np.hstack([preset_target("paper-like", 6.0, 0.001, seed=0), preset_target("paper-like", 6.0, 0.001, seed=1)])
    csv = write_timeseries_csv(tmp_path / "t.csv", np.arange(len(d)) * 0.001, d, ["y_front", "y_rear"])
    out = tmp_path / "hc"
    rc = main(["run", "--fmu", "halfcar", "--input", "F_front", "--input", "F_rear", "--target", str(csv),
               "--method", "inverse-frf", "--max-iter", "15", "--out", str(out)])
    assert rc == 0
    log = pd.read_csv(out / "log.csv")
    assert {"nee_db[y_front]", "nee_db[y_rear]", "drive_rms[F_front]", "drive_rms[F_rear]"} <= set(log.columns)
    assert list(pd.read_csv(out / "drive.csv").columns) == ["time", "F_front", "F_rear"]
    assert json.loads((out / "summary.json").read_text())["status"] == "converged"


def test_summary_line_names_the_threshold_given(target_csv, tmp_path, capsys):
    out = tmp_path / "thr"
    rc = main(["run", "--fmu", "suspension", "--output", "y", "--target", str(target_csv), "--method", "inverse-frf",
               "--threshold-db", "-25", "--max-iter", "10", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["threshold_db"] == -25
    assert f"-25 dB reached at iteration {summary['iterations_to_threshold']}" in text
    assert "-40 dB" not in text


def test_user_errors_are_one_line_and_bugs_keep_their_traceback(target_csv, tmp_path, capsys, monkeypatch):
    rc = main(["run", "--fmu", "suspension", "--output", "nope", "--target", str(target_csv), "--out",
               str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert rc == 2 and "no output named 'nope'" in err and "Traceback" not in err
    # a ValueError that is not a project error is a bug: it propagates with its traceback
    import dfid_fmi.runner as runner

    def broken(*a, **k):
        raise ValueError("a bug")

    monkeypatch.setattr(runner, "execute", broken)
    with pytest.raises(ValueError, match="a bug"):
        main(["run", "--fmu", "suspension", "--output", "y", "--target", str(target_csv), "--out",
              str(tmp_path / "bug")])
