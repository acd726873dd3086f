"""Iterating with a physical rig (`dfid iterate init / next / status / run`): the responses come from
playing each drive through the bundled FMU outside dfid (tests/rigs/play_suspension.py, fmpy only),
and the iteration converges exactly like `dfid run` on the same model."""

import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.cli import main
from dfid_fmi.errors import RunFolderError, TimeSeriesError
from dfid_fmi.external import iterate_next, iterate_status
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.targets import preset_target

PLAY = Path(__file__).parent / "rigs" / "play_suspension.py"


@pytest.fixture(scope="module")
def setup(tmp_path_factory, fmu2_path):
    folder = tmp_path_factory.mktemp("external")
    d = preset_target("paper-like", 5.0, 0.001, seed=4)
    target = write_timeseries_csv(folder / "target.csv", np.arange(len(d)) * 0.001, d, ["y"])
    model = folder / "model.npz"
    assert main(["identify", "--fmu", str(fmu2_path), "--output", "y", "--method", "ls", "--rms", "2500",
                 "--duration", "10", "--taps", "800", "--out", str(model)]) == 0
    ref = folder / "ref"
    assert main(["run", "--fmu", str(fmu2_path), "--target", str(target), "--model", str(model), "--method",
                 "inverse-frf", "--max-iter", "8", "--out", str(ref)]) == 0
    return folder, target, model, ref, fmu2_path


def _play(fmu, drive, response):
    subprocess.run([sys.executable, str(PLAY), str(fmu), str(drive), str(response)], check=True, timeout=120)


def _same_as_run(ref, folder):
    a = pd.read_csv(ref / "log.csv").drop(columns=["wall_s"])
    b = pd.read_csv(folder / "log.csv").drop(columns=["wall_s"])
    pd.testing.assert_frame_equal(b, a)
    np.testing.assert_array_equal(pd.read_csv(folder / "drive.csv").to_numpy(), pd.read_csv(ref / "drive.csv").to_numpy())


@pytest.mark.slow
def test_physical_rig_iteration_converges_like_dfid_run(setup, capsys):
    folder, target, model, ref, fmu = setup
    out = folder / "rig"
    assert main(["iterate", "init", "--target", str(target), "--model", str(model), "--method", "inverse-frf",
                 "--max-iter", "8", "--out", str(out)]) == 0
    assert "drive_0000.csv" in capsys.readouterr().out
    for test in range(20):
        status = iterate_status(out)
        if status["next_drive"] is None:
            break
        response = folder / f"measured_{test}.csv"
        _play(fmu, status["next_drive"], response)
        assert main(["iterate", "next", str(out), "--response", str(response)]) == 0
    status = iterate_status(out)
    assert status["status"].startswith("converged")
    _same_as_run(ref, out)
    assert main(["iterate", "status", str(out)]) == 0
    assert "converged" in capsys.readouterr().out
    # nothing is waiting for a response any more
    with pytest.raises(RunFolderError, match="no drive is waiting"):
        iterate_next(out, folder / "measured_0.csv")


@pytest.fixture(scope="module")
def commanded(setup):
    """An iteration whose every test the rig command played (``dfid iterate run``)."""
    folder, target, model, ref, fmu = setup
    out = folder / "cmd"
    assert main(["iterate", "init", "--target", str(target), "--model", str(model), "--method", "inverse-frf",
                 "--max-iter", "8", "--out", str(out)]) == 0
    command = " ".join(shlex.quote(a) for a in (sys.executable, str(PLAY), str(fmu))) + " {drive} {response}"
    assert main(["iterate", "run", str(out), "--rig-command", command]) == 0
    return out


@pytest.mark.slow
def test_rig_command_plays_every_test(setup, commanded):
    ref = setup[3]
    assert iterate_status(commanded)["status"].startswith("converged")
    _same_as_run(ref, commanded)


@pytest.mark.slow
def test_iterate_and_run_write_summaries_with_the_same_keys(setup, commanded):
    """One summary writer: `dfid iterate` and `dfid run` describe a run with the same keys and status words."""
    ref = setup[3]
    it, run = (json.loads((f / "summary.json").read_text()) for f in (commanded, ref))
    assert set(it) == set(run)
    assert it["status"] == run["status"] and it["law"] == run["law"] == "inverse-frf"
    assert it["law_settings"] == run["law_settings"] and it["model"]["method"] == run["model"]["method"] == "ls"
    assert it["fmu"] is None and run["fmu"].endswith(".fmu")
    for key in ("iterations_played", "iterations_to_threshold", "best_iteration", "best_nee_db", "threshold_db",
                "threshold_on"):
        assert it[key] == run[key], key


def test_the_python_default_law_is_the_cli_one(setup, tmp_path):
    """`iterate_init` without a law starts the run with the law `dfid run` and `dfid iterate init` default to."""
    from dfid_fmi.external import iterate_init
    from dfid_fmi.iterate import DEFAULT_LAW

    folder, target, model, ref, fmu = setup
    iterate_init(target, model, tmp_path / "default", progress=False)
    assert json.loads((tmp_path / "default" / "run.json").read_text())["spec"]["law"]["name"] == DEFAULT_LAW


def test_a_wrong_response_file_is_refused_and_nothing_recorded(setup, tmp_path):
    folder, target, model, ref, fmu = setup
    out = tmp_path / "bad"
    main(["iterate", "init", "--target", str(target), "--model", str(model), "--out", str(out)])
    n = len(pd.read_csv(target))
    cases = {"short": pd.DataFrame({"time": np.arange(n - 5) * 0.001, "y": 0.0}),
             "channel": pd.DataFrame({"time": np.arange(n) * 0.001, "z": 0.0}),
             "step": pd.DataFrame({"time": np.arange(n) * 0.002, "y": 0.0}),
             "nan": pd.DataFrame({"time": np.arange(n) * 0.001, "y": np.r_[np.zeros(n - 1), np.nan]})}
    for name, frame in cases.items():
        path = tmp_path / f"{name}.csv"
        frame.to_csv(path, index=False)
        with pytest.raises(TimeSeriesError):
            iterate_next(out, path)
        assert iterate_status(out)["completed_tests"] == 0, name
    with pytest.raises(RunFolderError, match="holds another run|holds a run"):
        main_args = ["iterate", "init", "--target", str(target), "--model", str(model), "--max-iter", "3",
                     "--out", str(out)]
        from dfid_fmi.external import iterate_init
        from dfid_fmi.iterate.stopping import StopRule

        iterate_init(target, model, out, stop=StopRule(max_iter=3))
    assert main(main_args) == 2
