"""FmuRig on FMUs that other tools exported (tests/tool_fmus/, origins in its README.md).

Per FMU: (a) two plays of the same drive are bit-identical; (b) the rig matches
``fmpy.simulate_fmu`` on the same input and step to 1e-9 of each output's peak, with the
one-sample convention accounted for; (c) on the linear ones with an input whose response the
default identification can model (damped, not an integrator), ``dfid run`` from the default
identification reaches -40 dB NEE within 3 tests on a target built from a known drive.

The convention: the rig's row k is read after setting input row k at t_k (before doStep);
``fmpy.simulate_fmu`` reads row k after the doStep that ends at t_k, with input row k-1 still
set. So rig row k = g(x_k, u_k) and fmpy row k = g(x_k, u_{k-1}): they agree for every output,
state or feedthrough, on the rows where u_k = u_{k-1}. Test (b) plays a drive whose values are
each held for two steps and compares those rows (every other row), and all rows for FMUs
without inputs.
"""

from __future__ import annotations

import json
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from dfid_fmi import FmuLoadError
from dfid_fmi.rig import FmuRig

HERE = Path(__file__).resolve().parent / "tool_fmus"


@dataclass(frozen=True)
class Case:
    rel: str                    # path under tests/tool_fmus
    step: float | None = None   # None: the FMU's default experiment
    inputs: tuple | None = None  # None: every Real input
    # drive per input: offset + scale * band-limited noise (a range the model is meant for)
    offset: tuple = ()
    scale: tuple = ()
    identify: bool = False      # (c): linear, damped, with an input
    note: str = ""
    fmpy_xfail: str = ""        # a known, explained disagreement with fmpy (strict: it fails once fixed)

    @property
    def id(self):
        return self.rel.replace("/", ":").removesuffix(".fmu")


CASES = [
    # OpenModelica (exports shipped in gemseo-fmu 3.1.1)
    Case("openmodelica/Mass_Damper.fmu", 0.001, scale=(100.0,), note="linear, starts off equilibrium"),
    Case("openmodelica/add.fmu", 0.001, scale=(1.0, 1.0), identify=True, note="linear static y = u1 + u2"),
    Case("openmodelica/ramp.fmu", 0.001, inputs=(), note="no inputs"),
    Case("openmodelica/MassSpringSystem.fmu", 0.001, offset=(1.0,) * 5, scale=(0.2,) * 5,
         note="nonlinear: the inputs are the stiffnesses and masses"),
    Case("openmodelica/MassSpringSubSystem1.fmu", 0.001, inputs=("x2",), offset=(1.0,), scale=(0.2,),
         note="linear in x2, undamped"),
    Case("openmodelica/MassSpringSubSystem2.fmu", 0.001, inputs=("x1",), scale=(0.2,), note="linear in x1, undamped"),
    # PythonFMU3 0.2.2 (export shipped in gemseo-fmu 3.1.1): FMI 3.0, an array output
    Case("pythonfmu3-0.2.2/FMU3Model.fmu", 0.01, inputs=("input",), scale=(1.0,), note="counter, FMI 3.0",
         fmpy_xfail="its initialization sets output = 3 + input: fmpy.simulate_fmu sets input row 0 before "
                    "exitInitializationMode, FmuRig initializes with the start values and sets row 0 after"),
    # pythonfmu 0.7.0 and pythonfmu3 0.3.4 (built from tests/tool_fmus/src)
    Case("pythonfmu/Resonator2.fmu", scale=(100.0,), identify=True, note="linear"),
    Case("pythonfmu/Duffing2.fmu", scale=(100.0,), note="nonlinear"),
    Case("pythonfmu3/Resonator3.fmu", scale=(100.0,), identify=True, note="linear, FMI 3.0"),
    Case("pythonfmu3/Duffing3.fmu", scale=(100.0,), note="nonlinear, FMI 3.0"),
    # qfmu 0.2.9 (C, built by tests/tool_fmus/build_generated.py)
    Case("qfmu/qfmu_ss_msd.fmu", 0.001, scale=(1.0,), identify=True, note="linear"),
    Case("qfmu/qfmu_ss_2x2.fmu", 0.001, scale=(1.0, 1.0), identify=True, note="linear, MIMO, direct term"),
    Case("qfmu/qfmu_tf_lowpass.fmu", 0.001, scale=(1.0,), identify=True, note="linear"),
    Case("qfmu/qfmu_zpk_leadlag.fmu", 0.001, scale=(1.0,), identify=True, note="linear"),
    Case("qfmu/qfmu_pid.fmu", 0.001, scale=(1.0,), note="linear with an integrator"),
]
IDS = [c.id for c in CASES]


def _rig(case: Case, **kw) -> FmuRig:
    if case.step is not None:
        kw["step_size"] = case.step
    if case.inputs is not None:
        kw["inputs"] = list(case.inputs)
    return FmuRig(HERE / case.rel, **kw)


def _drive(case: Case, m: int, k: int, h: float, seed: int = 0, cutoff_hz: float = 10.0) -> np.ndarray:
    """Band-limited noise per input, offset + scale * (unit rms), ``cutoff_hz`` below Nyquist."""
    from scipy import signal

    if m == 0:
        return np.zeros((k, 0))
    rng = np.random.default_rng(seed)
    b, a = signal.butter(2, min(cutoff_hz, 0.2 / h), fs=1.0 / h)
    cols = []
    for j in range(m):
        x = signal.lfilter(b, a, rng.standard_normal(k + 200))[200:]
        x /= np.std(x)
        off = case.offset[j] if case.offset else 0.0
        sc = case.scale[j] if case.scale else 1.0
        cols.append(off + sc * x)
    return np.column_stack(cols)


def test_matrix_covers_enough_fmus_and_tools():
    fmus = sorted(HERE.glob("*/*.fmu"))
    assert len(fmus) >= 15
    assert {p.relative_to(HERE).as_posix() for p in fmus} == {c.rel for c in CASES}
    tools = set()
    for p in fmus:
        with zipfile.ZipFile(p) as z:
            md = z.read("modelDescription.xml").decode("utf-8", "replace")
        tool = re.search(r'generationTool="([^"]*)"', md).group(1)
        tools.add(tool.split()[0].lower())
    assert len(tools - {"dfid-fmi"}) >= 3, tools


# ------------------------------------------------------------------------------ (a) repeatability

@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_two_plays_are_bit_identical(case):
    with _rig(case) as rig:
        d = _drive(case, len(rig.inputs), 1500, rig.step_size, seed=1)
        y1 = rig.play(d)
        y2 = rig.play(d)
    assert np.all(np.isfinite(y1))
    assert np.array_equal(y1, y2), (f"second play differs by up to {np.max(np.abs(y1 - y2)):.3g} "
                                    f"(first row {int(np.argmax(np.any(y1 != y2, axis=1)))})")


# ------------------------------------------------------------------------------ (b) fmpy agreement

def _fmpy_column(res, name):
    m = re.fullmatch(r"(.+)\[(\d+)\]", name)
    if m and m.group(1) in res.dtype.names:
        return res[m.group(1)][:, int(m.group(2)) - 1]
    return res[name]


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=c.fmpy_xfail))
                                  if c.fmpy_xfail else c for c in CASES], ids=IDS)
def test_matches_fmpy_simulate(case):
    import fmpy

    k = 1200
    with _rig(case) as rig:
        h, ins, outs = rig.step_size, rig.inputs, rig.outputs
        held = np.repeat(_drive(case, len(ins), k // 2, 2 * h, seed=2), 2, axis=0)
        y = rig.play(held)
    t = np.arange(k) * h
    signal = None
    if ins:
        signal = np.zeros(k, dtype=[("time", float)] + [(n, float) for n in ins])
        signal["time"] = t
        for j, n in enumerate(ins):
            signal[n] = held[:, j]
    res = fmpy.simulate_fmu(str(HERE / case.rel), start_time=0.0, stop_time=t[-1], step_size=h, output_interval=h,
                            input=signal, output=[re.sub(r"\[\d+\]$", "", n) for n in outs],
                            fmi_type="CoSimulation")
    assert res.shape[0] == k and np.allclose(res["time"], t, rtol=0, atol=1e-9 * h)
    rows = np.arange(1, k, 2) if ins else np.arange(k)
    for j, name in enumerate(outs):
        ref = np.asarray(_fmpy_column(res, name), dtype=float)
        peak = max(np.max(np.abs(ref)), np.max(np.abs(y[:, j])))
        err = np.max(np.abs(ref[rows] - y[rows, j]))
        assert err <= 1e-9 * peak, f"{name}: rig vs fmpy differ by {err:.3g} (peak {peak:.3g})"


# ------------------------------------------------------------------------------ (c) dfid run

@pytest.mark.slow
@pytest.mark.parametrize("case", [c for c in CASES if c.identify], ids=[c.id for c in CASES if c.identify])
def test_dfid_run_converges_within_three_tests(case, tmp_path, capsys):
    from dfid_fmi.cli import main
    from dfid_fmi.io import write_timeseries_csv

    from dfid_fmi.targets import filtered_noise_target

    k = 2000
    with _rig(case) as rig:
        h, ins, outs = rig.step_size, rig.inputs, rig.outputs
        # the known drive: the project's band-limited noise (3 Hz), at each input's level
        drive = np.column_stack([filtered_noise_target(k * h, h, cutoff_hz=3.0, rms=case.scale[j], seed=3 + j)[:k, 0]
                                 for j in range(len(ins))])
        y = rig.play(drive)
        t = rig.time(drive.shape[0])
    target = write_timeseries_csv(tmp_path / "target.csv", t, y, list(outs))
    args = ["run", "--fmu", str(HERE / case.rel), "--target", str(target), "--max-iter", "3",
            "--out", str(tmp_path / "run")]
    if case.step is not None:
        args += ["--step-size", str(case.step)]
    for name in ins:
        args += ["--input", name]
    rc = main(args)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["status"] == "converged", captured.out[-2000:]
    assert s["iterations_to_threshold"] <= 3 and s["best_nee_dyn_db"] <= -40.0


# ------------------------------------------------------------------------------ load failures

def test_a_binary_that_cannot_load_leaves_the_working_directory(tmp_path, monkeypatch):
    """fmpy changes into the binary's folder and stays there when loading fails; FmuRig changes back
    before it deletes that folder (otherwise every later relative path in the process breaks)."""
    src = HERE / "qfmu" / "qfmu_ss_msd.fmu"
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename.endswith(".so"):
                data = b"not an ELF file"
            zout.writestr(info, data)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FmuLoadError, match="cannot be loaded"):
        FmuRig(bad, step_size=0.001)
    assert Path.cwd() == tmp_path
