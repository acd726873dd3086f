"""`dfid iterate run --rig-command`: every way the command can fail is one line (exit 2, no traceback),
keeps the tests recorded before it, and the iteration goes on afterwards (`iterate run` again, or
`iterate next` with the waiting drive played by hand). A hanging command ends at its timeout with its
whole process group killed (the command spawns a grandchild; both must be gone).

Most cases call the CLI's ``main`` in this process (the same code as the ``dfid`` console script: a
project error is one line and exit 2, anything else propagates and fails the test); the timeout and one
failing command run as subprocesses of ``python -m dfid_fmi.cli`` on this source tree, where a
traceback would show in stderr."""

import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import dfid_fmi
from dfid_fmi.cli import main
from dfid_fmi.external import iterate_status
from dfid_fmi.identify import LinearModel
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.rig.command import CommandRig, RigCommandError, default_timeout

RIG = Path(__file__).parent / "rigs" / "fault_rig.py"
H = 0.01
ENV = dict(os.environ, PYTHONPATH=str(Path(dfid_fmi.__file__).parents[1]))


def dfid(*args, timeout=120):
    """The dfid command in a subprocess."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "dfid_fmi.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=ENV)
    proc.wall = time.monotonic() - t0
    return proc


def dfid_here(capsys, *args):
    """The dfid command's main() in this process: (exit code, stdout, stderr)."""
    capsys.readouterr()
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def command(mode):
    return " ".join(shlex.quote(a) for a in (sys.executable, str(RIG), mode)) + " {drive} {response}"


def one_line_error(rc, out, err):
    assert rc == 2, err
    assert "Traceback" not in out + err
    errors = [ln for ln in err.splitlines() if ln.startswith("dfid: error: ")]
    assert len(errors) == 1, err
    return errors[0]


@pytest.fixture()
def folder(tmp_path, capsys):
    """An initialized iteration (2 s target at 100 Hz, the fault rig's exact model, no stop before 4 tests
    after the first): drive 0 is waiting."""
    k = 200
    t = np.arange(k) * H
    d = 0.01 * np.sin(2 * np.pi * 1.5 * t) * np.hanning(k)
    target = write_timeseries_csv(tmp_path / "target.csv", t, d[:, None], ["y"])
    model = tmp_path / "model.npz"
    LinearModel(taps=np.array([0.5, 0.3]), step_size=H, inputs=("u",), outputs=("y",)).save(model)
    out = tmp_path / "it"
    rc, _, err = dfid_here(capsys, "iterate", "init", "--target", target, "--model", model, "--method", "inverse-frf",
                           "--max-iter", "4", "--threshold-db", "-400", "--out", out)
    assert rc == 0, err
    return out


def finishes(capsys, out):
    """The iteration goes on with a working command to its end."""
    rc, _, err = dfid_here(capsys, "iterate", "run", out, "--rig-command", command("ok"))
    assert rc == 0, err
    status = iterate_status(out)
    assert status["next_drive"] is None and status["status"].startswith("not converged")
    assert status["completed_tests"] == 5
    return status


@pytest.mark.slow
def test_a_failing_command_is_one_line_in_the_console_script(folder, capsys):
    proc = dfid("iterate", "run", folder, "--rig-command", command("exit-at-0"))
    line = one_line_error(proc.returncode, proc.stdout, proc.stderr)
    assert "exited with status 3 on test 0 after" in line and "hydraulic pressure lost" in line
    assert "'python" in line and "fault_rig.py'" in line                # names the command
    finishes(capsys, folder)


@pytest.mark.parametrize("mode, says", [
    ("exit-at-0", "exited with status 3 on test 0 after"),
    ("noresp", "exited 0 on test 0 but wrote no response file"),
    ("malformed", "wrote a response to test 0 that does not fit"),
])
def test_a_failing_command_is_one_line_and_the_iteration_goes_on(folder, capsys, mode, says):
    line = one_line_error(*dfid_here(capsys, "iterate", "run", folder, "--rig-command", command(mode)))
    assert says in line and "fault_rig.py'" in line
    assert f"dfid iterate run {folder}" in line and f"dfid iterate next {folder}" in line
    if mode == "exit-at-0":
        assert "hydraulic pressure lost" in line         # the command's last words
    if mode == "noresp":
        assert "play_0000_response.csv" in line
    status = iterate_status(folder)
    assert status["completed_tests"] == 0 and status["next_drive"].endswith("drive_0000.csv")
    assert "rig command failed" in status["status"]
    finishes(capsys, folder)


def test_a_failure_after_good_tests_keeps_them_and_iterate_next_goes_on(folder, tmp_path, capsys):
    line = one_line_error(*dfid_here(capsys, "iterate", "run", folder, "--rig-command", command("exit-at-2")))
    assert "on test 2" in line and "the 2 test(s) before it are kept" in line
    status = iterate_status(folder)
    assert status["completed_tests"] == 2 and len(status["log"]) == 2
    assert status["next_drive"].endswith("drive_0002.csv")
    # played by hand, the waiting drive's response goes in with iterate next
    response = tmp_path / "by_hand.csv"
    subprocess.run([sys.executable, str(RIG), "ok", status["next_drive"], str(response)], check=True, env=ENV)
    rc, _, err = dfid_here(capsys, "iterate", "next", folder, "--response", response)
    assert rc == 0, err
    assert iterate_status(folder)["completed_tests"] == 3
    finishes(capsys, folder)


def _gone(pid):
    """The process no longer runs (gone, or a zombie waiting for a parent that is not this test)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _wait_gone(*pids, within=10.0):
    deadline = time.monotonic() + within
    while not all(map(_gone, pids)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return all(map(_gone, pids))


@pytest.mark.slow
def test_a_hanging_command_is_killed_with_its_children_at_the_timeout(folder, tmp_path, capsys):
    pids = tmp_path / "pids.txt"
    proc = dfid("iterate", "run", folder, "--rig-command", command(f"hang:{pids}"), "--timeout", "3")
    line = one_line_error(proc.returncode, proc.stdout, proc.stderr)
    assert "did not finish test 0 within 3 s and was killed" in line and "--timeout" in line
    assert "rig command timeout: 3 s per test (--timeout)" in proc.stderr
    assert proc.wall < 60
    grandchild, child = map(int, pids.read_text().split())
    assert _wait_gone(child, grandchild)
    finishes(capsys, folder)


def test_the_default_timeout_follows_the_drive_and_is_said(folder, capsys):
    assert default_timeout(2.0) == 80.0
    _, _, err = dfid_here(capsys, "iterate", "run", folder, "--rig-command", command("exit-at-0"))
    assert "rig command timeout: 80 s per test (default: 10 x the 2 s drive + 60 s" in err


@pytest.mark.slow
def test_the_default_timeout_kills_a_hanging_command(tmp_path, monkeypatch):
    """The default (no timeout given) applies: lowered here so that the test stays short."""
    import dfid_fmi.rig.command as command_module

    monkeypatch.setattr(command_module, "TIMEOUT_MARGIN_S", 1.0)
    monkeypatch.setattr(command_module, "TIMEOUT_FACTOR", 0.5)
    pids = tmp_path / "pids.txt"
    rig = CommandRig(command(f"hang:{pids}"), ["u"], ["y"], H, tmp_path / "rig")
    assert rig.timeout_for(200) == 2.0
    t0 = time.monotonic()
    with pytest.raises(RigCommandError, match="within 2 s") as info:
        rig.play(np.zeros((200, 1)))
    assert time.monotonic() - t0 < 30 and info.value.status == "timeout" and info.value.test == 0
    grandchild, child = map(int, pids.read_text().split())
    assert _wait_gone(child, grandchild)


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_a_bad_timeout_is_refused(folder, capsys, value):
    line = one_line_error(*dfid_here(capsys, "iterate", "run", folder, "--rig-command", command("ok"),
                                     f"--timeout={value}"))
    assert "--timeout must be a positive number of seconds" in line


def test_a_command_that_cannot_start_is_one_line(folder, tmp_path, capsys):
    line = one_line_error(*dfid_here(capsys, "iterate", "run", folder, "--rig-command",
                                     f"{tmp_path}/no-such-rig {{drive}} {{response}}"))
    assert "could not be started for test 0" in line and "no-such-rig" in line
    finishes(capsys, folder)
