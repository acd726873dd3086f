"""Run folders: one run per folder, preflight before any test, every test on disk, clean errors."""

import errno
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.cli import main
from dfid_fmi.errors import DfidConfigError, OutputError, RunFolderError
from dfid_fmi.files import atomic_write
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.targets import preset_target

H = 0.001


@pytest.fixture()
def target(tmp_path):
    d = preset_target("paper-like", 4.0, H, seed=2)
    return write_timeseries_csv(tmp_path / "t.csv", np.arange(len(d)) * H, d, ["y"])


def _run(args):
    return main(["run", "--fmu", "suspension"] + args)


#: a law for the tests whose point is the run folder, not the law: no offline model fit before each test
#: (the default law's resume is tested below, in test_resume_keeps_the_default_laws_model_stage)
FOLDER_LAW = ["--method", "inverse-frf"]


def test_a_failed_write_names_the_file_and_leaves_no_temporary(tmp_path):
    def full(tmp):
        tmp.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputError, match=r"cannot write .*x\.csv: No space left on device \(the disk is full\)"):
        atomic_write(tmp_path / "x.csv", full)
    assert list(tmp_path.iterdir()) == []


def test_an_output_folder_that_cannot_be_made_fails_before_anything_is_played(target, tmp_path, capsys):
    assert _run(["--target", str(target), "--out", str(target / "sub")]) == 2
    err = capsys.readouterr().err
    assert "cannot create the output folder" in err and "identify" not in err


@pytest.mark.parametrize("kind, message", [("constant", "no dynamic content"), ("short", "at least 64 samples"),
                                           ("huge", "not a plausible measurement")])
def test_targets_no_run_can_replay_are_refused(tmp_path, kind, message, capsys):
    t = np.arange(4000) * H
    y = {"constant": np.full(4000, -0.04), "short": np.sin(t[:3]), "huge": 1e300 * np.sin(t)}[kind]
    path = write_timeseries_csv(tmp_path / f"{kind}.csv", t[:len(y)], y, ["y"])
    assert _run(["--target", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and "Traceback" not in err


def test_the_target_and_model_files_are_checked_before_the_fmu_plays_its_repeatability_probe(target, tmp_path,
                                                                                             monkeypatch, capsys):
    from dfid_fmi.rig import FmuRig

    probes = []                # every play of the probe, however the rig was opened
    check = FmuRig._check_repeatability
    monkeypatch.setattr(FmuRig, "_check_repeatability", lambda rig: probes.append(rig.path.name) or check(rig))
    t = np.arange(4000) * H
    y = np.sin(2 * np.pi * t)
    y[700] = np.nan
    bad = write_timeseries_csv(tmp_path / "nan.csv", t, y, ["y"])
    assert _run(["--target", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "NaN" in capsys.readouterr().err and probes == [] and not (tmp_path / "o").exists()
    (tmp_path / "fake.npz").write_text("not a model")
    assert _run(["--target", str(target), "--out", str(tmp_path / "o"), "--model", str(tmp_path / "fake.npz")]) == 2
    assert "is not a saved model" in capsys.readouterr().err and probes == [] and not (tmp_path / "o").exists()
    out = tmp_path / "good"
    assert _run(["--target", str(target), "--out", str(out), "--max-iter", "0"] + FOLDER_LAW) == 0
    assert len(probes) == 1 and json.loads((out / "summary.json").read_text())["status"] == "not converged"


def test_little_motion_around_an_offset_is_not_a_convergence(tmp_path):
    t = np.arange(4000) * H
    path = write_timeseries_csv(tmp_path / "small.csv", t, -0.0437 + 3e-4 * np.sin(2 * np.pi * 1.3 * t), ["y"])
    out = tmp_path / "o"
    assert _run(["--target", str(path), "--out", str(out), "--max-iter", "2"] + FOLDER_LAW) == 0
    summary = json.loads((out / "summary.json").read_text())
    # the paper's NEE of the zero drive is already below -25 dB: only the dynamic NEE tells the truth
    assert summary["threshold_on"] == "nee_dyn" and summary["iterations_to_threshold"] is None


@pytest.mark.slow
def test_a_folder_holding_another_run_is_refused_unless_overwritten(target, tmp_path, capsys):
    out = tmp_path / "o"
    assert _run(["--target", str(target), "--out", str(out), "--max-iter", "2"] + FOLDER_LAW) == 0
    (out / "drive.drv").write_text("stale")                       # a leftover of another run
    with pytest.raises(RunFolderError, match="drive.drv is not from the run"):
        from dfid_fmi.report import write_html_report

        write_html_report(out)
    assert _run(["--target", str(target), "--out", str(out), "--max-iter", "3"] + FOLDER_LAW) == 2
    assert "differs in stop.max_iter (2 there, 3 now)" in capsys.readouterr().err
    assert _run(["--target", str(target), "--out", str(out), "--max-iter", "3", "--overwrite"] + FOLDER_LAW) == 0
    assert not (out / "drive.drv").exists()
    assert json.loads((out / "run.json").read_text())["spec"]["stop"]["max_iter"] == 3
    assert main(["report", str(out)]) == 0


@pytest.mark.slow
def test_resume_in_python_is_bit_identical_with_seeded_noise(tmp_path):
    from dfid_fmi.runner import execute
    from dfid_fmi.spec import LawSpec, PlantSpec, RunSpec, StopRule, TargetSpec

    # adaptive-frf: a law whose every step depends on all the tests before it (its secant FRF updates)
    spec = RunSpec(plant=PlantSpec(fmu="suspension", outputs=("y",)), target=TargetSpec(preset="paper-like",
                   duration_s=4.0), stop=StopRule(threshold_db=-300, max_iter=6), noise_db=40.0, noise_seed=3,
                   law=LawSpec("adaptive-frf"))
    ref = execute(spec, tmp_path / "ref", progress=False)
    part = tmp_path / "part"
    shutil.copytree(tmp_path / "ref", part, ignore=shutil.ignore_patterns(".dfid-lock"))   # the same run, played
    # cut the record back to 3 completed tests, as a kill after test 2 would leave it
    state = json.loads((part / "state.json").read_text())
    state.update(completed_tests=3, status="running", rig_plays=state["rig_plays"] - 4)   # 7 tests -> 3
    (part / "state.json").write_text(json.dumps(state))
    (part / "summary.json").unlink()
    again = execute(spec, part, progress=False, resume=True)
    np.testing.assert_array_equal(again.result.drive, ref.result.drive)
    pd.testing.assert_frame_equal(again.result.log.drop(columns="wall_s"), ref.result.log.drop(columns="wall_s"))
    assert again.summary["resume"] == {"recorded_tests": 3, "replayed_tests": 3}     # said in summary.json
    assert "resume" not in ref.summary


@pytest.mark.slow
def test_resume_keeps_the_default_laws_model_stage(tmp_path):
    """The default law's Lur'e model is fitted on the identification record: the run folder's model.npz keeps it,
    so a resumed run takes the same model-based steps as the run never interrupted."""
    from dfid_fmi.identify import LinearModel
    from dfid_fmi.runner import execute
    from dfid_fmi.spec import PlantSpec, RunSpec, StopRule, TargetSpec

    spec = RunSpec(plant=PlantSpec(fmu="suspension", outputs=("y",)), target=TargetSpec(preset="paper-like",
                   duration_s=4.0), stop=StopRule(threshold_db=-300, max_iter=4))
    ref = execute(spec, tmp_path / "ref", progress=False)
    assert ref.summary["law"] == "lure-model" and ref.summary["law_settings"]["stages"].startswith("M")
    saved = LinearModel.load(tmp_path / "ref" / "model.npz")
    assert saved.data is not None and all(np.array_equal(a, b) for a, b in zip(saved.data, ref.model.data))
    part = tmp_path / "part"
    shutil.copytree(tmp_path / "ref", part, ignore=shutil.ignore_patterns(".dfid-lock"))   # the same run, played
    state = json.loads((part / "state.json").read_text())
    assert state["completed_tests"] == 5
    state.update(completed_tests=2, status="running")                     # as a kill after test 1 would leave it
    (part / "state.json").write_text(json.dumps(state))
    (part / "summary.json").unlink()
    again = execute(spec, part, progress=False, resume=True)
    assert again.summary["law_settings"]["stages"] == ref.summary["law_settings"]["stages"]
    np.testing.assert_array_equal(again.result.drive, ref.result.drive)
    pd.testing.assert_frame_equal(again.result.log.drop(columns="wall_s"), ref.result.log.drop(columns="wall_s"))


@pytest.mark.slow
def test_an_abort_limit_ends_the_run_with_the_test_logged(target, tmp_path, capsys):
    out = tmp_path / "o"
    d = pd.read_csv(target)["y"]
    # a limit the first correction's response crosses but the rig at rest does not
    limit = f"y={d.min() - 0.1 * (d.max() - d.min()):.6g}:{d.max() - 0.5 * (d.max() - d.min()):.6g}"
    assert _run(["--target", str(target), "--out", str(out), "--abort-response", limit]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("aborted")
    assert "limits" in summary["error"]
    log = pd.read_csv(out / "log.csv")
    assert log["event"].iloc[-1].split(";")[-1] in ("response limit", "predicted response limit")
    assert len(list((out / "tests").glob("response_*.npy"))) == len(log)


def test_abort_limits_name_known_outputs():
    from dfid_fmi.spec import PlantSpec, RunSpec, TargetSpec

    with pytest.raises(DfidConfigError, match=r"unknown output\(s\) \['z'\]"):
        RunSpec(plant=PlantSpec(fmu="suspension", outputs=("y",)), target=TargetSpec(preset="paper-like"),
                abort_response={"z": 0.1})
    with pytest.raises(DfidConfigError, match="LOW < HIGH"):
        RunSpec(plant=PlantSpec(fmu="suspension", outputs=("y",)), target=TargetSpec(preset="paper-like"),
                abort_response={"y": (0.2, 0.1)})


def test_identify_range_checks_its_options(capsys):
    for rms in ("-100", "nan"):
        assert main(["identify", "--fmu", "suspension", "--output", "y", "--rms", rms, "--out", "/tmp/never.npz"]) == 2
        assert "--rms must be a positive number" in capsys.readouterr().err


@pytest.mark.slow
def test_drive0_starts_from_a_given_drive(target, tmp_path):
    first = tmp_path / "a"
    assert _run(["--target", str(target), "--out", str(first), "--max-iter", "2", "--threshold-db", "-300"] + FOLDER_LAW) == 0
    second = tmp_path / "b"
    assert _run(["--target", str(target), "--out", str(second), "--max-iter", "0", "--drive0",
                 str(first / "drive.csv")] + FOLDER_LAW) == 0
    a, b = pd.read_csv(first / "log.csv"), pd.read_csv(second / "log.csv")
    assert b["nee_db"].iloc[0] == pytest.approx(a["nee_db"].min(), abs=1e-9)
