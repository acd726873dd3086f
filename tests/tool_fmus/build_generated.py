"""Rebuild the tool-exported FMUs that this project generates itself (not needed to run the tests).

    python tests/tool_fmus/build_generated.py [--only pythonfmu|pythonfmu3|qfmu]

Needs the exporting tools on the path: ``pip install pythonfmu==0.7.0 pythonfmu3==0.3.4`` and
``qfmu==0.2.9`` (qfmu pins old numpy/scipy: ``pip install --no-deps qfmu==0.2.9 annotated-types
click jinja2`` next to the project's own numpy and scipy works) and a C compiler (qfmu runs gcc).
The sources are ``src/*.py`` beside this file (pythonfmu, pythonfmu3) and the matrices below
(qfmu). The FMUs are written into ``pythonfmu/``, ``pythonfmu3/`` and ``qfmu/`` beside this file;
the committed ones were built this way (see README.md for the versions).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

# qfmu models: (file stem, qfmu sub-command arguments). Forward-Euler at dt = 1 ms inside qfmu.
QFMU = [
    # mass-spring-damper 1 in 1 out: x'' = -w^2 x - 2 z w x' + w^2 u, w = 2 pi 5 Hz, z = 0.2
    ("qfmu_ss_msd", ["ss", "-A", "[[0,1],[-986.96,-12.566]]", "-B", "[[0],[986.96]]",
                     "-C", "[[1,0]]", "-D", "[[0]]"]),
    # two coupled resonators, 2 in 2 out (a MIMO state space with a direct term)
    ("qfmu_ss_2x2", ["ss", "-A", "[[0,1,0,0],[-1600,-8,400,0],[0,0,0,1],[300,0,-2500,-10]]",
                     "-B", "[[0,0],[1600,0],[0,0],[0,2500]]", "-C", "[[1,0,0,0],[0,0,1,0]]",
                     "-D", "[[0.01,0],[0,0.02]]"]),
    # second-order low pass as a transfer function, 6.3 Hz, damping 0.32
    ("qfmu_tf_lowpass", ["tf", "-n", "[1578.9]", "-d", "[1, 25.13, 1578.9]"]),
    # zero-pole-gain: a lead-lag with a zero at -20 and poles at -5, -60 (rad/s)
    ("qfmu_zpk_leadlag", ["zpk", "-z", "[-20]", "-p", "[-5, -60]", "-k", "15"]),
    # PID with a filtered derivative (its integral makes it unbounded: no identification test)
    ("qfmu_pid", ["pid", "-kp", "2", "-ki", "1", "-kd", "0.05", "-T", "0.01"]),
]


def build_pythonfmu(tool: str) -> None:
    suffix = "2" if tool == "pythonfmu" else "3"
    out = HERE / tool
    out.mkdir(exist_ok=True)
    for script in sorted((HERE / "src").glob(f"*{suffix}.py")):
        subprocess.run([sys.executable, "-m", tool, "build", "-f", str(script), "-d", str(out)], check=True)


def build_qfmu() -> None:
    out = HERE / "qfmu"
    out.mkdir(exist_ok=True)
    for stem, args in QFMU:
        with tempfile.TemporaryDirectory() as tmp:
            target = Path(tmp) / f"{stem}.fmu"
            subprocess.run([sys.executable, "-m", "qfmu", *args, "-dt", "0.001", "-o", str(target)], check=True)
            shutil.copyfile(target, out / target.name)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=["pythonfmu", "pythonfmu3", "qfmu"])
    a = ap.parse_args(argv)
    for tool in ("pythonfmu", "pythonfmu3", "qfmu"):
        if a.only in (None, tool):
            build_qfmu() if tool == "qfmu" else build_pythonfmu(tool)


if __name__ == "__main__":
    main()
