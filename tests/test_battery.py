"""The bad-input battery: every case is the ``dfid`` command, in a process of its own, given a bad input.

Every case must end with exit code 2, exactly one stderr line, that line starting ``dfid: error: ``,
no "Traceback" anywhere in its output, and nothing left behind in its working folder (no half-made
output folder). The cases cover every subcommand: missing files, folders given for files, empty
and malformed files, wrong columns and channels, NaN, bad numbers for the numeric options, unknown
names, bad TOML, non-FMU archives.

How the cases run: as children forked by the server of :mod:`forkserver` (a process that imported
the command once), so every case is a process of its own with the exit code and output it would
have as ``dfid ...``, without paying Python's start-up per case. A few cases also run through
``python -m dfid_fmi.cli`` as plain subprocesses (:func:`test_plain_subprocess`), and
``DFID_BATTERY_PLAIN=1`` runs every case that way (slow).

Every case asserts exit 2, one ``dfid: error:`` line (besides the rig command's timeout line), no
traceback and nothing left behind, except where a case says what it keeps (a failed rig command's
log and drive, so that the run goes on).
"""

from __future__ import annotations

import re
import json
import os
import shutil
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import forkserver
from forkserver import ForkServer

pytestmark = pytest.mark.slow        # every test here plays runs, campaigns or subprocesses for seconds

LOCK = "fixed on branch i30-lock"
HALF = "half-made run folder left: fixed on branch i30-lock (flags and inputs checked before the folder is made)"
RIGCMD = "fixed on branch i30-rigcmd"

# --------------------------------------------------------------------------- fixture files


def _csv(path: Path, header: str, rows) -> None:
    path.write_text(header + "\n" + "".join(",".join(repr(float(v)) if not isinstance(v, str) else v
                                                     for v in row) + "\n" for row in rows))


def _target(n=2000, dt=0.001, t0=0.0, col="y"):
    t = t0 + dt * np.arange(n)
    return t, -0.05 + 0.01 * np.sin(2 * np.pi * 2.0 * t) * np.sin(np.pi * np.arange(n) / n)


def _write_fixtures(f: Path) -> None:
    t, y = _target()
    _csv(f / "t.csv", "time,y", zip(t, y))
    _csv(f / "tz.csv", "time,z", zip(t, y))
    _csv(f / "drive.csv", "time,F", zip(t, 100 * np.sin(t)))
    _csv(f / "drive_short.csv", "time,F", zip(t[:500], 100 * np.sin(t[:500])))
    yn = y.copy()
    yn[700] = np.nan
    _csv(f / "nan.csv", "time,y", zip(t, yn))
    yi = y.copy()
    yi[5] = np.inf
    _csv(f / "inf.csv", "time,y", zip(t, yi))
    dn = 100 * np.sin(t)
    dn[3] = np.nan
    _csv(f / "drive_nan.csv", "time,F", zip(t, dn))
    (f / "empty.csv").write_text("")
    (f / "header.csv").write_text("time,y\n")
    (f / "onerow.csv").write_text("time,y\n0,-0.05\n")
    (f / "timeonly.csv").write_text("time\n0\n0.001\n0.002\n")
    _csv(f / "notime.csv", "t,y", zip(t, y))
    (f / "text.csv").write_text("time,y\n0,-0.05\n0.001,abc\n0.002,-0.05\n")
    tn = t.copy()
    tn[100:] += 0.0004
    _csv(f / "nonuniform.csv", "time,y", zip(tn, y))
    _csv(f / "decreasing.csv", "time,y", zip(t[::-1], y))
    _csv(f / "step2.csv", "time,y", zip(2 * t, y))
    _csv(f / "short.csv", "time,y", zip(t[:10], y[:10]))
    _csv(f / "const.csv", "time,y", zip(t, np.full_like(t, -0.05)))
    _csv(f / "huge.csv", "time,y", zip(t, 1e15 * np.sin(t + 1)))
    (f / "semi.csv").write_text("time;y\n" + "".join(f"{a:.3f};{b:.6f}\n".replace(".", ",")
                                                      for a, b in zip(t[:200], y[:200])))
    (f / "commadec.csv").write_text("time,y\n" + "".join(f"{a:.3f},{b:.6f}\n".replace(".", ",")
                                                          for a, b in zip(t[:200], y[:200])))
    (f / "tab.csv").write_text("time\ty\n" + "".join(f"{a:.3f}\t{b:.6f}\n" for a, b in zip(t[:200], y[:200])))
    (f / "binary.csv").write_bytes(bytes(range(256)) * 8)
    (f / "latin1.csv").write_bytes(b"time,y\n0,\xe9\xe9\n0.001,1\n")
    (f / "adir").mkdir()
    (f / "adir.csv").mkdir()
    # RPC III
    from dfid_fmi.rpc import write_rpc

    write_rpc(f / "t.rsp", t, y[:, None], ["y"])
    (f / "garbage.rsp").write_bytes(b"FORMAT = NOT REALLY\x00" * 50)
    (f / "empty.rsp").write_bytes(b"")
    # FMU look-alikes
    (f / "text.fmu").write_text("this is not an archive\n")
    (f / "empty.fmu").write_bytes(b"")
    with zipfile.ZipFile(f / "nofmu.fmu", "w") as z:
        z.writestr("readme.txt", "a zip without modelDescription.xml")
    with zipfile.ZipFile(f / "badxml.fmu", "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription><unclosed")
    (f / "dir.fmu").mkdir()
    # models
    from dfid_fmi.identify import LinearModel

    taps = np.zeros((50, 1, 1))
    taps[1:, 0, 0] = 1e-5 * np.exp(-np.arange(49) / 10)
    LinearModel(taps=taps, step_size=0.001, inputs=("F",), outputs=("y",), method="ls",
                operating_point=np.array([-0.05])).save(f / "model.npz")
    LinearModel(taps=taps, step_size=0.002, inputs=("F",), outputs=("y",), method="ls",
                operating_point=np.array([-0.05])).save(f / "model_2ms.npz")
    (f / "fake.npz").write_bytes(b"PK\x03\x04 not a zip at all" * 10)
    np.save(f / "pickled.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    shutil.move(f / "pickled.npy", f / "pickled.npz")
    np.savez(f / "nometa.npz", x=np.zeros(3))
    (f / "empty.npz").write_bytes(b"")
    # campaigns
    plants = '[plants.s]\nfmu = "suspension"\noutputs = ["y"]\n'
    targets = '[targets.p]\npreset = "paper-like"\nduration_s = 5.0\n'
    methods = '[methods.m]\nlaw = "pt-fxlms"\n'
    ok = plants + targets + methods
    for name, text in {
        "c_cases_empty.toml": "cases = []\n" + ok,
        "c_syntax.toml": "[campaign\nname = 1\n",
        "c_empty.toml": "",
        "c_noplants.toml": targets + methods,
        "c_unknown_key.toml": "[campaign]\ncolour = 'red'\n" + ok,
        "c_grid_unknown.toml": ok + '[grid]\nplants = ["nope"]\n',
        "c_grid_empty.toml": ok + "[grid]\nplants = []\n",
        "c_law.toml": plants + targets + '[methods.m]\nlaw = "magic"\n',
        "c_law_option.toml": plants + targets + '[methods.m]\nlaw = "pt-fxlms"\nwobble = 3\n',
        "c_target_file.toml": plants + '[targets.p]\nfile = "missing.csv"\n' + methods,
        "c_target_nan.toml": plants + f'[targets.p]\nfile = "{f / "nan.csv"}"\n' + methods,
        "c_fmu.toml": '[plants.s]\nfmu = "missing.fmu"\n' + targets + methods,
        "c_output.toml": '[plants.s]\nfmu = "suspension"\noutputs = ["nope"]\n' + targets + methods,
        "c_threshold.toml": '[campaign]\nthreshold_db = "low"\n' + ok,
        "c_max_iter.toml": "[campaign]\nmax_iter = -3\n" + ok,
        "c_case_unknown.toml": ok + '[[cases]]\nplant = "s"\ntarget = "p"\nmethod = "zz"\n',
        "c_case_missing.toml": ok + '[[cases]]\nplant = "s"\n',
        "c_preset.toml": plants + '[targets.p]\npreset = "nope"\n' + methods,
        "c_start.toml": '[plants.s]\nfmu = "suspension"\nstart = {nope = 1.0}\n' + targets + methods,
        "c_step.toml": '[plants.s]\nfmu = "suspension"\nstep_size = -1.0\n' + targets + methods,
    }.items():
        (f / name).write_text(text)
    (f / "c_binary.toml").write_bytes(b"\xff\xfe\x00\x01garbage")
    (f / "c_dir.toml").mkdir()
    (f / "ok.toml").write_text(ok)
    # an initialized external iteration (copied into a case's folder when used)
    from dfid_fmi.external import iterate_init

    iterate_init(f / "t.csv", f / "model.npz", f / "iter", law="pt-fxlms")
    _csv(f / "resp_nan.csv", "time,y", zip(t, yn))
    _csv(f / "resp_short.csv", "time,y", zip(t[:100], y[:100]))
    _csv(f / "resp_z.csv", "time,z", zip(t, y))
    _csv(f / "resp_step2.csv", "time,y", zip(2 * t, y))
    _csv(f / "resp_half.csv", "time,y", zip(t, -0.05 + 0.5 * (y + 0.05)))
    # a folder that is no run
    (f / "notarun").mkdir()
    (f / "notarun" / "summary.json").write_text("{ not json")
    (f / "afile.txt").write_text("hello\n")


# --------------------------------------------------------------------------- the cases

F = "{F}"   # the fixture folder in argv
RUN = ["run", "--fmu", "suspension", "--target", f"{F}/t.csv", "--out", "out"]
IDENT = ["identify", "--fmu", "suspension", "--rms", "2500", "--duration", "2", "--taps", "50", "--out", "m.npz"]
INIT = ["iterate", "init", "--target", f"{F}/t.csv", "--model", f"{F}/model.npz", "--out", "it"]
COPY_ITER = "copy-iter"   # the case's folder gets a copy of the initialized iteration as ./it
_PY = f"{sys.executable} -c"
PLAY_OK = _PY + " 'import shutil, sys; shutil.copy(sys.argv[1], sys.argv[2])' {drive} {response}"
PLAY_FAILS = _PY + " 'import sys; sys.exit(3)' {drive} {response}"
PLAY_NOTHING = _PY + " 'pass' {drive} {response}"
PLAY_HANGS = _PY + " 'import time; time.sleep(30)' {drive} {response}"


def _one_test_played(d: Path) -> None:
    """./it: the initialized iteration with its first test recorded (a response at half the target's motion)."""
    from dfid_fmi.external import iterate_next

    fixtures = d.parent.parent / "F"
    shutil.copytree(fixtures / "iter", d / "it")
    iterate_next(d / "it", fixtures / "resp_half.csv")


def _with(base, flag, *values):
    out = list(base)
    if flag in out:
        i = out.index(flag)
        out[i + 1:i + 2] = list(values)
    else:
        out += [flag, *values]
    return out


#: lines that inform, not err: the rig command's timeout, and a slow step's progress (said after 5 s, which a loaded
#: machine reaches while the FMU opens and its repeatability probe plays)
INFO_LINE = re.compile(r"rig command timeout: \S+ s per test \(|.* \.\.\. \(\d+ s\)$|.*: done in \d+ s$")


def _case(name, argv, *, setup=None, xfail=None, keeps=None):
    """``keeps``: a folder prefix where the command is meant to leave files (a failed rig command's log and drive,
    so the run can go on); ``xfail`` is the branch that fixed the case, kept as a note."""
    return pytest.param({"argv": list(argv), "setup": setup, "keeps": keeps}, id=name)


CASES = [
    # ---- global / argparse
    _case("no-command", []),
    _case("unknown-command", ["frobnicate"]),
    _case("fmu-no-subcommand", ["fmu"]),
    _case("iterate-no-subcommand", ["iterate"]),
    # ---- run: required options
    _case("run-no-fmu", ["run", "--target", f"{F}/t.csv", "--out", "out"]),
    _case("run-no-target", ["run", "--fmu", "suspension", "--out", "out"]),
    _case("run-no-out", ["run", "--fmu", "suspension", "--target", f"{F}/t.csv"]),
    # ---- run: the target file
    *[_case(f"run-target-{n}", _with(RUN, "--target", f"{F}/{n}.csv"))
      for n in ("missing", "empty", "header", "onerow", "timeonly", "notime", "text", "nan", "inf", "nonuniform",
                "decreasing", "semi", "commadec", "tab", "binary", "latin1", "tz", "adir")],
    # refused with the right line, but after the run folder was made
    *[_case(f"run-target-{n}", _with(RUN, "--target", f"{F}/{n}.csv"), xfail=HALF)
      for n in ("step2", "short", "const", "huge")],
    _case("run-target-dir", _with(RUN, "--target", f"{F}/adir")),
    _case("run-target-rsp-garbage", _with(RUN, "--target", f"{F}/garbage.rsp")),
    _case("run-target-rsp-empty", _with(RUN, "--target", f"{F}/empty.rsp")),
    # ---- run: the FMU
    *[_case(f"run-fmu-{n}", _with(RUN, "--fmu", f"{F}/{n}.fmu"))
      for n in ("missing", "text", "empty", "nofmu", "badxml", "dir")],
    _case("run-fmu-unknown-name", _with(RUN, "--fmu", "unicycle")),
    _case("run-output-unknown", RUN + ["--output", "nope"]),
    _case("run-input-unknown", RUN + ["--input", "Q"]),
    _case("run-start-unknown", RUN + ["--start", "nope=1"]),
    _case("run-start-nan-text", RUN + ["--start", "m=heavy"]),
    _case("run-start-no-equals", RUN + ["--start", "m"]),
    # ---- run: numbers
    *[_case(f"run-{flag[2:]}-{label}", RUN + [flag, value]) for flag, label, value in (
        ("--step-size", "zero", "0"), ("--step-size", "negative", "-0.001"), ("--step-size", "text", "fast"),
        ("--step-size", "nan", "nan"),
        ("--max-iter", "negative", "-1"), ("--max-iter", "text", "many"), ("--max-iter", "float", "2.5"),
        ("--threshold-db", "text", "low"), ("--threshold-db", "nan", "nan"),
        ("--patience", "zero", "0"), ("--patience", "negative", "-2"),
        ("--damage-exponent", "zero", "0"), ("--damage-exponent", "negative", "-3"),
        ("--damage-band", "reversed", "2:1"), ("--damage-band", "text", "wide"),
        ("--slice", "text", "early"), ("--slice", "reversed", "1.5:0.5"), ("--slice", "negative", "-1:0.5"),
        ("--ramp", "text", "gentle"), ("--ramp", "zero-step", "-12:0"),
        ("--noise-db", "text", "loud"), ("--noise-db", "nan", "nan"),
        ("--noise-seed", "text", "x"), ("--srs", "zero", "0"), ("--srs", "above-one", "2"),
        ("--srs", "negative", "-0.1"),
        ("--step", "zero", "0"), ("--step", "negative", "-1"), ("--step", "text", "big"),
        ("--identify-seconds", "zero", "0"), ("--identify-seconds", "negative", "-5"),
        ("--accept", "unknown-measure", "beauty<=5"), ("--accept", "garbled", "rms_pct<<5"),
        ("--abort-response", "text", "y=high"), ("--abort-response", "unknown-output", "z=0.1"),
        ("--limit-amplitude", "text", "F=strong"), ("--limit-amplitude", "negative", "F=-5"),
        ("--limit-rate", "zero", "F=0"), ("--limit-rms", "no-equals", "F"),
        ("--target-shift", "text", "late"), ("--target-shift", "float", "1.5"),
        ("--target-shift", "unknown-output", "z=1"),
        ("--method", "unknown", "magic"), ("--identify-method", "unknown", "oracle"),
        ("--identify-method", "linearize", "linearize"), ("--identify-excitation", "unknown", "pink"),
        ("--drive-format", "unknown", "wav"), ("--threshold-on", "unknown", "nee_max"),
        ("--stop-rule", "unknown", "some"))],
    _case("run-threshold-positive", RUN + ["--threshold-db", "10", "--model", f"{F}/model.npz", "--max-iter", "1"],
          xfail=LOCK),
    _case("run-limit-amplitude-unknown-input", RUN + ["--limit-amplitude", "Q=100"], xfail=LOCK),
    _case("run-limit-rate-unknown-input", RUN + ["--limit-rate", "Q=100"], xfail=LOCK),
    # ---- run: files given to options
    *[_case(f"run-model-{n}", RUN + ["--model", f"{F}/{p}"]) for n, p in (
        ("missing", "missing.npz"), ("dir", "adir"))],
    *[_case(f"run-model-{n}", RUN + ["--model", f"{F}/{p}"], xfail=HALF) for n, p in (
        ("csv", "t.csv"), ("fake", "fake.npz"), ("pickled", "pickled.npz"), ("nometa", "nometa.npz"),
        ("empty", "empty.npz"), ("step", "model_2ms.npz"))],
    *[_case(f"run-drive0-{n}", RUN + ["--drive0", f"{F}/{p}"]) for n, p in (
        ("missing", "missing.csv"), ("dir", "adir"))],
    *[_case(f"run-drive0-{n}", RUN + ["--drive0", f"{F}/{p}"], xfail=HALF) for n, p in (
        ("short", "drive_short.csv"), ("nan", "drive_nan.csv"), ("wrong-channel", "t.csv"))],
    # ---- run: the folder
    _case("run-resume-missing", ["run", "--resume", "nothere"]),
    _case("run-resume-empty", ["run", "--resume", "empty"], setup=lambda d: (d / "empty").mkdir()),
    _case("run-resume-other-out", ["run", "--resume", "empty", "--out", "other"],
          setup=lambda d: (d / "empty").mkdir()),
    _case("run-resume-with-option", ["run", "--resume", "empty", "--max-iter", "3"],
          setup=lambda d: (d / "empty").mkdir()),
    _case("run-out-is-file", _with(RUN, "--out", "afile"), setup=lambda d: (d / "afile").write_text("x")),
    # ---- identify
    _case("identify-no-rms", [a for a in IDENT if a not in ("--rms", "2500")]),
    _case("identify-no-out", IDENT[:-2]),
    _case("identify-no-fmu", IDENT[:1] + IDENT[3:]),
    *[_case(f"identify-{flag[2:]}-{label}", _with(IDENT, flag, value)) for flag, label, value in (
        ("--rms", "text", "loud"), ("--rms", "zero", "0"), ("--rms", "negative", "-1"), ("--rms", "nan", "nan"),
        ("--band", "text", "low"), ("--band", "reversed", "40:5"), ("--band", "above-nyquist", "0:900"),
        ("--duration", "zero", "0"), ("--duration", "negative", "-1"), ("--taps", "zero", "0"),
        ("--taps", "text", "many"), ("--epochs", "zero", "0"), ("--mu", "zero", "0"), ("--mu", "negative", "-1"),
        ("--nperseg", "zero", "0"), ("--seed", "text", "lucky"), ("--method", "unknown", "guess"),
        ("--step-size", "zero", "0"), ("--fmu", "missing", f"{F}/missing.fmu"), ("--fmu", "text", f"{F}/text.fmu"),
        ("--output", "unknown", "nope"), ("--input", "unknown", "Q"), ("--start", "unknown", "nope=1"),
        ("--drive", "missing", f"{F}/missing.csv"), ("--drive", "nan", f"{F}/drive_nan.csv"),
        ("--drive", "wrong-channel", f"{F}/t.csv"))],
    _case("identify-out-unwritable", _with(IDENT, "--out", "/proc/x.npz"), xfail=LOCK),
    # ---- iterate init
    _case("init-no-model", INIT[:4] + INIT[6:]),
    *[_case(f"init-{flag[2:]}-{label}", _with(INIT, flag, value)) for flag, label, value in (
        ("--target", "missing", f"{F}/missing.csv"), ("--target", "nan", f"{F}/nan.csv"),
        ("--target", "wrong-channel", f"{F}/tz.csv"), ("--target", "step", f"{F}/step2.csv"),
        ("--target", "semi", f"{F}/semi.csv"), ("--target", "dir", f"{F}/adir"),
        ("--target", "const", f"{F}/const.csv"), ("--target", "rsp-garbage", f"{F}/garbage.rsp"),
        ("--model", "missing", f"{F}/missing.npz"), ("--model", "csv", f"{F}/t.csv"),
        ("--model", "fake", f"{F}/fake.npz"), ("--model", "step", f"{F}/model_2ms.npz"),
        ("--threshold-db", "text", "low"), ("--max-iter", "negative", "-1"), ("--method", "unknown", "magic"),
        ("--drive-format", "unknown", "wav"), ("--abort-response", "unknown-output", "z=1"),
        ("--abort-response", "text", "y=high"), ("--drive0", "missing", f"{F}/missing.csv"),
        ("--drive0", "short", f"{F}/drive_short.csv"), ("--step", "negative", "-1"))],
    _case("init-out-is-file", _with(INIT, "--out", "afile"), setup=lambda d: (d / "afile").write_text("x")),
    # ---- iterate next / status / run
    _case("next-folder-missing", ["iterate", "next", "nothere", "--response", f"{F}/t.csv"]),
    _case("next-folder-empty", ["iterate", "next", "empty", "--response", f"{F}/t.csv"],
          setup=lambda d: (d / "empty").mkdir()),
    _case("next-no-response", ["iterate", "next", "it"], setup=COPY_ITER),
    *[_case(f"next-response-{n}", ["iterate", "next", "it", "--response", f"{F}/{p}"], setup=COPY_ITER)
      for n, p in (("missing", "missing.csv"), ("nan", "resp_nan.csv"), ("short", "resp_short.csv"),
                   ("wrong-channel", "resp_z.csv"), ("step", "resp_step2.csv"), ("empty", "empty.csv"),
                   ("dir", "adir"), ("semi", "semi.csv"), ("binary", "binary.csv"),
                   ("rsp-garbage", "garbage.rsp"))],
    _case("next-response-identical", ["iterate", "next", "it", "--response", f"{F}/resp_half.csv"],
          setup=_one_test_played,
          xfail=LOCK),
    _case("status-missing", ["iterate", "status", "nothere"]),
    _case("status-empty", ["iterate", "status", "empty"], setup=lambda d: (d / "empty").mkdir()),
    _case("iterate-run-missing", ["iterate", "run", "nothere", "--rig-command", "true"]),
    _case("iterate-run-timeout-text", ["iterate", "run", "it", "--rig-command", "true", "--timeout", "soon"],
          setup=COPY_ITER),
    _case("iterate-run-no-placeholders", ["iterate", "run", "it", "--rig-command", "true"], setup=COPY_ITER),
    _case("iterate-run-timeout-negative", ["iterate", "run", "it", "--rig-command", PLAY_OK, "--timeout", "-1"],
          setup=COPY_ITER, xfail=RIGCMD),
    _case("iterate-run-command-fails", ["iterate", "run", "it", "--rig-command", PLAY_FAILS], setup=COPY_ITER,
          xfail=RIGCMD, keeps="it/rig/"),
    _case("iterate-run-no-response", ["iterate", "run", "it", "--rig-command", PLAY_NOTHING], setup=COPY_ITER,
          xfail=RIGCMD, keeps="it/rig/"),
    _case("iterate-run-timeout-hit", ["iterate", "run", "it", "--rig-command", PLAY_HANGS, "--timeout", "1"],
          setup=COPY_ITER, xfail=RIGCMD, keeps="it/rig/"),
    _case("iterate-run-command-missing", ["iterate", "run", "it", "--rig-command", "no-such-program {drive} {response}"],
          setup=COPY_ITER, xfail=RIGCMD, keeps="it/rig/"),
    # ---- convert
    *[_case(f"convert-{n}", ["convert", *a]) for n, a in (
        ("missing", (f"{F}/missing.csv", "o.csv")), ("dir", (f"{F}/adir", "o.csv")),
        ("empty", (f"{F}/empty.csv", "o.rsp")), ("nan", (f"{F}/nan.csv", "o.rsp")),
        ("semi", (f"{F}/semi.csv", "o.rsp")), ("commadec", (f"{F}/commadec.csv", "o.rsp")),
        ("binary", (f"{F}/binary.csv", "o.csv")), ("rsp-garbage", (f"{F}/garbage.rsp", "o.csv")),
        ("rsp-empty", (f"{F}/empty.rsp", "o.csv")), ("unknown-suffix", (f"{F}/t.csv", "out.xyz")),
        ("no-suffix", (f"{F}/t.csv", "out")), ("no-output", (f"{F}/t.csv",)))],
    # ---- target
    *[_case(f"target-{flag[2:]}-{label}", ["target", "--out", "t.csv", flag, value]) for flag, label, value in (
        ("--duration", "zero", "0"), ("--duration", "negative", "-1"), ("--duration", "text", "long"),
        ("--duration", "tiny", "0.001"), ("--step", "zero", "0"), ("--step", "negative", "-0.001"),
        ("--step", "text", "fine"), ("--preset", "unknown", "bumpy"), ("--seed", "text", "x"),
        ("--duration", "nan", "nan"))],
    _case("target-no-out", ["target"]),
    # ---- fmu info / validate / build
    *[_case(f"fmu-{cmd}-{n}", ["fmu", cmd, f"{F}/{n}.fmu"])
      for cmd in ("info", "validate") for n in ("missing", "text", "empty", "nofmu", "badxml", "dir")],
    _case("fmu-build-unknown", ["fmu", "build", "unicycle", "--out", "fmus"]),
    _case("fmu-build-version", ["fmu", "build", "suspension", "--fmi-version", "4", "--out", "fmus"]),
    # ---- campaign
    *[_case(f"campaign-{n[2:]}", ["campaign", f"{F}/{n}.toml", "--out", "camp"]) for n in (
        "c_cases_empty", "c_syntax", "c_empty", "c_noplants", "c_unknown_key", "c_grid_unknown", "c_grid_empty",
        "c_law", "c_law_option", "c_target_file", "c_target_nan", "c_fmu", "c_output", "c_threshold",
        "c_max_iter", "c_case_unknown", "c_case_missing", "c_preset", "c_start", "c_step", "c_binary", "c_dir",
        "c_missing")],
    _case("campaign-workers-zero", ["campaign", f"{F}/ok.toml", "--out", "camp", "--workers", "0"]),
    _case("campaign-workers-text", ["campaign", f"{F}/ok.toml", "--out", "camp", "--workers", "many"]),
    # ---- report
    _case("report-missing", ["report", "nothere"]),
    _case("report-empty", ["report", "empty"], setup=lambda d: (d / "empty").mkdir()),
    _case("report-file", ["report", f"{F}/afile.txt"]),
    _case("report-notarun", ["report", "notarun"], setup=lambda d: shutil.copytree(d.parent.parent / "F" / "notarun",
                                                                                  d / "notarun")),
    # ---- paper
    _case("paper-out-file", ["paper", "--quick", "--out", "afile"], setup=lambda d: (d / "afile").write_text("x"),
          xfail=LOCK),
]


# --------------------------------------------------------------------------- the runner

def _prepare(case, root: Path, fixtures: Path, name: str) -> dict:
    cwd = root / name
    cwd.mkdir()
    setup = case["setup"]
    if setup == COPY_ITER:
        shutil.copytree(fixtures / "iter", cwd / "it")
    elif setup is not None:
        setup(cwd)
    argv = [a.replace(F, str(fixtures)) for a in case["argv"]]
    before = sorted(str(p.relative_to(cwd)) for p in cwd.rglob("*"))
    return {"id": name, "argv": argv, "cwd": str(cwd), "stdout": str(root / f"{name}.out"),
            "stderr": str(root / f"{name}.err"), "before": before}


def _listing(path: Path) -> list:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def _forked(jobs, parallel: int, timeout_s: float) -> dict:
    """Every job as a forked ``dfid`` process (:mod:`forkserver`), ``parallel`` at a time; one over ``timeout_s``
    is killed and recorded as ``"timeout"``."""
    import time
    from concurrent.futures import FIRST_COMPLETED, wait

    results, running, queue = {}, {}, list(jobs)
    with ForkServer() as server:
        while queue or running:
            while queue and len(running) < parallel:
                job = queue.pop(0)
                pid = server.start(job["argv"], job["cwd"], job["stdout"], job["stderr"])
                running[server.ended(pid)] = (job, pid, time.monotonic())
            finished, _ = wait(list(running), timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in finished:
                job, _, t0 = running.pop(fut)
                results.setdefault(job["id"], {"rc": fut.result(), "wall": time.monotonic() - t0})
            for job, pid, t0 in running.values():
                if job["id"] not in results and time.monotonic() - t0 > timeout_s:
                    os.kill(pid, signal.SIGKILL)
                    results[job["id"]] = {"rc": "timeout", "wall": time.monotonic() - t0}
    return results


@pytest.fixture(scope="module")
def battery(tmp_path_factory):
    """Every case run once (forked by the fork server, or as plain subprocesses): ``{id: result}``."""
    import time

    root = tmp_path_factory.mktemp("battery")
    fixtures = root / "F"
    fixtures.mkdir()
    _write_fixtures(fixtures)
    fixture_listing = _listing(fixtures)
    runs = root / "runs"
    runs.mkdir()
    jobs = [_prepare(p.values[0], runs, fixtures, p.id) for p in CASES]
    t0 = time.perf_counter()
    if os.environ.get("DFID_BATTERY_PLAIN"):
        results = {}
        for job in jobs:
            with open(job["stdout"], "w") as out, open(job["stderr"], "w") as err:
                try:
                    p = subprocess.run([sys.executable, "-m", "dfid_fmi.cli", *job["argv"]], cwd=job["cwd"],
                                       stdout=out, stderr=err, stdin=subprocess.DEVNULL, env=forkserver.env(), timeout=120)
                    results[job["id"]] = {"rc": p.returncode}
                except subprocess.TimeoutExpired:
                    results[job["id"]] = {"rc": "timeout"}
    else:
        results = _forked(jobs, parallel=3, timeout_s=90.0)
    wall = time.perf_counter() - t0
    for job in jobs:
        r = results[job["id"]]
        r["stdout"] = Path(job["stdout"]).read_text(errors="replace")
        r["stderr"] = Path(job["stderr"]).read_text(errors="replace")
        r["left"] = sorted(set(_listing(Path(job["cwd"]))) - set(job["before"]))
        r["argv"], r["cwd"] = job["argv"], job["cwd"]
    if os.environ.get("DFID_BATTERY_DUMP"):   # every case's result, for a look at the messages
        Path(os.environ["DFID_BATTERY_DUMP"]).write_text(json.dumps(results, indent=1))
    results["__meta__"] = {"wall": wall, "fixtures_changed": _listing(fixtures) != fixture_listing}
    return results


@pytest.mark.parametrize("case", CASES)
def test_bad_input(battery, case, request):
    name = request.node.callspec.id
    r = battery[name]
    shown = f"dfid {' '.join(r['argv'])}\n--- exit {r['rc']}\n--- stderr:\n{r['stderr']}--- stdout:\n{r['stdout']}"
    assert "Traceback" not in r["stdout"] + r["stderr"], shown
    assert r["rc"] == 2, shown
    # the one informative line a command may print before failing: the rig command's timeout it uses
    lines = [ln for ln in r["stderr"].splitlines() if ln.strip() and not INFO_LINE.match(ln)]
    assert len(lines) == 1 and lines[0].startswith("dfid: error: "), shown
    keeps = case["keeps"]
    left = [p for p in r["left"] if not (keeps and (p + "/").startswith(keeps))]
    assert not left, f"left behind: {left}\n{shown}"
    if keeps:                                                  # what it keeps is there: the command's log
        assert any(p.endswith("_log.txt") for p in r["left"]), shown


def test_fixtures_untouched(battery):
    """No case wrote into the shared fixture folder."""
    assert not battery["__meta__"]["fixtures_changed"]


#: cases also run as plain ``python -m dfid_fmi.cli`` subprocesses: the forked runner gives the same result
_PLAIN = ["run-target-nan", "convert-unknown-suffix", "campaign-cases_empty", "identify-rms-zero", "run-model-missing",
          "fmu-info-nofmu"]


@pytest.mark.parametrize("name", _PLAIN)
def test_plain_subprocess(battery, tmp_path, name):
    r = battery[name]
    p = subprocess.run([sys.executable, "-m", "dfid_fmi.cli", *r["argv"]], cwd=tmp_path, capture_output=True,
                       text=True, env=forkserver.env(), timeout=120)
    assert "Traceback" not in p.stdout + p.stderr, p.stderr
    assert p.returncode == r["rc"] == 2
    assert p.stderr.replace(str(tmp_path), "CWD") == r["stderr"].replace(r["cwd"], "CWD")
    assert not list(tmp_path.iterdir())
