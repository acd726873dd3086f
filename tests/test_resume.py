"""Never lose a test: `dfid run` killed (SIGKILL) or interrupted (SIGINT) at random instants resumes
to exactly the drives and log of a run never interrupted; a campaign too."""

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.targets import preset_target
from forkserver import ForkServer

pytestmark = pytest.mark.usefixtures("fmu2_path")     # the bundled FMU is built

DFID = [sys.executable, "-m", "dfid_fmi.cli"]


@pytest.fixture(scope="module")
def target_csv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("resume_target")
    d = preset_target("paper-like", 5.0, 0.001, seed=3)
    return write_timeseries_csv(folder / "target.csv", np.arange(len(d)) * 0.001, d, ["y"])


#: tests after the first of every run here: a fixed number (no threshold)
MAX_ITER = 12


def _options(target_csv):
    # a fixed number of tests (no threshold), the paper's law: every test changes the drive
    return ["run", "--fmu", "suspension", "--target", str(target_csv), "--method", "pt-fxlms", "--max-iter",
            str(MAX_ITER), "--threshold-db", "-300"]


def _run(args, **kw):
    return subprocess.run(DFID + args, capture_output=True, text=True, timeout=300, **kw)


@pytest.fixture(scope="module")
def server():
    """The runs here are forked ``dfid`` processes (:mod:`forkserver`): a SIGKILL or SIGINT meets the command as it
    meets ``dfid`` started from a shell, without a Python start-up per run."""
    with ForkServer() as s:
        yield s


def _start(server, args, stem: Path) -> int:
    return server.start(args, stem.parent, stem.with_name(stem.name + ".out"), stem.with_name(stem.name + ".err"))


def _output(stem: Path) -> str:
    return stem.with_name(stem.name + ".out").read_text() + stem.with_name(stem.name + ".err").read_text()


def _dfid(server, args, stem: Path, timeout=300) -> tuple[int, str]:
    """``dfid args...`` run to its end: (exit code, stdout + stderr)."""
    return server.wait(_start(server, args, stem), timeout), _output(stem)


def _log(folder):
    return pd.read_csv(folder / "log.csv").drop(columns=["wall_s"])


def _same_run(ref, folder):
    assert (folder / "drive.csv").read_bytes() == (ref / "drive.csv").read_bytes()
    pd.testing.assert_frame_equal(_log(folder), _log(ref))
    for i in range(MAX_ITER + 1):
        name = f"drive_{i:04d}.npy"
        assert np.array_equal(np.load(folder / "tests" / name), np.load(ref / "tests" / name))
    assert json.loads((folder / "summary.json").read_text())["status"] == "not converged"


@pytest.fixture(scope="module")
def reference(tmp_path_factory, target_csv, server):
    ref = tmp_path_factory.mktemp("resume_ref") / "run"
    t0 = time.perf_counter()
    rc, text = _dfid(server, _options(target_csv) + ["--out", str(ref)], ref)
    assert rc == 0, text
    return ref, time.perf_counter() - t0


def _interrupt_and_resume(server, target_csv, folder, sig, delay):
    pid = _start(server, _options(target_csv) + ["--out", str(folder)], folder)
    if sig == signal.SIGINT:
        # Ctrl-C once the run has started (an interrupt during Python's own start-up is not ours to catch)
        deadline = time.time() + 60
        while not server.done(pid) and not (folder / "run.json").is_file() and time.time() < deadline:
            time.sleep(0.01)
    time.sleep(delay)
    if not server.done(pid):
        os.kill(pid, sig)
    try:
        rc = server.wait(pid, timeout=120)
    except TimeoutError:
        # seen once in CI (2026-12-22): a run interrupted before its first test printed its message and did not
        # exit. SIGABRT makes the faulthandler print every thread's stack, so a recurrence says where it hangs.
        os.kill(pid, signal.SIGABRT)
        server.wait(pid, timeout=60)
        pytest.fail(f"the run did not exit within 120 s of {signal.Signals(sig).name} (sent {delay:.2f} s in); "
                    f"its stderr, with every thread's stack:\n{_output(folder)[-6000:]}")
    first = (rc, _output(folder))
    # a run killed before it wrote run.json has played nothing: resume it with its options
    bare = (folder / "run.json").is_file()
    again = _dfid(server, (["run"] if bare else _options(target_csv)) + ["--resume", str(folder)],
                  folder.with_name(folder.name + "-resume"))
    return first, again


@pytest.mark.slow
def test_killed_or_interrupted_runs_resume_to_the_uninterrupted_run(reference, target_csv, tmp_path, server):
    ref, wall = reference
    # stratified random instants: one in each of 8 equal slices of the run's wall time (every stage of the
    # run is hit, with 8 runs instead of the 20 uniform draws that left gaps by chance), likewise 4 Ctrl-C
    rng = np.random.default_rng(20261215)

    def instants(span, n):
        return (np.arange(n) + rng.uniform(0.0, 1.0, n)) * span / n

    plan = [(signal.SIGKILL, d) for d in instants(wall, 8)]
    plan += [(signal.SIGINT, d) for d in instants(0.7 * wall, 4)]          # counted from the run's start
    with ThreadPoolExecutor(2) as pool:
        outcomes = list(pool.map(lambda a: _interrupt_and_resume(server, target_csv, tmp_path / f"k{a[0]}", *a[1]),
                                 enumerate(plan)))
    for i, ((sig, delay), (first, again)) in enumerate(zip(plan, outcomes)):
        where = f"{signal.Signals(sig).name} after {delay:.2f} s"
        assert "Traceback" not in first[1] and "Traceback" not in again[1], (where, first[1], again[1])
        if sig == signal.SIGINT:
            if first[0] == 130:
                assert "interrupted" in first[1], (where, first)
            else:   # the run had finished: exit 0, or the interrupt landed in the interpreter's shutdown
                assert first[0] in (0, -signal.SIGINT) and "iteration(s) played" in first[1], (where, first)
        assert again[0] == 0, (where, again[1])
        _same_run(ref, tmp_path / f"k{i}")


@pytest.mark.slow
def test_interrupt_keeps_the_best_drive_and_says_so(reference, target_csv, tmp_path):
    ref, wall = reference
    folder = tmp_path / "int"
    proc = subprocess.Popen(DFID + _options(target_csv) + ["--out", str(folder)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    state = folder / "state.json"
    deadline = time.time() + 60
    while time.time() < deadline and not (state.is_file() and json.loads(state.read_text()).get("completed_tests", 0) >= 5):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "interrupted after iteration" in err and "best drive" in err and str(folder / "drive.csv") in err
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    n = summary["iterations_played"]
    assert n >= 4
    # the drive on disk is the best of the tests played, and the log holds every one of them
    log = pd.read_csv(folder / "log.csv")
    assert len(log) == n + 1 and summary["best_iteration"] == int(log["nee_dyn_db"].idxmin())
    state = json.loads((folder / "state.json").read_text())
    assert state["completed_tests"] == n + 1 and state["status"] == "interrupted"
    np.testing.assert_array_equal(pd.read_csv(folder / "drive.csv")["F"].to_numpy(),
                                  np.load(folder / "tests" / f"drive_{summary['best_iteration']:04d}.npy")[:, 0])


@pytest.mark.slow
def test_campaign_killed_resumes_its_cases(tmp_path, target_csv):
    toml = tmp_path / "c.toml"
    toml.write_text(f"""
[campaign]
name = "resume"
threshold_db = -300
max_iter = 12

[plants.susp]
fmu = "suspension"
outputs = ["y"]

[targets.t]
file = "{target_csv}"

[identification]
rms = 2500.0
duration_s = 10.0
n_taps = 800

[methods.a]
law = "pt-fxlms"

[methods.b]
law = "inverse-frf"
""")
    ref = tmp_path / "ref"
    t0 = time.perf_counter()
    assert _run(["campaign", str(toml), "--out", str(ref), "--workers", "1"]).returncode == 0
    wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = tmp_path / "killed"
    # one kill in each third of the campaign's wall time: in its start-up, its identification, its cases
    rng = np.random.default_rng(7)
    for delay in (np.arange(3) + rng.uniform(0.0, 1.0, 3)) * wall / 3:
        proc = subprocess.Popen(DFID + ["campaign", str(toml), "--out", str(out), "--workers", "1"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGKILL)                # the campaign and its worker
        proc.wait()
    final = _run(["campaign", str(toml), "--out", str(out), "--workers", "1"])
    assert final.returncode == 0 and "Traceback" not in final.stderr, final.stderr
    assert time.perf_counter() - t0 < 200
    cases = sorted(p.relative_to(ref) for p in ref.glob("cases/*/log.csv"))
    assert len(cases) == 2
    for rel in cases:
        a, b = ref / rel.parent, out / rel.parent
        pd.testing.assert_frame_equal(_log(b), _log(a))
        assert (b / "drive.csv").read_bytes() == (a / "drive.csv").read_bytes()
