"""`dfid run` on FMUs nobody on the project tuned for: model exchange, FMI 3.0 arrays, no saved
state and no default step, Float32 inputs, an explicit solver unstable at its default step."""

import json

import numpy as np
import pytest

from dfid_fmi import bundled_fmu
from dfid_fmi.cli import main
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.rig import FmuRig


def _target(path, fmu, inputs, outputs, drive, step_size=None, **kw):
    """A reachable target: the FMU's own response to ``drive`` (written as CSV with the channel names)."""
    with FmuRig(fmu, inputs=inputs, outputs=outputs, **({"step_size": step_size} if step_size else {}), **kw) as rig:
        y = rig.play(drive)
        t = rig.time(drive.shape[0])
    return write_timeseries_csv(path, t, y, list(outputs))


def _smooth_drive(k, m, scale, seed=0, h=0.001):
    from dfid_fmi.targets import filtered_noise_target

    cols = [filtered_noise_target(k * h, h, cutoff_hz=3.0, rms=scale, seed=seed + j)[:, 0] for j in range(m)]
    return np.column_stack(cols)


def _run(tmp_path, name, args, capsys):
    out = tmp_path / name
    rc = main(["run", *args, "--max-iter", "8", "--threshold-on", "nee_dyn", "--out", str(out)])
    captured = capsys.readouterr()
    return rc, captured, out


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_suspension_runs_like_the_co_simulation_one(version, tmp_path, capsys):
    me, cs = bundled_fmu("suspension-me", version), bundled_fmu("suspension", version)
    t = _target(tmp_path / "t.csv", cs, ["F"], ["y"], _smooth_drive(6000, 1, 800.0))
    results = {}
    for label, fmu in (("me", me), ("cs", cs)):
        rc, cap, out = _run(tmp_path, label, ["--fmu", str(fmu), "--target", str(t), "--method", "inverse-frf"], capsys)
        assert rc == 0, cap.err
        results[label] = json.loads((out / "summary.json").read_text())
    assert results["me"]["status"] == results["cs"]["status"] == "converged"
    assert results["me"]["iterations_to_threshold"] == results["cs"]["iterations_to_threshold"]
    assert results["me"]["best_nee_dyn_db"] == pytest.approx(results["cs"]["best_nee_dyn_db"], abs=1.0)


@pytest.mark.slow
def test_fmi3_array_channels(tmp_path, capsys):
    fmu = bundled_fmu("statespace3", 3)
    t = _target(tmp_path / "t.csv", fmu, ["u[1]", "u[2]"], ["y[1]", "y[2]"], _smooth_drive(5000, 2, 20.0))
    rc, cap, out = _run(tmp_path, "ss", ["--fmu", str(fmu), "--input", "u[1]", "--input", "u[2]", "--target", str(t),
                                         "--method", "inverse-frf"], capsys)
    assert rc == 0, cap.err
    s = json.loads((out / "summary.json").read_text())
    assert s["inputs"] == ["u[1]", "u[2]"] and s["outputs"] == ["y[1]", "y[2]"] and s["status"] == "converged"


@pytest.mark.slow
def test_array_start_values_from_the_cli(tmp_path, capsys):
    fmu = bundled_fmu("statespace3", 3)
    t = _target(tmp_path / "t.csv", fmu, ["u[1]", "u[2]"], ["y[1]", "y[2]"], _smooth_drive(3000, 2, 20.0))
    rc, cap, _ = _run(tmp_path, "bad", ["--fmu", str(fmu), "--start", "x_start=1,2,3", "--target", str(t)], capsys)
    assert rc == 2 and "x_start" in cap.err and "4 values" in cap.err and "Traceback" not in cap.err
    rc, cap, out = _run(tmp_path, "ok", ["--fmu", str(fmu), "--start", "D=0,0,0,0", "--target", str(t),
                                         "--method", "inverse-frf"], capsys)
    assert rc == 0, cap.err


def test_no_default_step_needs_step_size(tmp_path, capsys):
    fmu = bundled_fmu("nosave", 2)
    t = _target(tmp_path / "t.csv", fmu, ["P"], ["dT"], _smooth_drive(4000, 1, 2.0, h=0.005), step_size=0.005)
    rc, cap, _ = _run(tmp_path, "missing", ["--fmu", str(fmu), "--target", str(t)], capsys)
    assert rc == 2 and "--step-size" in cap.err and "Traceback" not in cap.err
    rc, cap, out = _run(tmp_path, "given", ["--fmu", str(fmu), "--step-size", "0.005", "--target", str(t),
                                            "--method", "inverse-frf"], capsys)
    assert rc == 0, cap.err
    assert json.loads((out / "summary.json").read_text())["status"] == "converged"


def test_float32_input_and_typed_inputs(tmp_path, capsys):
    fmu = bundled_fmu("float32in", 3)
    t = _target(tmp_path / "t.csv", fmu, ["u"], ["w"], _smooth_drive(4000, 1, 1.0))
    rc, cap, out = _run(tmp_path, "f32", ["--fmu", str(fmu), "--input", "u", "--target", str(t),
                                          "--method", "inverse-frf"], capsys)
    assert rc == 0, cap.err
    assert json.loads((out / "summary.json").read_text())["status"] == "converged"
    rc, cap, _ = _run(tmp_path, "int", ["--fmu", str(fmu), "--input", "gear", "--target", str(t)], capsys)
    assert rc == 2 and "Int32" in cap.err and "no input named" not in cap.err


def test_diverging_fmu_ends_non_zero_with_the_reason(tmp_path, capsys):
    fmu = bundled_fmu("euler", 2)
    t = _target(tmp_path / "t.csv", fmu, ["F"], ["x"], _smooth_drive(8000, 1, 0.01), step_size=0.001)
    rc, cap, out = _run(tmp_path, "default-step", ["--fmu", str(fmu), "--target", str(t), "--resample"], capsys)
    assert rc != 0
    assert "unstable" in cap.err and "--step-size" in cap.err and "Traceback" not in cap.err
    assert "converged" not in cap.out
    rc, cap, out = _run(tmp_path, "small-step", ["--fmu", str(fmu), "--step-size", "0.001", "--target", str(t),
                                                 "--method", "inverse-frf"], capsys)
    assert rc == 0, cap.err


def test_run_says_why_it_needs_an_input(tmp_path, capsys):
    import zipfile

    src, dst = bundled_fmu("suspension", 2), tmp_path / "noinput.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.decode().replace('causality="input" variability="continuous"',
                                             'causality="parameter" variability="tunable" initial="exact"').encode()
            zout.writestr(item, data)
    t = write_timeseries_csv(tmp_path / "t.csv", np.arange(100) * 1e-3, np.full((100, 1), -0.05), ["y"])
    rc, cap, _ = _run(tmp_path, "noinput", ["--fmu", str(dst), "--target", str(t)], capsys)
    assert rc == 2 and "has no Float64/Float32 input" in cap.err and "needs at least one input" in cap.err
