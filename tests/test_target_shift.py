"""Target alignment: a target made with fmpy.simulate_fmu is one sample late on a feedthrough output
(the suspension's acceleration ``a``); a run notices it, says which --target-shift removes it, and
runs better with it; a target made by the rig itself shows no lag; a bad shift is refused in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dfid_fmi.alignment import estimate_lag, parse_shift, shift_target
from dfid_fmi.cli import main
from dfid_fmi.errors import DfidConfigError
from dfid_fmi.io import read_timeseries, write_timeseries_csv

H = 1e-3
K = 2000


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    """A known drive, the fmpy and rig responses to it (y, a), their target files and a model of the rig."""
    from fmpy import simulate_fmu
    from scipy.signal import butter, sosfilt

    from dfid_fmi.bundled import bundled_fmu
    from dfid_fmi.identify import identify
    from dfid_fmi.rig import FmuRig

    d = tmp_path_factory.mktemp("shift")
    fmu = str(bundled_fmu("suspension", 2))
    rng = np.random.default_rng(1)
    u = 800 * sosfilt(butter(4, 20, fs=1 / H, output="sos"), rng.standard_normal(K))
    t = np.arange(K) * H
    sig = np.array(list(zip(t, u)), dtype=[("time", float), ("F", float)])
    res = simulate_fmu(fmu, stop_time=(K - 1) * H, step_size=H, output_interval=H, input=sig, output=["y", "a"])
    fm = np.c_[res["y"][:K], res["a"][:K]]
    with FmuRig(fmu, inputs=["F"], outputs=["y", "a"]) as rig:
        own = rig.play(u[:, None])
    with FmuRig(fmu, inputs=["F"], outputs=["a"]) as rig:
        model = identify(rig, "ls", rms=160.0, band_hz=(0.0, 80.0), duration_s=6.0, n_taps=300, progress=False)
    model.save(d / "model.npz")
    write_timeseries_csv(d / "drive.csv", t, u[:, None], ["F"])
    write_timeseries_csv(d / "fmpy_a.csv", t, fm[:, 1:], ["a"])
    write_timeseries_csv(d / "rig_a.csv", t, own[:, 1:], ["a"])
    return {"dir": d, "fmpy": fm, "rig": own}


def _run(plant, target, name, *extra):
    d = plant["dir"]
    out = d / name
    rc = main(["run", "--fmu", "suspension", "--target", str(d / target), "--model", str(d / "model.npz"),
               "--drive0", str(d / "drive.csv"), "--threshold-db", "-300", "--max-iter", "2", "--out", str(out),
               *extra])
    assert rc == 0
    return json.loads((out / "summary.json").read_text())


def test_fmpy_target_is_detected_one_sample_late_on_the_feedthrough_output(plant):
    found = estimate_lag(plant["fmpy"], plant["rig"], ["y", "a"])
    assert found["channels"]["a"]["lag"] == 1          # response leads the target: fmpy records after doStep
    assert found["channels"]["y"]["lag"] == 0          # a displacement has no feedthrough: fmpy agrees
    assert found["overall"] is None
    assert "--target-shift a=-1" in found["message"] and "fmpy.simulate_fmu" in found["message"]
    assert estimate_lag(plant["rig"], plant["rig"], ["y", "a"])["message"] is None


@pytest.mark.slow
def test_run_says_the_shift_and_runs_better_with_it(plant, capsys):
    plain = _run(plant, "fmpy_a.csv", "plain")
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if x.startswith("alignment")]
    assert len(line) == 1 and "leads the target by 1 sample on all channels" in line[0]
    assert "rerun with --target-shift -1" in line[0]
    assert plain["target_shift"] == 0 and plain["target_lag"]["overall"] == 1 and plain["target_lag"]["test"] == 0

    shifted = _run(plant, "fmpy_a.csv", "shifted", "--target-shift", "-1")
    assert "alignment" not in capsys.readouterr().err
    assert shifted["target_shift"] == -1 and shifted["target_lag"]["overall"] == 0
    # the same tests played from the same known drive: the aligned target is replayed clearly better
    assert shifted["best_nee_db"] < plain["best_nee_db"] - 3.0


def test_target_made_by_the_rig_reports_no_lag(plant, capsys):
    s = _run(plant, "rig_a.csv", "own")
    assert "alignment" not in capsys.readouterr().err
    assert s["target_lag"]["overall"] == 0 and s["target_lag"]["message"] is None


@pytest.mark.parametrize("value, words", [("1.5", "not an integer"), ("x", "not an integer"),
                                          ("600", "quarter"), ("-500", "quarter"), ("q=-1", "not one of the outputs")])
def test_invalid_shift_is_refused_in_one_line_before_any_folder(plant, capsys, value, words):
    d = plant["dir"]
    out = d / f"bad{abs(hash(value))}"
    rc = main(["run", "--fmu", "suspension", "--target", str(d / "fmpy_a.csv"), "--model", str(d / "model.npz"),
               "--out", str(out), "--target-shift", value])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert err.startswith("dfid: error: --target-shift") and words in err
    assert not out.exists()


def test_shift_sign_and_edge_fill():
    x = np.arange(6.0)[:, None]
    assert shift_target(x, [-1])[:, 0].tolist() == [1, 2, 3, 4, 5, 5]     # one row earlier, last repeated
    assert shift_target(x, [2])[:, 0].tolist() == [0, 0, 0, 1, 2, 3]      # two rows later, first repeated
    assert parse_shift({"a": -1}, ["y", "a"]).tolist() == [0, -1]
    with pytest.raises(DfidConfigError, match="target_shift: must be an integer"):
        parse_shift(True, ["a"])


def test_iterate_init_shifts_the_target_it_iterates_on(plant, capsys):
    """`dfid iterate init --target-shift -1`: the folder's target is the shifted one, the summary says the shift,
    and a bad shift is refused in one line before any folder is made."""
    d = plant["dir"]
    out = d / "iter_shift"
    assert main(["iterate", "init", "--target", str(d / "fmpy_a.csv"), "--model", str(d / "model.npz"),
                 "--out", str(out), "--target-shift", "-1"]) == 0
    _, given, _ = read_timeseries(d / "fmpy_a.csv")
    _, kept, _ = read_timeseries(out / "target.csv")
    assert np.array_equal(kept[:-1, 0], given[1:, 0]) and kept[-1, 0] == given[-1, 0]
    assert json.loads((out / "run.json").read_text())["spec"]["target_shift"] == -1
    capsys.readouterr()
    bad = d / "iter_bad"
    rc = main(["iterate", "init", "--target", str(d / "fmpy_a.csv"), "--model", str(d / "model.npz"),
               "--out", str(bad), "--target-shift", "b=-1"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and err.startswith("dfid: error: --target-shift b")
    assert "not one of the outputs" in err and not bad.exists()
