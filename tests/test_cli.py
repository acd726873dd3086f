"""The `dfid fmu ...` commands."""

import subprocess
import sys

import pytest

from dfid_fmi.cli import main


def test_fmu_info(fmu2_path, capsys):
    assert main(["fmu", "info", str(fmu2_path)]) == 0
    out = capsys.readouterr().out
    for word in ("FMI version", "2.0", "co-simulation", "stepSize=0.001", "F_static", "input", "output"):
        assert word in out


@pytest.mark.slow
def test_fmu_build_and_validate(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Suspension.fmu" in out and "Suspension3.fmu" in out
    assert main(["fmu", "validate", str(tmp_path / "Suspension3.fmu")]) == 0


def test_missing_file_is_a_clean_error(tmp_path, capsys):
    assert main(["fmu", "info", str(tmp_path / "nope.fmu")]) == 2
    err = capsys.readouterr().err
    assert "not found" in err and "nope.fmu" in err and "Traceback" not in err


@pytest.mark.slow
def test_console_script_runs(fmu2_path):
    proc = subprocess.run([sys.executable, "-m", "dfid_fmi.cli", "fmu", "info", str(fmu2_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "Suspension" in proc.stdout


@pytest.mark.slow
def test_identify_writes_model_and_prints_quality(tmp_path, capsys):
    from dfid_fmi.identify import LinearModel
    from dfid_fmi.io import write_timeseries_csv
    import numpy as np

    drive_csv = write_timeseries_csv(tmp_path / "drive.csv", np.arange(3000) * 0.001,
                                     300.0 * np.sin(np.arange(3000) * 0.01), ["F"])
    out = tmp_path / "m" / "model.npz"
    rc = main(["identify", "--fmu", "suspension", "--input", "F", "--output", "y", "--start", "linear=true",
               "--method", "ls", "--rms", "2500", "--duration", "10", "--taps", "800",
               "--drive", str(drive_csv), "--out", str(out), "--plot"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "identification" in text and "fresh excitation" in text and "drive" in text
    model = LinearModel.load(out)
    assert model.n_taps == 800 and model.method == "ls"
    assert model.quality["drive"] < -40
    assert out.with_suffix(".png").is_file()


def test_identify_requires_rms(tmp_path, capsys):
    assert main(["identify", "--fmu", "suspension", "--out", str(tmp_path / "m.npz")]) == 2
    assert "--rms is required" in capsys.readouterr().err


def test_identify_bad_start_value(tmp_path, capsys):
    assert main(["identify", "--fmu", "suspension", "--start", "mass=3", "--rms", "1",
                 "--out", str(tmp_path / "m.npz")]) == 2
    assert "no variable named 'mass'" in capsys.readouterr().err
