"""One process per run folder, no half-made folder after a refused command, digests of every test file.

The lock (dfid_fmi.lock): two `dfid run` into one folder at once leave one run's files and refuse the
other in one line; a held folder is refused naming the holder's pid; a dead holder's lock is taken
over and said once. Refused flags leave no folder behind. state.json's sha256 of every test file
refuses a hand-edited test file on resume and in a report; `dfid iterate next` refuses a response
bit-identical to an earlier one unless --force.
"""

import hashlib
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.cli import main
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.lock import LOCK_NAME
from dfid_fmi.targets import preset_target

pytestmark = pytest.mark.usefixtures("fmu2_path")     # the bundled FMU is built

DFID = [sys.executable, "-m", "dfid_fmi.cli"]
H = 0.001


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A 2 s target and a small model of the bundled suspension (no identification inside the runs)."""
    folder = tmp_path_factory.mktemp("lock")
    d = preset_target("paper-like", 2.0, H, seed=5)
    target = write_timeseries_csv(folder / "target.csv", np.arange(len(d)) * H, d, ["y"])
    model = folder / "model.npz"
    assert main(["identify", "--fmu", "suspension", "--output", "y", "--method", "ls", "--rms", "2500",
                 "--duration", "4", "--taps", "300", "--out", str(model)]) == 0
    return target, model


def _run_args(files, out, method="inverse-frf", max_iter=3):
    target, model = files
    return ["run", "--fmu", "suspension", "--target", str(target), "--model", str(model), "--method", method,
            "--max-iter", str(max_iter), "--threshold-db", "-300", "--out", str(out)]


def _one_line_error(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert "Traceback" not in stderr
    errors = [line for line in lines if line.startswith("dfid: error: ")]
    assert len(errors) == 1, stderr
    return errors[0]


def _holder(folder):
    """A process that holds ``folder``'s lock until its stdin closes (or it is killed)."""
    code = ("import sys; from dfid_fmi.lock import lock_folder\n"
            f"with lock_folder({str(folder)!r}, command='holder'):\n"
            "    print('locked', flush=True); sys.stdin.read()")
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


@pytest.mark.slow
def test_two_concurrent_runs_into_one_folder_leave_one_run(files, tmp_path):
    out = tmp_path / "both"
    procs = [subprocess.Popen(DFID + _run_args(files, out, method), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for method in ("pt-fxlms", "inverse-frf")]
    results = [(p.pid, *p.communicate(timeout=300), p.returncode) for p in procs]
    codes = sorted(r[3] for r in results)
    assert codes == [0, 2], [r[2][-500:] for r in results]
    winner = next(r for r in results if r[3] == 0)
    loser = next(r for r in results if r[3] == 2)
    line = _one_line_error(loser[2])
    # refused by the lock (naming the winner) or, had it started after the winner ended, by the folder's run
    assert f"pid {winner[0]} " in line or "holds another run" in line, line
    method = "pt-fxlms" if winner is results[0] else "inverse-frf"
    assert json.loads((out / "run.json").read_text())["spec"]["law"]["name"] == method
    assert json.loads((out / "summary.json").read_text())["law"] == method
    assert len(pd.read_csv(out / "log.csv")) == 4
    assert not (out / LOCK_NAME).exists()                    # released
    assert main(["report", str(out)]) == 0                   # every file is the one run's


@pytest.mark.slow
def test_a_held_folder_is_refused_naming_the_holder_and_a_dead_holder_is_taken_over(files, tmp_path, capsys):
    out = tmp_path / "held"
    out.mkdir()
    holder = _holder(out)
    try:
        for args in (_run_args(files, out), ["report", str(out)]):
            assert main(args) == 2
            line = _one_line_error(capsys.readouterr().err)
            assert f"{out} is in use by pid {holder.pid} (started " in line and "holder" in line, line
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]           # nothing written
    finally:
        holder.kill()                                                          # SIGKILL: the lock file stays
        holder.wait(timeout=60)
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == holder.pid
    assert main(_run_args(files, out, max_iter=1)) == 0
    err = capsys.readouterr().err
    assert err.count(f"taking over the lock left by pid {holder.pid} ") == 1, err
    assert main(["report", str(out)]) == 0
    assert "taking over" not in capsys.readouterr().err                   # said once


@pytest.mark.parametrize("extra, message", [
    (["--limit-amplitude", "Q=100"], "--limit-amplitude Q=100: Q is not one of the inputs ['F']"),
    (["--limit-rate", "Q=100"], "--limit-rate Q=100: Q is not one of the inputs ['F']"),
    (["--threshold-db", "10"], "--threshold-db 10: the threshold must be below 0 dB"),
    (["--threshold-db", "0"], "--threshold-db 0: the threshold must be below 0 dB"),
])
def test_a_refused_flag_leaves_no_folder(files, tmp_path, capsys, extra, message):
    out = tmp_path / "new" / "run"
    assert main(_run_args(files, out) + extra) == 2
    assert message in _one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "new").exists()


def test_a_run_refused_inside_the_folder_removes_what_it_made_and_the_rerun_works(files, tmp_path, capsys):
    # the limit names an input the FMU has, but the run is refused later: by a target with no dynamics
    const = write_timeseries_csv(tmp_path / "const.csv", np.arange(2000) * H, np.full(2000, -0.04), ["y"])
    out = tmp_path / "run"
    args = _run_args(files, out, max_iter=1)
    bad = args[:args.index("--target") + 1] + [str(const)] + args[args.index("--target") + 2:]
    assert main(bad + ["--limit-amplitude", "F=5000"]) == 2
    assert "no dynamic content" in _one_line_error(capsys.readouterr().err)
    assert not out.exists()
    out.mkdir()                                      # a folder the user made stays, emptied of the run's files
    assert main(bad) == 2
    assert list(out.iterdir()) == []
    assert main(args + ["--limit-amplitude", "F=5000"]) == 0


def test_a_run_that_fails_after_claiming_a_new_folder_leaves_none(files, tmp_path, monkeypatch, capsys):
    import dfid_fmi.runner as runner
    from dfid_fmi.errors import ExcitationError

    def fails(*args, **kwargs):
        assert (tmp_path / "run" / "run.json").is_file()          # the folder was claimed
        raise ExcitationError("the identification excitation made the rig fail")

    monkeypatch.setattr(runner, "_model_for", fails)
    args = [a for a in _run_args(files, tmp_path / "run") if a != "--model"]
    args.pop(args.index(str(files[1])))
    assert main(args) == 2
    assert "made the rig fail" in _one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "run").exists()


def test_identify_and_paper_check_their_output_before_any_work(tmp_path, capsys):
    target = tmp_path / "FILE"
    target.write_text("x")
    for args, message in ((["identify", "--fmu", "suspension", "--rms", "2500", "--out", "/proc/dfid/x.npz"],
                           "--out /proc/dfid/x.npz: cannot write there"),
                          (["paper", "--quick", "--out", str(target)], f"--out {target}: is a file")):
        assert main(args) == 2
        out, err = capsys.readouterr()
        assert message in _one_line_error(err)
        assert err.count("\n") == 1 and out == ""          # the error alone: no progress, nothing was played
    assert target.read_text() == "x"


@pytest.mark.slow
def test_state_json_holds_the_digest_of_every_test_file_and_resume_and_report_check_them(files, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(_run_args(files, out)) == 0
    tests = json.loads((out / "state.json").read_text())["tests"]
    on_disk = sorted(p.name for p in (out / "tests").iterdir())
    assert sorted(tests) == on_disk and len(on_disk) == 8
    for name, sha in tests.items():
        assert hashlib.sha256((out / "tests" / name).read_bytes()).hexdigest() == sha
    path = out / "tests" / "response_0002.npy"
    original = path.read_bytes()
    edited = np.load(path)
    edited[100, 0] += 1e-9                                   # a hand edit, invisible in any plot
    np.save(path, edited)
    capsys.readouterr()
    assert main(["run", "--resume", str(out)]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert f"{path} was changed after the run recorded it" in line, line
    assert main(["report", str(out)]) == 2
    assert f"{path} was changed after the run recorded it" in _one_line_error(capsys.readouterr().err)
    path.write_bytes(original)
    assert main(["run", "--resume", str(out)]) == 0
    assert main(["report", str(out)]) == 0


@pytest.mark.slow
def test_iterate_next_refuses_a_response_identical_to_an_earlier_one_unless_forced(files, tmp_path, capsys):
    target, model = files
    out = tmp_path / "rig"
    assert main(["iterate", "init", "--target", str(target), "--model", str(model), "--method", "inverse-frf",
                 "--threshold-db", "-300", "--max-iter", "5", "--out", str(out)]) == 0
    frame = pd.read_csv(target)
    measured = tmp_path / "measured.csv"
    frame.assign(y=0.5 * frame["y"]).to_csv(measured, index=False)
    assert main(["iterate", "next", str(out), "--response", str(measured)]) == 0
    capsys.readouterr()
    copy = tmp_path / "copy.csv"
    copy.write_bytes(measured.read_bytes())
    assert main(["iterate", "next", str(out), "--response", str(copy)]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert f"{copy} holds exactly the response recorded for test 0" in line and "--force" in line, line
    state = json.loads((out / "state.json").read_text())
    assert state["completed_tests"] == 1                                      # nothing recorded
    holder = _holder(out)
    try:
        assert main(["iterate", "next", str(out), "--response", str(copy), "--force"]) == 2
        assert f"in use by pid {holder.pid} " in _one_line_error(capsys.readouterr().err)
    finally:
        holder.stdin.close()
        holder.wait(timeout=60)
    assert main(["iterate", "next", str(out), "--response", str(copy), "--force"]) == 0
    assert "recorded anyway (--force)" in capsys.readouterr().err
    assert json.loads((out / "state.json").read_text())["completed_tests"] == 2
