"""FmuRig on "any FMU a user brings": step sizes, FMI 3.0 arrays and Float32, model exchange,
divergence, unsafe archives, FMUs without inputs, and what `dfid fmu info` shows.

Uses the bundled conformance FMUs (suspension-me, statespace3, nosave, float32in, euler) and
hand-edited copies of the bundled suspension.
"""

import stat
import warnings
import zipfile

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim

import dfid_fmi
from dfid_fmi import (DfidConfigError, DivergenceError, DriveError, FmuKindError, FmuLoadError, FmuRig, StepError,
                      StepSizeWarning, VariableError)

SS_A = np.array([[0, 1, 0, 0], [-1200, -4, 200, 0], [0, 0, 0, 1], [100, 0, -1600, -4]], dtype=float)
SS_B = np.array([[0, 0], [1, 0], [0, 0], [0, 0.5]])
SS_C = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], dtype=float)


def _zoh(a, b, c, drive, h, d=None):
    d = np.zeros((c.shape[0], b.shape[1])) if d is None else d
    ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), h, method="zoh")
    return dlsim((ad, bd, cd, dd, h), drive)[1]


def _no_warnings():
    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.simplefilter("error", StepSizeWarning)
    return ctx


# ------------------------------------------------------------------------------ 1. step size

def test_no_default_step_names_the_option(nosave_path):
    with pytest.raises(DfidConfigError, match=r"NoSave.fmu declares no default step size.*--step-size SECONDS.*"
                                              r"step_size") as info:
        FmuRig(nosave_path)
    assert info.value.field == "step_size"
    with FmuRig(nosave_path, step_size=0.01) as rig:
        assert rig.step_size == 0.01 and rig.inputs == ("P",)


@pytest.mark.parametrize("edit, step, pattern", [
    (lambda md: md, 0.002, r"step 0.002 s is coarser than the FMU's default step 0.001 s"),
    (lambda md: md.replace('canHandleVariableCommunicationStepSize="true"',
                           'canHandleVariableCommunicationStepSize="false"'), 0.0005,
     r"canHandleVariableCommunicationStepSize=false and a default step of 0.001 s; step 0.0005 s differs"),
])
def test_step_disagreeing_with_the_fmu_warns(rewrite_fmu, tmp_path, fmu2_path, edit, step, pattern):
    path = rewrite_fmu(fmu2_path, tmp_path / "s.fmu", edit_md=edit)
    with pytest.warns(StepSizeWarning, match=pattern):
        FmuRig(path, step_size=step).close()


def test_fixed_internal_step_size_is_checked(rewrite_fmu, tmp_path, fmu3_path):
    path = rewrite_fmu(fmu3_path, tmp_path / "fixed.fmu", edit_md=lambda md: md.replace(
        'modelIdentifier="Suspension3"', 'modelIdentifier="Suspension3" fixedInternalStepSize="0.0005"', 1))
    with pytest.warns(StepSizeWarning, match="step 0.00025 s is smaller than the FMU's fixedInternalStepSize 0.0005"):
        FmuRig(path, step_size=0.00025).close()
    with pytest.warns(StepSizeWarning, match="step 0.00075 s is not a whole multiple of the FMU's fixedInternal"):
        FmuRig(path, step_size=0.00075).close()
    ctx = _no_warnings()
    try:
        FmuRig(path, step_size=0.0005).close()   # a multiple, finer than the default: fine
        FmuRig(path).close()
    finally:
        ctx.__exit__(None, None, None)


def test_sane_steps_do_not_warn(fmu2_path, me2_path):
    ctx = _no_warnings()
    try:
        FmuRig(fmu2_path, step_size=0.0005).close()
        FmuRig(me2_path).close()
        FmuRig(me2_path, step_size=0.002, me_substeps=2).close()   # sub-step 1 ms = the default step
    finally:
        ctx.__exit__(None, None, None)
    with pytest.warns(StepSizeWarning, match=r"RK4 sub-step 0.002 s \(step 0.004 s / me_substeps 2\) is coarser"):
        FmuRig(me2_path, step_size=0.004, me_substeps=2).close()


# ------------------------------------------------------------------------------ 2. arrays, Float32, types

def test_array_elements_are_channels(statespace_path):
    with FmuRig(statespace_path) as rig:
        assert rig.inputs == ("u[1]", "u[2]") and rig.outputs == ("y[1]", "y[2]")
    with FmuRig(statespace_path, inputs=["u"], outputs=["y[ 2 ]", "y[1]"]) as rig:
        assert rig.inputs == ("u[1]", "u[2]") and rig.outputs == ("y[2]", "y[1]")


def test_statespace_matches_zoh_reference(statespace_path):
    h = 0.001
    t = np.arange(3000) * h
    drive = np.column_stack([20 * np.sin(2 * np.pi * 3 * t), 30 * np.sign(np.sin(2 * np.pi * 1.3 * t))])
    ref = _zoh(SS_A, SS_B, SS_C, drive, h)
    with FmuRig(statespace_path, start_values={"nSubSteps": 4}) as fast, \
            FmuRig(statespace_path, start_values={"nSubSteps": 4}, playback="fmpy") as slow:
        y = fast.play(drive)
        np.testing.assert_array_equal(slow.play(drive), y)
        np.testing.assert_array_equal(fast.play(drive), y)
    assert np.std(y) > 1e-3
    assert np.max(np.abs(y - ref)) < 1e-8 * np.max(np.abs(ref))


def test_structural_parameter_resizes_the_arrays(statespace_path):
    a = [[0, 1], [-400, -8]]
    start = {"n": 2, "A": a, "B": "0, 0; 1, 0", "C": np.eye(2), "x_start": "0 0"}
    h, drive = 0.001, np.column_stack([np.ones(2000) * 40.0, np.zeros(2000)])
    ref = _zoh(np.array(a, float), np.array([[0, 0], [1, 0.0]]), np.eye(2), drive, h)
    with FmuRig(statespace_path, start_values=dict(start, nSubSteps=4)) as rig:
        assert rig._table.shape(rig._vars["A"]) == (2, 2)
        y = rig.play(drive)
    assert np.max(np.abs(y - ref)) < 1e-8 * np.max(np.abs(ref))
    with pytest.raises(VariableError, match=r"'A' .*must hold 4 values: A is a Float64 array of shape 2x2 "
                                            r"\(A\[1,1\] \.\. A\[2,2\], row-major\); got shape 4x4"):
        FmuRig(statespace_path, start_values={"n": 2, "A": SS_A})
    with pytest.raises(VariableError, match=r"'B' .*must hold 8 values.*shape 4x2.*got 3"):
        FmuRig(statespace_path, start_values={"B": "1,2,3"})
    with pytest.raises(VariableError, match=r"'A' .*must hold 16 values.*got shape 2x8"):
        FmuRig(statespace_path, start_values={"A": np.zeros((2, 8))})
    with pytest.raises(VariableError, match=r"'A\[1,2\]' is an element of array 'A'.*give the whole array"):
        FmuRig(statespace_path, start_values={"A[1,2]": 1.0})


def test_unselected_array_elements_keep_their_value(statespace_path, random_drive):
    d = random_drive[:2000, None] / 100
    with FmuRig(statespace_path, inputs=["u[2]"], outputs=["y[2]"]) as part, FmuRig(statespace_path) as full:
        np.testing.assert_array_equal(part.play(d)[:, 0], full.play(np.column_stack([np.zeros(2000), d]))[:, 1])


def test_array_index_errors(statespace_path):
    with pytest.raises(VariableError, match=r"u\[3\] is not an element of u .*shape 2: its elements are "
                                            r"u\[1\] .. u\[2\]"):
        FmuRig(statespace_path, inputs=["u[3]"])
    with pytest.raises(VariableError, match=r"y\[1,1\] is not an element of y"):
        FmuRig(statespace_path, outputs=["y[1,1]"])
    with pytest.raises(VariableError, match=r"A is a Float64 parameter .*not an input"):
        FmuRig(statespace_path, inputs=["A[1,1]"])
    with pytest.raises(VariableError, match=r"duplicate input 'u\[1\]'"):
        FmuRig(statespace_path, inputs=["u", "u[1]"])


def test_float32_channels_and_other_types(float32_path):
    with FmuRig(float32_path, outputs=["w", "w_sensor"]) as fast, \
            FmuRig(float32_path, outputs=["w", "w_sensor"], playback="fmpy") as slow:
        assert fast.inputs == ("u",)                           # gear (Int32) and enable (Boolean) are not channels
        drive = np.full(5000, 0.1)                             # 50 time constants: settled
        resp = fast.play(drive)
        np.testing.assert_array_equal(slow.play(drive), resp)
    # the FMU saw float32(0.1), not 0.1: w -> K * u / gear = 10 * float32(0.1)
    assert resp[-1, 0] == pytest.approx(10 * float(np.float32(0.1)), rel=1e-12)
    assert resp[-1, 0] != pytest.approx(1.0, rel=1e-9, abs=0)
    np.testing.assert_array_equal(resp[:, 1], resp[:, 0].astype(np.float32).astype(np.float64))
    with FmuRig(float32_path, start_values={"gear": 2, "enable": True}) as geared:
        assert geared.play(drive)[-1, 0] == pytest.approx(resp[-1, 0] / 2, rel=1e-12)


@pytest.mark.parametrize("kw, pattern", [
    (dict(inputs=["gear"]), r"^gear is an Int32 input of FMU Float32In.fmu; only Float64/Float32 \(Real\) "
                            r"variables can be channels$"),
    (dict(inputs=["u", "enable"]), r"^enable is a Boolean input of FMU Float32In.fmu; only Float64/Float32"),
    (dict(outputs=["K"]), r"^K is a Float64 parameter of FMU Float32In.fmu, not an output; its outputs are"),
    (dict(inputs=["w_sensor"]), r"^w_sensor is a Float32 output of FMU Float32In.fmu, not an input"),
])
def test_variables_of_another_type_are_named_as_such(float32_path, kw, pattern):
    with pytest.raises(VariableError, match=pattern) as info:
        FmuRig(float32_path, **kw)
    assert "no input named" not in str(info.value) and "no output named" not in str(info.value)


# ------------------------------------------------------------------------------ 3. model exchange

@pytest.mark.parametrize("which", ["me2_path", "me3_path"])
def test_model_exchange_matches_co_simulation(which, request, fmu2_path, random_drive):
    """Same RK4, same 2 sub-steps per 1 ms as the CS suspension: the same response (measured: identical)."""
    path = request.getfixturevalue(which)
    with FmuRig(fmu2_path, outputs=["y", "v", "a"]) as cs, FmuRig(path, outputs=["y", "v", "a"], me_substeps=2) as me:
        assert me.kind == "me" and me.me_substeps == 2 and cs.kind == "cs" and cs.me_substeps is None
        ref, got = cs.play(random_drive), me.play(random_drive)
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(got - ref).max(axis=0) <= 1e-12 * scale)
    with FmuRig(path, outputs=["y", "v", "a"]) as me4:               # default: 4 sub-steps
        assert me4.me_substeps == 4
        diff = np.abs(me4.play(random_drive) - ref).max(axis=0)
    assert np.all(diff <= 1e-8 * scale) and np.any(diff > 0)        # RK4 at 0.25 ms vs 0.5 ms


@pytest.mark.slow
@pytest.mark.parametrize("which", ["me2_path", "me3_path"])
def test_model_exchange_fmpy_loop_is_identical(which, request, random_drive):
    path = request.getfixturevalue(which)
    drive = random_drive[:1500]
    with FmuRig(path, outputs=["y", "v", "a"]) as fast, FmuRig(path, outputs=["y", "v", "a"], playback="fmpy") as slow:
        first = fast.play(drive)
        fast.play(np.full(300, 2000.0))
        np.testing.assert_array_equal(fast.play(drive), first)
        np.testing.assert_array_equal(slow.play(drive), first)


def test_model_exchange_without_saved_state(rewrite_fmu, tmp_path, me2_path, random_drive):
    nostate = rewrite_fmu(me2_path, tmp_path / "me_nostate.fmu", edit_md=lambda md: md.replace(
        'canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"'))
    drive = random_drive[:2000]
    with FmuRig(me2_path) as ref, FmuRig(nostate) as rig:
        assert ref._state is not None and rig._state is None
        expected = ref.play(drive)
        np.testing.assert_array_equal(rig.play(drive), expected)
        rig.play(np.full(300, 2000.0))
        np.testing.assert_array_equal(rig.play(drive), expected)


def test_model_exchange_with_event_indicators_is_refused(rewrite_fmu, tmp_path, me2_path, me3_path):
    ev2 = rewrite_fmu(me2_path, tmp_path / "ev2.fmu", edit_md=lambda md: md.replace(
        'numberOfEventIndicators="0"', 'numberOfEventIndicators="2"'))
    with pytest.raises(FmuKindError, match=r"ev2.fmu is a model-exchange FMU with 2 event indicator\(s\)"):
        FmuRig(ev2)

    def add_indicator(md):
        return md.replace("<ContinuousStateDerivative", '<EventIndicator valueReference="2"/>\n    '
                          "<ContinuousStateDerivative", 1)

    ev3 = rewrite_fmu(me3_path, tmp_path / "ev3.fmu", edit_md=add_indicator)
    with pytest.raises(FmuKindError, match=r"with 1 event indicator\(s\) \(y\)"):
        FmuRig(ev3)


@pytest.mark.parametrize("which, cls, method", [("me2_path", "fmi2.FMU2Model", "newDiscreteStates"),
                                                ("me3_path", "fmi3.FMU3Model", "updateDiscreteStates")])
def test_time_events_are_refused(which, cls, method, request, monkeypatch):
    """An ME FMU whose event iteration after initialization schedules a time event is refused."""
    import importlib

    path = request.getfixturevalue(which)
    module, name = cls.split(".")
    fmpy_class = getattr(importlib.import_module(f"fmpy.{module}"), name)
    real = getattr(fmpy_class, method)

    def with_time_event(self):
        real(self)                                  # the FMU's own answer, then a time event at 0.5 s
        return False, False, False, False, True, 0.5

    monkeypatch.setattr(fmpy_class, method, with_time_event)
    with pytest.raises(FmuKindError, match=rf"{path.name} is a model-exchange FMU that schedules a time "
                                           r"event \(at t = 0.5 s\)"):
        FmuRig(path)


def test_model_exchange_options(me2_path, fmu2_path):
    for bad in (0, 2.5, "4", True):
        with pytest.raises(DfidConfigError, match="me_substeps must be a whole number >= 1"):
            FmuRig(me2_path, me_substeps=bad)
    with pytest.raises(DfidConfigError, match="interface must be one of"):
        FmuRig(me2_path, interface="model-exchange")
    with pytest.raises(FmuKindError, match="SuspensionME.fmu is a model exchange FMU without co-simulation"):
        FmuRig(me2_path, interface="cs")
    with pytest.raises(FmuKindError, match="without model exchange"):
        FmuRig(fmu2_path, interface="me")


@pytest.mark.parametrize("playback", ["fast", "fmpy"])
def test_model_exchange_fmu_errors_keep_rows(me2_path, playback):
    """A drive so large the FMU's derivatives overflow: its own error, row, time and the rows before."""
    drive = np.zeros(100)
    drive[40:] = 1e12 * np.sign(np.sin(np.arange(60) * 0.3) + 0.1)
    with FmuRig(me2_path, outputs=["y"], playback=playback) as rig:
        with pytest.raises(StepError, match=r"row 40 \(t = 0.04 s\) while stepping: status error.*not finite") as info:
            rig.play(drive)
        err = info.value
        assert err.step == 40 and err.partial_response.shape == (41, 1) and np.all(np.isfinite(err.partial_response))
        assert rig.play(np.zeros(10))[-1, 0] == -0.05


@pytest.mark.parametrize("playback", ["fast", "fmpy"])
def test_model_exchange_unstable_rk4_step(me2_path, playback, random_drive):
    """A spring so stiff that RK4 at 10 ms is unstable (|lambda h| = 7 > 2.8): the solver is blamed."""
    stiff = {"linear": True, "c1": 1e8}
    with pytest.warns(StepSizeWarning, match="coarser than the FMU's default step"):
        rig = FmuRig(me2_path, outputs=["y"], step_size=0.01, me_substeps=1, start_values=stiff, playback=playback)
    cause = r"likely cause: FmuRig's RK4 is unstable at the sub-step 0.01 s \(step 0.01 s / me_substeps 1\): try a"
    with rig, pytest.raises(DivergenceError, match=cause + " larger me_substeps") as info:
        rig.play(random_drive[:500])
    assert 2 <= info.value.step < 200 and info.value.channel == "y"
    with pytest.warns(StepSizeWarning):
        fine = FmuRig(me2_path, outputs=["y"], step_size=0.01, me_substeps=8, start_values=stiff)
    with fine:                                        # |lambda h| = 0.9: stable (the stiff spring moves the rest point)
        assert np.abs(fine.play(random_drive[:500])).max() < 0.1


# ------------------------------------------------------------------------------ 4. divergence

@pytest.mark.parametrize("playback", ["fast", "fmpy"])
def test_unstable_solver_step_stops_with_divergence_error(euler_path, playback, random_drive):
    drive = random_drive[:1000] / 1500.0
    with FmuRig(euler_path, playback=playback) as rig:
        assert rig.step_size == 0.01
        with pytest.raises(DivergenceError) as info:
            rig.play(drive)
        err = info.value
        assert isinstance(err, StepError) and err.status == "diverged" and err.channel == "x"
        assert f"drive row {err.step} (t = {err.time:g} s)" in str(err)
        assert err.time == pytest.approx(0.01 * err.step)
        assert "likely cause: the FMU's solver is unstable at step 0.01 s: try a smaller --step-size" in str(err)
        assert err.partial_response.shape == (err.step, 1) and np.all(np.isfinite(err.partial_response))
        assert 100 < err.step < 1000 and abs(err.value) > 1e6
    with FmuRig(euler_path, check_divergence=False) as free:   # the same rows, played without the check
        full = free.play(drive)
    np.testing.assert_array_equal(full[:err.step], err.partial_response)
    assert np.abs(full).max() > 1e10                             # it really diverges


def test_stable_step_does_not_diverge(euler_path, random_drive):
    drive = random_drive[:10000] / 1500.0
    with FmuRig(euler_path, step_size=0.001) as rig:
        y = rig.play(drive)
        assert np.abs(y).max() < 10
        np.testing.assert_array_equal(rig.play(np.ones(10000)), FmuRig(euler_path, step_size=0.001,
                                                                       check_divergence=False).play(np.ones(10000)))


def test_unstable_parameters_are_named_first(fmu2_path):
    drive = np.zeros(10000)
    drive[10:20] = 100.0
    with FmuRig(fmu2_path, outputs=["y"], start_values={"b": -3000.0, "linear": True}) as rig:
        with pytest.raises(DivergenceError, match=r"likely cause: the plant is unstable with the parameters given "
                                                  r"\(start values \{'b': -3000.0, 'linear': True\}\); otherwise the "
                                                  r"FMU's solver is unstable at step 0.001 s"):
            rig.play(drive)


@pytest.mark.parametrize("drive_kind", ["step", "late step", "random"])
def test_high_gain_sane_plants_are_not_stopped(euler_path, nosave_path, random_drive, drive_kind):
    """Gains of 1e7 and 1e8 output units per drive unit (beyond the 1e6 magnitude limit) still play."""
    n = 20000
    drive = {"step": np.ones(n), "late step": np.r_[np.zeros(5000), np.ones(n - 5000)],
             "random": random_drive[:n] / 1500.0}[drive_kind]
    with FmuRig(euler_path, step_size=0.001, start_values={"K": 1e7}) as osc:
        assert np.abs(osc.play(drive)).max() > 1e6
    with FmuRig(nosave_path, step_size=0.001, start_values={"R_th": 1e8, "C_th": 5e-9}) as lag:   # tau 0.5 s
        assert np.abs(lag.play(drive)).max() > 1e7


def test_divergence_check_changes_no_value(fmu2_path, fmu3_path, random_drive):
    for path in (fmu2_path, fmu3_path):
        with FmuRig(path, outputs=["y", "v", "a"]) as on, \
                FmuRig(path, outputs=["y", "v", "a"], check_divergence=False) as off:
            np.testing.assert_array_equal(on.play(random_drive), off.play(random_drive))


def test_divergence_rule_unit():
    from dfid_fmi.rig.divergence import DivergenceMonitor

    def first_hit(y, u, nominal=1.0):
        mon = DivergenceMonitor([nominal])
        out, drive = np.asarray(y, float)[:, None], np.asarray(u, float)[:, None]
        return next((k for k in range(len(out)) if mon.check(out, drive, k) >= 0), None)

    k = np.arange(400)
    passes = int(np.argmax(1.05 ** k - 1 > 1e6 * (1 + 1)))     # exponential: as soon as 1e6 x (scale 1 + drive 1)
    assert first_hit(1.05 ** k, np.ones(400)) == passes == 298   # is passed (grown 3900-fold since row 128)
    assert first_hit(1e3 * k ** 3.0, np.ones(400)) is None         # polynomial growth (to 6e10): never
    assert first_hit(np.r_[np.zeros(200), 1e9 * np.ones(200)], np.r_[np.zeros(199), np.ones(201)]) is None
    assert first_hit(np.r_[0, 1, np.nan], [0, 0, 0]) == 2
    assert first_hit(1.05 ** k, np.zeros(400)) is not None          # no drive at all: growth alone counts


# ------------------------------------------------------------------------------ 5. unsafe archives

@pytest.mark.parametrize("mode, what", [(stat.S_IFLNK | 0o777, "symbolic link"),
                                        (stat.S_IFCHR | 0o666, "character device"),
                                        (stat.S_IFBLK | 0o660, "block device"),
                                        (stat.S_IFIFO | 0o644, "FIFO")])
def test_special_zip_entries_are_refused(rewrite_fmu, tmp_path, fmu2_path, mode, what):
    info = zipfile.ZipInfo("binaries")
    info.create_system = 3
    info.external_attr = mode << 16
    evil = rewrite_fmu(fmu2_path, tmp_path / "evil.fmu", extra={info: "/usr/lib"})
    with pytest.raises(FmuLoadError, match=rf"evil.fmu is unsafe: the zip entry 'binaries' is a {what}"):
        FmuRig(evil)
    with pytest.raises(FmuLoadError, match="'binaries'"):
        dfid_fmi.fmu_info(evil)


def test_symlinked_binaries_folder_is_refused_before_extraction(rewrite_fmu, tmp_path, fmu2_path):
    link = zipfile.ZipInfo("resources/lib")
    link.create_system = 3
    link.external_attr = (stat.S_IFLNK | 0o777) << 16
    evil = rewrite_fmu(fmu2_path, tmp_path / "link.fmu", extra={link: "/etc", "resources/lib/passwd": "x"})
    with pytest.raises(FmuLoadError, match=r"the zip entry 'resources/lib' is a symbolic link"):
        FmuRig(evil)
    absolute = rewrite_fmu(fmu2_path, tmp_path / "abs.fmu", extra={"/etc/dfid_evil": "x"})
    with pytest.raises(FmuLoadError, match=r"the zip entry '/etc/dfid_evil' would be extracted outside"):
        FmuRig(absolute)


# ------------------------------------------------------------------------------ 6. no inputs

def _without_inputs(md):
    return md.replace('name="F" valueReference="1" causality="input" variability="continuous"',
                      'name="F" valueReference="1" causality="parameter" variability="tunable" initial="exact"')


def test_fmu_without_inputs_plays(rewrite_fmu, tmp_path, fmu2_path):
    path = rewrite_fmu(fmu2_path, tmp_path / "noinput.fmu", edit_md=_without_inputs)
    start = {"v_start": 0.2}
    with FmuRig(path, start_values=start) as rig, FmuRig(fmu2_path, start_values=start) as ref:
        assert rig.inputs == () and rig.outputs == ("y", "v", "a")
        free = rig.play(n_samples=3000)
        assert free.shape == (3000, 3)
        np.testing.assert_array_equal(rig.play(np.zeros((3000, 0))), free)
        np.testing.assert_array_equal(free, ref.play(np.zeros(3000)))
        assert free[0, 1] == 0.2 and abs(free[-1, 1]) < 1e-3
        with pytest.raises(DriveError, match=r"no inputs: pass a drive of shape \(K, 0\), or play\(n_samples=K\)"):
            rig.play(np.zeros(10))
        with pytest.raises(DriveError, match="n_samples must be a whole number"):
            rig.play(n_samples=0)
    with FmuRig(fmu2_path, inputs=[]) as none:
        assert none.inputs == () and none.play(n_samples=5).shape == (5, 3)
    with FmuRig(fmu2_path) as with_inputs:
        with pytest.raises(DriveError, match=r"this rig has inputs \['F'\]: pass a drive of shape \(K, 1\)"):
            with_inputs.play(n_samples=10)
        with pytest.raises(DriveError, match="either a drive or n_samples"):
            with_inputs.play(np.zeros(3), n_samples=3)


# ------------------------------------------------------------------------------ no saved state

def test_nosave_fmu_is_reinitialized_and_exact(nosave_path):
    h = 0.01
    drive = np.r_[np.zeros(10), np.full(300, 5.0), np.zeros(200)]
    with FmuRig(nosave_path, step_size=h) as rig:
        assert rig._state is None
        first = rig.play(drive)
        rig.play(np.full(50, 100.0))
        np.testing.assert_array_equal(rig.play(drive), first)
    ref = _zoh(np.array([[-2.0]]), np.array([[4.0]]), np.array([[1.0]]), drive[:, None], h)  # tau 0.5 s, gain 2
    assert np.max(np.abs(first - ref)) < 1e-12 * np.abs(ref).max()


# ------------------------------------------------------------------------------ 7. fmu info

def test_fmu_info_shows_shapes_types_kinds_and_steps(statespace_path, float32_path, me3_path, nosave_path):
    ss = dfid_fmi.fmu_info(statespace_path)
    rows = {v["name"]: v for v in ss.variables}
    assert rows["A"]["shape"] == "4x4 (n x n)" and rows["u"]["shape"] == "2" and rows["n"]["shape"] == ""
    assert ss.structural_parameters == [dict(name="n", type="UInt64", start="4", sizes=["A", "B", "C", "x_start", "x"])]
    text = str(ss)
    assert "structural parameter  n = 4 (UInt64; sizes A, B, C, x_start, x)" in text and "4x4 (n x n)" in text
    assert "default step     0.001 s" in text
    f32 = {v["name"]: v["type"] for v in dfid_fmi.fmu_info(float32_path).variables}
    assert (f32["u"], f32["gear"], f32["enable"], f32["w_sensor"]) == ("Float32", "Int32", "Boolean", "Float32")
    me = dfid_fmi.fmu_info(me3_path)
    assert me.kinds == ["model exchange"] and me.event_indicators == 0
    assert me.interfaces["model exchange"]["canGetAndSetFMUstate"] is True
    assert "model exchange   modelIdentifier=Suspension3ME, canGetAndSetFMUstate=True" in str(me)
    assert "event indicators 0" in str(me)
    ns = dfid_fmi.fmu_info(nosave_path)
    assert ns.default_step is None and "default step     none: pass --step-size SECONDS" in str(ns)
    assert ns.interfaces["co-simulation"]["canGetAndSetFMUstate"] is False
