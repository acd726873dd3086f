"""A campaign on a Dask cluster survives a worker killed mid-case, losing only the test it was playing.

The cluster's worker processes load a preload script (``preload=``: every worker the nanny starts,
the one restarted after the kill too) that logs every *real* play of the FMU rig, ``FmuRig._play``,
to one file: the worker's pid, the case folder running (from a wrapper around
``dfid_fmi.runner.execute``, which ``_case_task`` calls) and the SHA-256 of the drive. Tests answered
from the record by :class:`~dfid_fmi.rig.ReplayRig` never reach ``FmuRig._play``, so the log says
which tests of the killed case were played twice. Nothing in the run folder says it: ``state.json``
keeps ``rig_plays`` only for a noisy rig, and that count is restored on resume (it numbers the
noise seeds as if the run had never stopped); the tests/*.npy of replayed tests are not rewritten,
but they would not be either if those tests were played again (``on_test`` skips them).

The worker is SIGKILLed while the victim case plays its third test (played, not yet committed):
Dask (``allowed-failures``, default 3) releases every task the dead worker was processing (the
running case and the one queued behind it: worker saturation) and runs them on a live worker, the
nanny restarts the dead one, and the case resumes from its 2 committed tests, playing only test 2
again.
"""

import concurrent.futures
import hashlib
import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

distributed = pytest.importorskip("distributed")
import dask  # noqa: E402  (distributed depends on it)

from dfid_fmi.campaign import run_campaign  # noqa: E402

pytestmark = pytest.mark.slow        # every test here plays a campaign on a local Dask cluster

#: the victim (case 0, submitted first) plays max_iter + 1 = 31 tests of a 20 s target (tens of ms each),
#: the threshold out of its reach; the other cases are short
CAMPAIGN = """
[campaign]
name = "kill"
threshold_db = -40.0
max_iter = 30

[plants.nonlinear]
fmu = "suspension"
inputs = ["F"]
outputs = ["y"]

[plants.linear]
fmu = "suspension"
inputs = ["F"]
outputs = ["y"]
start = { linear = true }

[targets.long]
preset = "broadband"
duration_s = 20.0
seed = 3

[targets.short]
preset = "paper-like"
duration_s = 4.0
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

[[cases]]
name = "victim"
plant = "nonlinear"
target = "long"
method = "pt"

[[cases]]
plant = "linear"
target = "short"
method = "frf"

[[cases]]
plant = "nonlinear"
target = "short"
method = "pt"

[[cases]]
plant = "linear"
target = "long"
method = "frf"
"""

PRELOAD = '''
"""Worker preload (test_campaign_dask): log every real FMU play: pid, case folder, drive digest."""
import hashlib
import os

import numpy as np

LOG = {log!r}


def dask_setup(worker):
    import dfid_fmi.runner as runner
    from dfid_fmi.rig.fmu import FmuRig

    current = {{"case": "-"}}
    execute = runner.execute

    def traced_execute(s, out_dir, *args, **kwargs):
        current["case"] = os.path.abspath(str(out_dir))
        try:
            return execute(s, out_dir, *args, **kwargs)
        finally:
            current["case"] = "-"

    play = FmuRig._play

    def traced_play(self, drive):
        d = hashlib.sha256(np.ascontiguousarray(drive, dtype=np.float64).tobytes()).hexdigest()
        with open(LOG, "a") as f:          # one short O_APPEND write, before the play: survives SIGKILL
            f.write(f"{{os.getpid()}} {{current['case']}} {{d}}\\n")
        return play(self, drive)

    runner.execute = traced_execute
    FmuRig._play = traced_play
'''

TIMEOUT_S = 120          # a campaign not done by then is hung (it takes ~10 s)


def _digest(path) -> str:
    return hashlib.sha256(np.ascontiguousarray(np.load(path), dtype=np.float64).tobytes()).hexdigest()


def _plays(log: Path, case_dir: Path) -> list[tuple[int, str]]:
    """(pid, drive digest) of every real play of the case, in order."""
    out = []
    for line in log.read_text().splitlines():
        pid, case, dig = line.split(" ")
        if case == str(case_dir.resolve()):
            out.append((int(pid), dig))
    return out


def _completed(case_dir: Path) -> int:
    try:
        return int(json.loads((case_dir / "state.json").read_text()).get("completed_tests", 0))
    except (OSError, ValueError):
        return 0


def _dead(pid: int) -> bool:
    """The process is gone or a zombie (SIGKILLed, not yet reaped by its nanny): it writes nothing more."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (FileNotFoundError, ProcessLookupError):
        return True


def _deterministic(df):
    return df.drop(columns=["wall_s"]).reset_index(drop=True)


def _run(path, out, address) -> concurrent.futures.Future:
    """run_campaign in a daemon thread, so that a hang fails the test (``result(timeout)``) instead of blocking it."""
    fut = concurrent.futures.Future()

    def target():
        try:
            fut.set_result(run_campaign(path, out, scheduler=address, progress=False))
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            fut.set_exception(exc)

    threading.Thread(target=target, name=f"campaign {Path(out).name}", daemon=True).start()
    return fut


def test_worker_killed_mid_case_loses_only_its_running_test(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN)
    log = tmp_path / "plays.log"
    log.touch()
    preload = tmp_path / "dfid_playlog_preload.py"
    preload.write_text(PRELOAD.format(log=str(log)))
    assert dask.config.get("distributed.scheduler.allowed-failures") >= 1   # a task may be retried

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1", preload=[str(preload)]) as cluster, \
            distributed.Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        assert len(pids) == 2 and os.getpid() not in pids

        def numba_threads_in_a_task():          # (a closure: cloudpickle sends it by value)
            import numba

            from dfid_fmi.campaign import _task_threads

            with _task_threads(None):
                return os.environ.get("OMP_NUM_THREADS"), numba.get_num_threads()

        # the nanny's OMP_NUM_THREADS=1 holds for numba's parallel loops inside campaign tasks too
        assert set(client.run(numba_threads_in_a_task).values()) == {("1", 1)}

        # the uninterrupted run (this also warms both workers: imports, numba cache)
        ref = _run(path, tmp_path / "ref", cluster.scheduler_address).result(timeout=TIMEOUT_S)
        assert len(ref) == 4 and (ref.status != "failed").all()
        victim_row = ref.set_index("case").loc["victim"]
        assert victim_row["iterations_played"] == 30                  # 31 tests: room to kill it mid-case

        out = tmp_path / "killed"
        fut = _run(path, out, cluster.scheduler_address)
        deadline = time.monotonic() + TIMEOUT_S
        victim = None
        # wait for >= 2 completed tests of the victim and, preferably, the next one playing (played, not yet
        # committed: the kill then lands inside a test); after 5 s, any instant past 2 tests will do
        aim_until = None
        while time.monotonic() < deadline:
            if fut.done():
                pytest.fail(f"the campaign ended before the kill: {fut.result()}")
            found = list((out / "cases").glob("000_victim_*")) if (out / "cases").is_dir() else []
            done = _completed(found[0]) if found else 0
            if done >= 2:
                aim_until = aim_until or time.monotonic() + 5.0
                if len(_plays(log, found[0])) > done or time.monotonic() > aim_until:
                    victim = found[0]
                    break
            time.sleep(0.002)
        else:
            pytest.fail("the victim case never reached 2 completed tests")
        running = {pid for pid, _ in _plays(log, victim)}
        assert len(running) == 1 and running <= pids, (running, pids)
        killed = running.pop()
        assert not (victim / "summary.json").exists()                # still mid-case
        os.kill(killed, signal.SIGKILL)
        while not _dead(killed):
            time.sleep(0.01)
        n_done = _completed(victim)       # committed before the kill (a dead process writes nothing more)
        assert 2 <= n_done < 31 and not (victim / "summary.json").exists()

        df = fut.result(timeout=TIMEOUT_S)      # the campaign finishes (does not hang) ...

        # ... because the scheduler saw the worker die with the victim's task running, and ran it again
        removed = [msg for _, msg in client.get_events("all")
                   if isinstance(msg, dict) and msg.get("action") == "remove-worker" and not msg.get("expected")]
        assert len(removed) == 1, removed
        keys = removed[0]["processing-tasks"]
        print("processing on the killed worker:", keys)
        assert keys and all(str(k).startswith("_case_task") for k in keys), keys
        client.wait_for_workers(2, timeout=60)             # the nanny restarts the killed worker
        new_pids = set(client.run(os.getpid).values())
        assert killed not in new_pids and len(new_pids) == 2           # the nanny started a new worker

    # every case ends as in the uninterrupted run: results, log (but its wall-clock column), best drive
    pd.testing.assert_frame_equal(_deterministic(df), _deterministic(ref))
    for folder in ref["folder"]:
        a, b = tmp_path / "ref" / folder, out / folder
        pd.testing.assert_frame_equal(pd.read_csv(b / "log.csv").drop(columns=["wall_s"]),
                                      pd.read_csv(a / "log.csv").drop(columns=["wall_s"]))
        for name in ("drive.csv", "response.csv"):
            assert (b / name).read_bytes() == (a / name).read_bytes(), (folder, name)
        sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
        assert {k: v for k, v in sb.items() if k not in ("wall_s", "resume")} == \
            {k: v for k, v in sa.items() if k != "wall_s"}

    # the victim: the tests completed before the kill were replayed from the record, not played again
    n_tests = _completed(victim)
    assert n_tests == 31
    recorded = [_digest(victim / "tests" / f"drive_{i:04d}.npy") for i in range(n_tests)]
    plays = _plays(log, victim)
    before = [d for pid, d in plays if pid == killed]
    after = [d for pid, d in plays if pid != killed]
    resumed_on = {pid for pid, _ in plays if pid != killed}
    assert len(resumed_on) == 1 and resumed_on <= new_pids                     # resumed on one (live) worker
    print(f"killed pid {killed} after {n_done} committed test(s), {len(before)} played; resumed on "
          f"{'the surviving' if resumed_on <= pids else 'the restarted'} worker {resumed_on}")
    assert plays[:len(before)] == [(killed, d) for d in before]               # first the killed worker, then the other
    # the killed worker played tests 0 .. n_done-1, and maybe test n_done (the one it was playing when killed)
    assert before in (recorded[:n_done], recorded[:n_done + 1]), (len(before), n_done)
    # the resumed run played from test n_done on, each once: none of the completed tests again
    assert after == recorded[n_done:]
    # and the run folder says so: the n_done committed tests were replayed from the record
    assert json.loads((victim / "summary.json").read_text())["resume"] == {"recorded_tests": n_done,
                                                                          "replayed_tests": n_done}
    assert len(plays) - n_tests == len(before) - n_done <= 1                   # at most one test played twice
    # the reference run played each of its tests once
    ref_victim = tmp_path / "ref" / victim_row["folder"]
    assert [d for _, d in _plays(log, ref_victim)] == recorded


def test_task_threads_sets_and_restores_numba_threads():
    numba = pytest.importorskip("numba")
    from dfid_fmi.campaign import _task_threads

    before = numba.get_num_threads()
    with _task_threads(1):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    with _task_threads(10_000):                   # never more than numba's pool
        assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS
    assert numba.get_num_threads() == before
