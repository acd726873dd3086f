"""Campaign files, local and Dask runners, resume after SIGKILL, failures, reports."""

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from dfid_fmi.campaign import CampaignError, load_campaign, run_campaign

pytestmark = pytest.mark.slow        # every test here plays runs, campaigns or subprocesses for seconds

SMALL = """
[campaign]
name = "small"
max_iter = 8

[plants.nonlinear]
fmu = "suspension"
inputs = ["F"]
outputs = ["y"]

[plants.linear]
fmu = "suspension"
outputs = ["y"]
start = { linear = true }

[targets.t]
preset = "paper-like"
duration_s = 3.0
seed = 1

[identification]
method = "ls"
rms = 2500.0
duration_s = 8.0
n_taps = 600

[methods.pt]
law = "pt-fxlms"
step = 1.0

[methods.frf]
law = "inverse-frf"
step = 0.8
"""


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _deterministic(df):
    return df.drop(columns=["wall_s"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """SMALL run once on a local pool of 2 workers: (campaign file, output folder, results), the reference
    the Dask and the kill-and-resume tests compare with (a case's results do not depend on the runner)."""
    folder = tmp_path_factory.mktemp("small")
    path = _write(folder, SMALL)
    out = folder / "out"
    return path, out, run_campaign(path, out, workers=2, progress=False)


def test_load_builds_the_grid(tmp_path):
    c = load_campaign(_write(tmp_path, SMALL))
    assert [(k.plant, k.target, k.method) for k in c.cases] == [
        ("nonlinear", "t", "pt"), ("nonlinear", "t", "frf"), ("linear", "t", "pt"), ("linear", "t", "frf")]
    assert c.settings["stop"].max_iter == 8 and c.identification["rms"] == 2500.0
    spec = c.cases[0].spec
    assert spec.stop.max_iter == 8 and spec.identification.rms == 2500.0 and spec.identification.n_taps == 600
    assert spec.law.name == "pt-fxlms" and spec.plant.inputs == ("F",) and spec.target.preset == "paper-like"


@pytest.mark.parametrize("edit, match", [
    (lambda s: s.replace('law = "inverse-frf"', 'law = "magic"'), r"c\.toml:\d+: methods\.frf\.law: unknown update law 'magic'"),
    (lambda s: s.replace("step = 0.8", 'step = "big"'), r"c\.toml:\d+: methods\.frf\.step: .*step must be a number"),
    (lambda s: s.replace("step = 0.8", "step = -1"), r"c\.toml:\d+: methods\.frf\.step: .*must be > 0"),
    (lambda s: s.replace('outputs = ["y"]\nstart', 'outputs = ["z"]\nstart'), r"c\.toml:\d+: plants\.linear\.outputs: .*no output named 'z'"),
    (lambda s: s.replace("start = { linear = true }", 'start = { m = "heavy" }'), r"c\.toml:\d+: plants\.linear\.start\.m: start value 'heavy' for 'm'"),
    (lambda s: s.replace("start = { linear = true }", "start = { mass = 3 }"), r"plants\.linear\.start\.mass: .*no variable named 'mass'"),
    (lambda s: s.replace('fmu = "suspension"\ninputs', 'fmu = "missing.fmu"\ninputs'), r"c\.toml:\d+: plants\.nonlinear\.fmu: 'missing\.fmu' is neither"),
    (lambda s: s.replace('method = "ls"', 'method = "h2"'), None),
    (lambda s: s.replace('preset = "paper-like"', 'preset = "gravel"'), r":\d+: targets\.t\.preset: unknown preset"),
    (lambda s: s.replace('fmu = "suspension"\ninputs', 'fmux = "suspension"\ninputs'), r":\d+: plants\.nonlinear\.fmux: unknown key"),
    (lambda s: s.replace("max_iter = 8", 'max_iter = "eight"'), r"c\.toml:4: campaign\.max_iter: must be an integer"),
    (lambda s: s.replace("step = 0.8", "stepp = 0.8"), r":\d+: methods\.frf\.stepp: 'stepp' is not an option of the inverse-frf law"),
    (lambda s: s + '\n[grid]\nplants = ["quarter"]\n', r":\d+: grid\.plants: unknown plant 'quarter'"),
    (lambda s: s.replace('rms = 2500.0', 'rms = -1.0'), r":\d+: identification\.rms: must be a positive number"),
    (lambda s: s.replace('[targets.t]\npreset = "paper-like"', '[targets.t]\ncsv = "nope.csv"'), r"targets\.t\.csv: target file not found"),
    (lambda s: s + "\n[[cases]]\nplant = 'nonlinear'\n", r"cases\.0: missing required key 'target'"),
    (lambda s: s.replace("[campaign]", "[campaign"), r"not valid TOML.*line 2"),
])
def test_validation_errors_name_key_and_line(tmp_path, edit, match):
    if match is None:   # valid: every identification method the CLI has is a campaign method too
        assert load_campaign(_write(tmp_path, edit(SMALL))).cases[0].spec.identification.method == "h2"
        return
    with pytest.raises(CampaignError, match=match):
        load_campaign(_write(tmp_path, edit(SMALL)))


def test_local_pool_campaign_and_rerun(small):
    path, out, df = small
    assert len(df) == 4 and set(df["status"]) <= {"converged", "not converged"}
    lin_frf = df[(df.plant == "linear") & (df.method == "frf")].iloc[0]
    assert lin_frf["status"] == "converged" and lin_frf["best_nee_db"] <= -40
    for folder in df["folder"]:
        for f in ("log.csv", "drive.csv", "response.csv", "model.npz", "summary.json"):
            assert (out / folder / f).is_file(), (folder, f)
    assert (out / "results.parquet").is_file()
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet")[["case", "status"]], df[["case", "status"]])
    # rerun: nothing left to do, same results
    again = run_campaign(path, out, workers=2, progress=False)
    pd.testing.assert_frame_equal(again, df)
    # (the campaign's HTML report: tests/test_report.py)


def test_campaign_with_the_nonlinear_model_law(tmp_path):
    text = SMALL.replace('[methods.frf]\nlaw = "inverse-frf"\nstep = 0.8',
                         '[methods.frf]\nlaw = "nonlinear-model"\nnarx_options = { degree = 3 }')
    df = run_campaign(_write(tmp_path, text + '\n[grid]\nplants = ["nonlinear"]\nmethods = ["frf"]\n'),
                      tmp_path / "nm", workers=1, progress=False)
    assert len(df) == 1 and df.iloc[0]["status"] == "converged" and df.iloc[0]["iterations_to_threshold"] <= 2


def test_campaign_with_rpc_target_and_drv_output(tmp_path):
    import numpy as np
    from dfid_fmi.rpc import read_rpc, write_rpc
    from dfid_fmi.targets import preset_target

    d = preset_target("paper-like", 3.0, 0.001, seed=2)
    write_rpc(tmp_path / "t.rsp", np.arange(len(d)) * 0.001, d, ["y"], ["m"])
    text = SMALL.replace('[targets.t]\npreset = "paper-like"\nduration_s = 3.0\nseed = 1',
                         '[targets.t]\nfile = "t.rsp"').replace('max_iter = 8', 'max_iter = 8\ndrive_format = "drv"')
    df = run_campaign(_write(tmp_path, text + '\n[grid]\nplants = ["linear"]\nmethods = ["frf"]\n'),
                      tmp_path / "rpc", workers=1, progress=False)
    assert df.iloc[0]["status"] == "converged"
    _, drv, names, units = read_rpc(tmp_path / "rpc" / df.iloc[0]["folder"] / "drive.drv")
    assert names == ("F",) and drv.shape == (3000, 1)
    assert tuple(units) == ("N",)          # the channel's unit from the FMU (was written without units)


def test_failed_case_is_recorded_and_others_go_on(tmp_path, capsys):
    # valid on load (an Integer parameter), fails when run: the FMU refuses nSubSteps = 0 at initialization
    bad = SMALL + '\n[plants.broken]\nfmu = "suspension"\noutputs = ["y"]\nstart = { nSubSteps = 0 }\n' + "".join(
        f'\n[[cases]]\nplant = "{p}"\ntarget = "t"\nmethod = "{m}"\n'          # one good case beside the two broken
        for p, m in (("broken", "pt"), ("linear", "frf"), ("broken", "frf")))
    out = tmp_path / "out"
    df = run_campaign(_write(tmp_path, bad), out, workers=2, progress=True)
    broken = df[df.plant == "broken"]
    assert len(broken) == 2 and (broken.status == "failed").all()
    assert (broken.error.str.len() > 0).all()
    assert (df[df.plant != "broken"].status != "failed").all()
    err = capsys.readouterr().err
    assert "failed (" in err   # the console names the reason, not just "failed"


def test_wrong_output_name_fails_on_load_before_any_case_runs(tmp_path):
    bad = SMALL + '\n[plants.broken]\nfmu = "suspension"\noutputs = ["nope"]\n'
    with pytest.raises(CampaignError, match=r"plants\.broken\.outputs: .*no output named 'nope'"):
        run_campaign(_write(tmp_path, bad), tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_dask_local_cluster_campaign(tmp_path, small):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        df = run_campaign(_write(tmp_path, SMALL), tmp_path / "dask", scheduler=cluster.scheduler_address,
                          progress=False)
    pd.testing.assert_frame_equal(_deterministic(df), _deterministic(small[2]))


def test_kill_and_resume_gives_identical_results(tmp_path, small):
    path = _write(tmp_path, SMALL)
    ref = small[2]
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "dfid_fmi.cli", "campaign", str(path), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    try:
        while time.time() < deadline:
            res = out / "results.csv"
            if res.is_file() and len(pd.read_csv(res)) >= 1:
                break
            if proc.poll() is not None:
                pytest.fail("the campaign ended before it could be killed")
            time.sleep(0.05)
        else:
            pytest.fail("no case finished in time")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    partial = pd.read_csv(out / "results.csv")
    assert 1 <= len(partial) < len(ref)
    resumed = run_campaign(path, out, workers=1, progress=False)
    pd.testing.assert_frame_equal(_deterministic(resumed), _deterministic(ref))
    # the finished cases were not redone
    for _, row in partial.iterrows():
        assert resumed.set_index("case").loc[row["case"], "wall_s"] == row["wall_s"]


def test_isolated_executor_survives_a_crashing_task():
    from dfid_fmi._executor import IsolatedProcessExecutor, RemoteError, WorkerCrashed

    with IsolatedProcessExecutor(max_workers=2) as ex:
        crash = ex.submit(_suicide)
        ok = ex.submit(pow, 2, 10)
        err = ex.submit(int, "x")
        with pytest.raises(WorkerCrashed, match="signal 9"):
            crash.result()
        assert ok.result() == 1024
        with pytest.raises(RemoteError, match="invalid literal"):
            err.result()


def _suicide():
    os.kill(os.getpid(), signal.SIGKILL)


def test_isolated_executor_recycles_workers():
    from dfid_fmi._executor import IsolatedProcessExecutor

    with IsolatedProcessExecutor(max_workers=2, tasks_per_worker=2) as ex:
        pids = [f.result() for f in [ex.submit(os.getpid) for _ in range(8)]]
    assert os.getpid() not in pids
    assert len(set(pids)) >= 4       # no worker ran more than 2 tasks
    assert max(pids.count(p) for p in set(pids)) <= 2
