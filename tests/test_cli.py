"""The `dfid fmu ...` commands."""

import subprocess
import sys

from dfid_fmi.cli import main


def test_fmu_info(fmu2_path, capsys):
    assert main(["fmu", "info", str(fmu2_path)]) == 0
    out = capsys.readouterr().out
    for word in ("FMI version", "2.0", "co-simulation", "stepSize=0.001", "F_static", "input", "output"):
        assert word in out


def test_fmu_build_and_validate(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Suspension.fmu" in out and "Suspension3.fmu" in out
    assert main(["fmu", "validate", str(tmp_path / "Suspension3.fmu")]) == 0


def test_missing_file_is_a_clean_error(tmp_path, capsys):
    assert main(["fmu", "info", str(tmp_path / "nope.fmu")]) == 2
    err = capsys.readouterr().err
    assert "not found" in err and "nope.fmu" in err and "Traceback" not in err


def test_console_script_runs(fmu2_path):
    proc = subprocess.run([sys.executable, "-m", "dfid_fmi.cli", "fmu", "info", str(fmu2_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "Suspension" in proc.stdout
