"""A stand-in rig controller that fails on purpose, for tests/test_rig_command_faults.py.

    python fault_rig.py MODE DRIVE.csv RESPONSE.csv

The plant is ``y[k] = 0.5 u[k] + 0.3 u[k-1]`` (the model the tests iterate with); plain Python, to start fast. The test number
comes from the drive file's name (``play_NNNN_drive.csv``). MODE:

ok                  play every test
exit-at-N           exit 3 (with a message on stderr) from test N on
noresp              exit 0 without writing a response
malformed           write a response that is not a CSV time history
hang:PIDFILE        start a grandchild, write both pids to PIDFILE, and sleep (both) for ever
"""

import os
import re
import subprocess
import sys
import time
from pathlib import Path


def main(mode, drive_csv, response_csv):
    test = int(re.search(r"(\d+)", Path(drive_csv).name).group(1))
    if mode.startswith("exit-at-") and test >= int(mode.split("-")[-1]):
        print("controller: starting test", test)
        print("controller: hydraulic pressure lost", file=sys.stderr)
        return 3
    if mode == "noresp":
        return 0
    if mode == "malformed":
        Path(response_csv).write_text("this is; not a\nresponse file\n")
        return 0
    if mode.startswith("hang:"):
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1000)"])
        Path(mode[5:]).write_text(f"{child.pid} {os.getpid()}")
        time.sleep(1000)
        return 0
    rows = [line.split(",") for line in Path(drive_csv).read_text().splitlines()[1:] if line.strip()]
    t, u = [float(r[0]) for r in rows], [float(r[1]) for r in rows]
    y = [0.5 * u[k] + 0.3 * (u[k - 1] if k else 0.0) for k in range(len(u))]
    Path(response_csv).write_text("time,y\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t, y)))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
