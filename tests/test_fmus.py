"""Building, validating and describing the bundled FMUs."""

import ctypes
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import dfid_fmi
from dfid_fmi import bundled
from dfid_fmi.errors import CompilerNotFoundError


@pytest.mark.parametrize("which", ["fmu2_path", "fmu3_path"])
def test_bundled_fmus_validate(which, request):
    path = request.getfixturevalue(which)
    assert validate_fmu(str(path)) == []
    proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "No problems found" in proc.stdout


def test_fmus_export_every_fmi_function(fmu2_path, fmu3_path, tmp_path):
    import ctypes

    import fmpy

    for path, major, plat in ((fmu2_path, 2, fmpy.platform), (fmu3_path, 3, fmpy.platform_tuple)):
        header = (bundled._fmi_header_dir() / f"fmi{major}FunctionTypes.h").read_text()
        import re
        declared = sorted(set(re.findall(rf"(fmi{major}\w+)TYPE", header)))
        with zipfile.ZipFile(path) as zf:
            zf.extractall(tmp_path / str(major))
        lib_name = ("Suspension" if major == 2 else "Suspension3") + fmpy.sharedLibraryExtension
        lib = ctypes.CDLL(str(tmp_path / str(major) / "binaries" / plat / lib_name))
        missing = [name for name in declared if not hasattr(lib, name)]
        assert len(declared) > 40
        assert missing == []


def test_build_into_folder_and_info(tmp_path):
    path = dfid_fmi.build_fmu("suspension", 2, out_dir=tmp_path)
    assert path == tmp_path / "Suspension.fmu" and path.is_file()
    info = dfid_fmi.fmu_info(path)
    assert info.fmi_version == "2.0"
    assert info.kinds == ["co-simulation"]
    assert info.default_experiment["stepSize"] == pytest.approx(0.001)
    names = {v["name"]: v for v in info.variables}
    assert names["F"]["causality"] == "input" and names["F"]["unit"] == "N"
    assert names["y"]["causality"] == "output" and names["y"]["unit"] == "m"
    for p in ("m", "b", "c1", "c2", "c3", "F_static", "y_start", "v_start", "nSubSteps", "linear"):
        assert names[p]["causality"] == "parameter", p
    assert float(names["F_static"]["start"]) == pytest.approx(-3250.0)
    text = str(info)
    assert "FMI version      2.0" in text and "co-simulation" in text and "nSubSteps" in text
    assert list(info.to_pandas().columns)[:3] == ["name", "causality", "variability"]


def test_fmi3_info(fmu3_path):
    info = dfid_fmi.fmu_info(fmu3_path)
    assert info.fmi_version.startswith("3.0")
    assert {v["name"] for v in info.variables} >= {"time", "F", "y", "v", "a", "linear"}


def test_no_compiler_points_to_python_rig(tmp_path):
    with pytest.raises(CompilerNotFoundError, match="PythonRig"):
        dfid_fmi.build_fmu("suspension", 2, out_dir=tmp_path, compiler="/nonexistent/cc")


def test_no_compiler_on_path(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(CompilerNotFoundError, match="no C compiler found"):
        bundled.find_compiler()


def test_bundled_fmu_builds_when_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("DFID_FMI_FMU_DIR", str(tmp_path / "fmus"))
    path = dfid_fmi.bundled_fmu("suspension", 3)
    assert path == tmp_path / "fmus" / "Suspension3.fmu" and path.is_file()
    mtime = path.stat().st_mtime_ns
    assert dfid_fmi.bundled_fmu("suspension", 3) == path
    assert path.stat().st_mtime_ns == mtime  # up to date: not rebuilt


def test_unknown_bundled_model():
    with pytest.raises(ValueError, match="suspension"):
        dfid_fmi.bundled_fmu("quarter-car")
    with pytest.raises(ValueError, match="FMI 1"):
        dfid_fmi.bundled_fmu("suspension", 1)


def test_compile_error_is_reported(tmp_path, monkeypatch):
    import shutil

    models = tmp_path / "models"
    shutil.copytree(bundled.models_dir() / "suspension", models / "suspension")
    shutil.copytree(bundled.models_dir() / "common", models / "common")
    (models / "suspension" / "sources" / "model.c").write_text("this is not C;\n")
    monkeypatch.setenv("DFID_FMI_MODELS", str(models))
    with pytest.raises(dfid_fmi.BuildError, match="compiling Suspension.fmu failed"):
        dfid_fmi.build_fmu("suspension", 2, out_dir=tmp_path / "out")
    assert not (tmp_path / "out" / "Suspension.fmu").exists()


def test_bad_bundled_model_arguments_are_config_errors():
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="unknown bundled model name 'quarter-car'"):
        bundled.bundled_fmu("quarter-car")
    with pytest.raises(DfidConfigError, match="fmi_version=3.*'halfcar' has no FMI 3 variant"):
        bundled.build_fmu("halfcar", 3)
    with pytest.raises(DfidConfigError, match="fmi_version must be a number.*'three'"):
        bundled.bundled_fmu("suspension", "three")


def test_top_level_exports_come_from_the_split_modules():
    from dfid_fmi import describe

    assert dfid_fmi.bundled_fmu is bundled.bundled_fmu and dfid_fmi.build_fmu is bundled.build_fmu
    assert dfid_fmi.fmu_info is describe.fmu_info
    assert set(bundled.BUNDLED_MODELS) >= {"suspension", "halfcar"}


# ---------------------------------------------------------------------- conformance FMUs
# Plants that each exercise one thing an FMU player must get right (model exchange, structural
# parameters and arrays, no FMU state and no default step, non-Float64 inputs, an explicit solver
# that is unstable at its default step). Checked with fmpy only.

CONFORMANCE = [  # (bundled name, FMI major, model identifier, kind)
    ("suspension-me", 2, "SuspensionME", "model exchange"),
    ("suspension-me", 3, "Suspension3ME", "model exchange"),
    ("statespace3", 3, "StateSpace3", "co-simulation"),
    ("nosave", 2, "NoSave", "co-simulation"),
    ("float32in", 3, "Float32In", "co-simulation"),
    ("euler", 2, "Euler", "co-simulation"),
]


@pytest.fixture(scope="module")
def conformance_fmus():
    """{(name, major): path} of the conformance FMUs (built when missing or outdated)."""
    return {(name, major): dfid_fmi.bundled_fmu(name, major) for name, major, _, _ in CONFORMANCE}


def _extract(path, tmp_path_factory):
    from fmpy import extract

    return extract(str(path), unzipdir=str(tmp_path_factory.mktemp("fmu")))


def test_conformance_fmus_are_registered_and_validate(conformance_fmus):
    from fmpy import read_model_description

    for name, major, ident, kind in CONFORMANCE:
        path = conformance_fmus[(name, major)]
        assert path == bundled.fmu_dir() / f"{ident}.fmu" and path.is_file()
        assert validate_fmu(str(path)) == [], name
        md = read_model_description(str(path))
        assert md.fmiVersion.startswith(f"{major}.0")
        info = dfid_fmi.fmu_info(path)
        assert info.kinds == [kind], name
        proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(path)],
                              capture_output=True, text=True)
        assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr


def test_conformance_fmus_export_every_fmi_function(conformance_fmus, tmp_path_factory):
    import re

    import fmpy

    for name, major, ident, _ in CONFORMANCE:
        header = (bundled._fmi_header_dir() / f"fmi{major}FunctionTypes.h").read_text()
        declared = sorted(set(re.findall(rf"(fmi{major}\w+)TYPE", header)))
        unzip = _extract(conformance_fmus[(name, major)], tmp_path_factory)
        plat = fmpy.platform if major == 2 else fmpy.platform_tuple
        lib = ctypes.CDLL(str(Path(unzip) / "binaries" / plat / (ident + fmpy.sharedLibraryExtension)))
        assert [f for f in declared if not hasattr(lib, f)] == [], name


# -- suspension-me -----------------------------------------------------------------------

def _me_rk4(path, forces, h, sub, tmp_path_factory):
    """Integrate the ME suspension with classical RK4 (sub steps of h/sub, F held per step)
    through fmpy's low-level model-exchange API; return [(y, v)] at the end of each step."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    md = read_model_description(str(path))
    fmi3 = md.fmiVersion.startswith("3")
    m = (FMU3Model if fmi3 else FMU2Model)(guid=md.guid, unzipDirectory=_extract(path, tmp_path_factory),
                                           modelIdentifier=md.modelExchange.modelIdentifier)
    m.instantiate()
    if fmi3:
        m.enterInitializationMode(startTime=0.0)
        m.exitInitializationMode()
        assert not m.updateDiscreteStates()[0]
        set_real, derivatives = m.setFloat64, m.getContinuousStateDerivatives
    else:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        assert not m.newDiscreteStates()[0]
        set_real, derivatives = m.setReal, m.getDerivatives
    m.enterContinuousTimeMode()
    x, dx = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()
    m.getContinuousStates(x, 2)
    y, v = x[0], x[1]

    def f(t, y, v):
        m.setTime(t)
        x[0], x[1] = y, v
        m.setContinuousStates(x, 2)
        derivatives(dx, 2)
        return dx[0], dx[1]

    out, t, dt = [], 0.0, h / sub
    for F in forces:
        set_real([1], [float(F)])
        for _ in range(sub):  # the arithmetic of model_do_step() in models/suspension/sources/model.c
            k1y, k1v = f(t, y, v)
            k2y, k2v = f(t + 0.5 * dt, y + 0.5 * dt * k1y, v + 0.5 * dt * k1v)
            k3y, k3v = f(t + 0.5 * dt, y + 0.5 * dt * k2y, v + 0.5 * dt * k2v)
            k4y, k4v = f(t + dt, y + dt * k3y, v + dt * k3v)
            y = y + dt / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            v = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            t += dt
        out.append((y, v))
    m.terminate()
    m.freeInstance()
    return np.array(out)


def _cs_response(path, forces, h, tmp_path_factory):
    """[(y, v)] of the CS suspension after each step of h with F = forces[k] (fmpy's slave API)."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    fmi3 = md.fmiVersion.startswith("3")
    s = (FMU3Slave if fmi3 else FMU2Slave)(guid=md.guid, unzipDirectory=_extract(path, tmp_path_factory),
                                           modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    if fmi3:
        s.enterInitializationMode(startTime=0.0)
        set_real, get_real = s.setFloat64, s.getFloat64
    else:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        set_real, get_real = s.setReal, s.getReal
    s.exitInitializationMode()
    out, t = [], 0.0
    for F in forces:
        set_real([1], [float(F)])
        s.doStep(t, h)
        t += h
        out.append(get_real([2, 3]))
    s.terminate()
    s.freeInstance()
    return np.array(out)


@pytest.mark.parametrize("major", [2, 3])
def test_suspension_me_rk4_reproduces_cs_bit_for_bit(major, conformance_fmus, fmu2_path, fmu3_path, tmp_path_factory):
    """RK4 on the ME FMU's derivatives at the CS sub-step (1 ms / nSubSteps=2) is the CS response,
    to the last bit: der(y), der(v) are the very function the CS RK4 evaluates."""
    rng = np.random.default_rng(7)
    forces = 800.0 * rng.standard_normal(1000)  # 1 s of a rough 1 kHz drive
    cs = _cs_response(fmu2_path if major == 2 else fmu3_path, forces, 1e-3, tmp_path_factory)
    me = _me_rk4(conformance_fmus[("suspension-me", major)], forces, 1e-3, 2, tmp_path_factory)
    assert np.ptp(cs[:, 0]) > 1e-3
    assert np.array_equal(me, cs)


@pytest.mark.parametrize("major", [2, 3])
def test_suspension_me_fmpy_solvers_match_cs(major, conformance_fmus, fmu2_path):
    """fmpy's own ME solvers on a 1000 N force step reach the CS response.

    CVode at rtol=1e-8 (atol = rtol * nominal: 5e-10 m, 5e-9 m/s) against the CS RK4 at 0.5 ms
    (its own error ~(omega*dt)^4 ~ 1e-10 relative): the two agree to ~1e-8 m on a 21 mm swing, so
    1e-6 m (5e-5 of the swing) leaves a wide margin. Forward Euler is first order: at 1 ms its
    error is ~1e-4 m and halves with the step.
    """
    from fmpy import simulate_fmu

    path = str(conformance_fmus[("suspension-me", major)])
    sig = np.array([(0.0, 1000.0), (1.0, 1000.0)], dtype=[("time", float), ("F", float)])
    cs = simulate_fmu(str(fmu2_path), stop_time=1.0, step_size=1e-3, output_interval=1e-3, input=sig,
                      output=["y", "v", "a"])
    swing = np.ptp(cs["y"])
    assert swing > 0.015
    cv = simulate_fmu(path, solver="CVode", relative_tolerance=1e-8, stop_time=1.0, output_interval=1e-3,
                      input=sig, output=["y", "v", "a", "der(v)"])
    assert np.allclose(cv["time"], cs["time"])
    assert np.max(np.abs(cv["y"] - cs["y"])) < 1e-6
    assert np.max(np.abs(cv["v"] - cs["v"])) < 1e-5
    assert np.array_equal(cv["a"], cv["der(v)"])
    errors = []
    for h in (1e-3, 5e-4):  # fmpy's Euler takes one step per output interval
        eu = simulate_fmu(path, solver="Euler", step_size=h, output_interval=h, stop_time=1.0, input=sig,
                          output=["y"])
        errors.append(np.max(np.abs(eu["y"][::round(1e-3 / h)] - cs["y"])))
    assert errors[0] < 1e-3 and 1.7 < errors[0] / errors[1] < 2.3


def test_suspension_me_rejects_co_simulation_and_wrong_calls(conformance_fmus, tmp_path_factory):
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave

    path = conformance_fmus[("suspension-me", 2)]
    md = read_model_description(str(path))
    unzip = _extract(path, tmp_path_factory)
    assert md.coSimulation is None and md.numberOfContinuousStates == 2 and md.numberOfEventIndicators == 0
    assert [d.variable.name for d in md.derivatives] == ["der(y)", "der(v)"]
    assert [d.variable.derivative.name for d in md.derivatives] == ["y", "v"]
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="SuspensionME")
    with pytest.raises(Exception):
        s.instantiate()  # co-simulation instance refused
    m = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier="SuspensionME")
    m.instantiate()
    m.setupExperiment(startTime=0.0)
    m.enterInitializationMode()
    x = (ctypes.c_double * 2)()
    m.getContinuousStates(x, 2)  # before initialization ends: from the start values
    assert list(x) == [-0.05, 0.0]
    m.exitInitializationMode()
    with pytest.raises(Exception):
        m.setContinuousStates(x, 2)  # still in event mode
    m.enterContinuousTimeMode()
    with pytest.raises(Exception):
        m.getDerivatives(x, 3)  # wrong number of states
    state = m.getFMUstate()
    m.setReal([1], [500.0])
    assert m.getReal([16])[0] == pytest.approx(2.5)  # der(v) = F/m at rest
    m.setFMUstate(state)
    assert m.getReal([16])[0] == 0.0
    m.freeFMUstate(state)
    m.terminate()
    m.freeInstance()


# -- statespace3 -------------------------------------------------------------------------

def _slave3(path, tmp_path_factory, messages=None):
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    s = FMU3Slave(guid=md.guid, unzipDirectory=_extract(path, tmp_path_factory),
                  modelIdentifier=md.coSimulation.modelIdentifier)

    def log(env, status, category, message):
        if messages is not None:
            messages.append(message.decode())

    s.instantiate(logMessage=log)
    return md, s


def test_statespace3_default_plant_matches_exact_zoh(conformance_fmus):
    """Default n=4 two-mass plant: the RK4 (1 ms) response to u=[1 N, 0] equals the exact
    zero-order-hold solution from expm: RK4's local error (|lambda| h)^5/120 ~ 1e-9 with
    |lambda| = 41 rad/s bounds the error after 1000 steps by ~1e-6 of the response (measured 3e-8)."""
    from fmpy import read_model_description, simulate_fmu
    from scipy.linalg import expm

    path = str(conformance_fmus[("statespace3", 3)])
    md = read_model_description(path)
    v = {x.name: x for x in md.modelVariables}
    assert v["n"].causality == "structuralParameter" and v["n"].type == "UInt64" and v["n"].start == "4"
    assert v["A"].shape == (4, 4) and [d.valueReference for d in v["A"].dimensions] == [1, 1]
    assert v["B"].shape == (4, 2) and v["C"].shape == (2, 4) and v["D"].shape == (2, 2)
    assert v["u"].shape == (2,) and v["y"].shape == (2,) and md.defaultExperiment.stepSize == "0.001"
    A = np.array(v["A"].start.split(), float).reshape(4, 4)
    B = np.array(v["B"].start.split(), float).reshape(4, 2)
    C = np.array(v["C"].start.split(), float).reshape(2, 4)
    assert np.all(np.linalg.eigvals(A).real < 0)
    sig = np.zeros(2, dtype=[("time", float), ("u", float, (2,))])
    sig["time"], sig["u"] = [0.0, 1.0], [[1.0, 0.0], [1.0, 0.0]]
    res = simulate_fmu(path, stop_time=1.0, output_interval=1e-3, input=sig, output=["y", "x"])
    h = 1e-3
    Phi = expm(np.block([[A, B], [np.zeros((2, 6))]]) * h)
    x, ys = np.zeros(4), []
    for _ in range(len(res) - 1):
        x = Phi[:4, :4] @ x + Phi[:4, 4:] @ np.array([1.0, 0.0])
        ys.append(C @ x)
    ys = np.array(ys)
    assert np.max(np.abs(res["y"][1:] - ys)) < 1e-6 * np.max(np.abs(ys))
    assert np.max(np.abs(ys[:, 1])) < 0.2 * np.max(np.abs(ys[:, 0]))  # lightly coupled


def test_statespace3_structural_parameter_in_configuration_mode(conformance_fmus, tmp_path_factory):
    from fmpy.fmi1 import FMICallException

    messages = []
    md, s = _slave3(conformance_fmus[("statespace3", 3)], tmp_path_factory, messages)
    with pytest.raises(FMICallException):
        s.setUInt64([1], [2])  # n outside configuration mode
    assert "structural parameter: set it in configuration mode" in messages[-1]
    assert len(s.getFloat64([4], 16)) == 16
    s.enterConfigurationMode()
    with pytest.raises(FMICallException):
        s.setFloat64([4], [0.0] * 16)  # only structural parameters in configuration mode
    with pytest.raises(FMICallException):
        s.setUInt64([1], [17])  # beyond the capacity
    assert "n must be 1..16" in messages[-1]
    s.setUInt64([1], [2])
    s.exitConfigurationMode()
    assert s.getUInt64([1]) == [2]
    assert s.getFloat64([4], 4) == [-10.0, 0.0, 0.0, -10.0]  # the default plant of size 2
    with pytest.raises(FMICallException):
        s.getFloat64([4], 16)
    assert "4 element(s)" in messages[-1] and "nValues=16" in messages[-1]
    # two first-order lags with time constants 1 s and 0.5 s, y = x
    s.setFloat64([4, 5, 6], [-1.0, 0.0, 0.0, -2.0, 1.0, 0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 1.0])
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    s.setFloat64([2], [1.0, 1.0])
    t = 0.0
    for _ in range(500):
        s.doStep(t, 2e-3)
        t += 2e-3
    assert s.getFloat64([3], 2) == pytest.approx([1 - np.exp(-1.0), 1 - np.exp(-2.0)], abs=1e-10)
    assert s.getFloat64([9], 2) == s.getFloat64([3], 2)
    with pytest.raises(FMICallException):
        s.enterConfigurationMode()  # no reconfiguration in step mode
    s.terminate()
    s.freeInstance()


# -- nosave ------------------------------------------------------------------------------

def test_nosave_needs_a_step_size_and_cannot_save(conformance_fmus, tmp_path_factory):
    from fmpy import read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave

    path = conformance_fmus[("nosave", 2)]
    md = read_model_description(str(path))
    assert md.coSimulation.canGetAndSetFMUstate is False and md.coSimulation.canSerializeFMUstate is False
    assert md.defaultExperiment is None or md.defaultExperiment.stepSize is None
    sig = np.array([(0.0, 1.0), (2.0, 1.0)], dtype=[("time", float), ("P", float)])
    for h in (0.01, 0.1):  # exact at any step: dT = R_th P (1 - exp(-t / (R_th C_th)))
        res = simulate_fmu(str(path), stop_time=2.0, step_size=h, output_interval=h, input=sig, output=["dT"])
        assert np.allclose(res["dT"], 2.0 * (1.0 - np.exp(-res["time"] / 0.5)), rtol=0, atol=1e-12)
    s = FMU2Slave(guid=md.guid, unzipDirectory=_extract(path, tmp_path_factory), modelIdentifier="NoSave")
    s.instantiate()

    def run():
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.setReal([1], [3.0])
        for k in range(10):
            s.doStep(k * 0.05, 0.05)
        return s.getReal([2])[0]

    first = run()
    with pytest.raises(Exception):
        s.getFMUstate()
    s.reset()  # ... so the player resets and replays
    assert run() == first == pytest.approx(6.0 * (1 - np.exp(-1.0)), abs=1e-12)
    s.terminate()
    s.freeInstance()


# -- float32in ---------------------------------------------------------------------------

def test_float32in_typed_inputs(conformance_fmus, tmp_path_factory):
    from fmpy import read_model_description, simulate_fmu
    from fmpy.fmi1 import FMICallException

    path = conformance_fmus[("float32in", 3)]
    md = read_model_description(str(path))
    types = {v.name: (v.type, v.causality) for v in md.modelVariables}
    assert types["u"] == ("Float32", "input") and types["gear"] == ("Int32", "input")
    assert types["enable"] == ("Boolean", "input")
    assert types["w"] == ("Float64", "output") and types["w_sensor"] == ("Float32", "output")
    sig = np.array([(0.0, 2.0, 2, True), (1.0, 2.0, 2, True)],
                   dtype=[("time", float), ("u", np.float32), ("gear", np.int32), ("enable", np.bool_)])
    res = simulate_fmu(str(path), stop_time=1.0, step_size=1e-3, output_interval=1e-3, input=sig,
                       output=["w", "w_sensor"])
    assert res["w"].dtype == np.float64 and res["w_sensor"].dtype == np.float32
    assert np.allclose(res["w"], 10.0 * (1 - np.exp(-res["time"] / 0.1)), rtol=0, atol=1e-12)  # K*u/gear
    assert np.array_equal(res["w_sensor"], res["w"].astype(np.float32))

    messages = []
    md, s = _slave3(path, tmp_path_factory, messages)
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.setFloat64([1], [1.0])
    assert "u (value reference 1) is a Float32 variable, not Float64" in messages[-1]
    with pytest.raises(FMICallException):
        s.setFloat64([2], [1.0])
    assert "gear (value reference 2) is a Int32 variable" in messages[-1]
    with pytest.raises(FMICallException):
        s.setInt32([2], [7])
    assert "gear must be 1..4, got 7" in messages[-1]
    with pytest.raises(FMICallException):
        s.setFloat64([3], [1.0])
    assert "enable (value reference 3) is a Boolean variable" in messages[-1]
    s.setFloat32([1], [1.5])
    s.setBoolean([3], [False])
    s.doStep(0.0, 0.1)
    assert s.getFloat64([4]) == [0.0]  # disabled
    s.setBoolean([3], [True])
    s.doStep(0.1, 0.1)
    assert s.getFloat64([4])[0] == pytest.approx(15.0 * (1 - np.exp(-1.0)), abs=1e-12)
    s.terminate()
    s.freeInstance()


# -- euler -------------------------------------------------------------------------------

def test_euler_unstable_at_default_step_stable_at_1ms(conformance_fmus):
    from fmpy import read_model_description, simulate_fmu

    path = str(conformance_fmus[("euler", 2)])
    md = read_model_description(path)
    assert md.defaultExperiment.stepSize == "0.01"
    sig = np.array([(0.0, 1.0), (6.0, 1.0)], dtype=[("time", float), ("F", float)])  # unit step
    coarse = simulate_fmu(path, stop_time=6.0, input=sig, output=["x"])  # the default 10 ms step
    assert np.isclose(coarse["time"][1], 0.01)
    grows = np.abs(coarse["x"])
    assert grows.max() > 1e6 and coarse["time"][np.argmax(grows > 1e6)] < 5.0
    fine = simulate_fmu(path, stop_time=6.0, step_size=1e-3, output_interval=1e-3, input=sig, output=["x"])
    assert np.max(np.abs(fine["x"])) < 2.0 and abs(fine["x"][-1] - 1.0) < 0.05  # settles at K*F


@pytest.mark.slow
def test_rebuilding_gives_the_same_fmu_bytes(tmp_path):
    """Run and campaign fingerprints hash the FMU file: the same sources must give the same bytes."""
    import time
    import zipfile

    a = dfid_fmi.build_fmu("suspension", 2, out_dir=tmp_path / "a")
    time.sleep(1.1)                                     # a zip of file mtimes would differ now
    b = dfid_fmi.build_fmu("suspension", 2, out_dir=tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    with zipfile.ZipFile(a) as zf:
        assert "modelDescription.xml" in zf.namelist()
