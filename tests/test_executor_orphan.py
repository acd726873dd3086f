"""A campaign killed with SIGKILL leaves no orphan: its worker notices the parent is gone and exits
without a word (no BrokenPipeError traceback when it would send its result back)."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import dfid_fmi

PARENT = textwrap.dedent("""
    import sys, time
    from dfid_fmi._executor import IsolatedProcessExecutor

    if __name__ == "__main__":
        marker = sys.argv[1]
        ex = IsolatedProcessExecutor(1)
        fut = ex.submit(exec, "import os, pathlib, time; pathlib.Path(%r).write_text(str(os.getpid())); "
                              "time.sleep(3)" % marker)
        fut.result()
        time.sleep(60)
""")


def _running(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_a_worker_whose_parent_is_killed_exits_quietly(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    marker = tmp_path / "worker.pid"
    env = dict(os.environ, PYTHONPATH=str(Path(dfid_fmi.__file__).parents[1]))
    parent = subprocess.Popen([sys.executable, str(script), str(marker)], stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 60
        while not (marker.is_file() and marker.read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        worker = int(marker.read_text())
        os.kill(parent.pid, signal.SIGKILL)          # while the worker's task still runs
        parent.wait()
        deadline = time.monotonic() + 10             # the task would end 3 s later and send its result
        while _running(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _running(worker)
        time.sleep(0.5)
        err = parent.stderr.read()
        assert "Traceback" not in err and "BrokenPipeError" not in err, err
    finally:
        parent.kill()
