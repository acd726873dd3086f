"""FmuRig: playback, sample convention, agreement with the stand-in and python-control, errors."""

import shutil
import zipfile

import control
import numpy as np
import pytest

from dfid_fmi import DriveError, FmuKindError, FmuLoadError, FmuRig, PythonRig, StepError, VariableError

Y_B = -0.05
K_J = 6.5e4  # dFs/dy at y_B
M, B = 200.0, 3000.0


@pytest.fixture(scope="module")
def rig2(fmu2_path):
    with FmuRig(fmu2_path, inputs=["F"], outputs=["y", "v", "a"]) as rig:
        yield rig


@pytest.fixture(scope="module")
def rig3(fmu3_path):
    with FmuRig(fmu3_path, inputs=["F"], outputs=["y", "v", "a"]) as rig:
        yield rig


def test_defaults_come_from_the_fmu(fmu2_path):
    with FmuRig(fmu2_path) as rig:
        assert rig.inputs == ("F",)
        assert rig.outputs == ("y", "v", "a")
        assert rig.step_size == pytest.approx(0.001)
        assert rig.fmi_version == "2.0"
        np.testing.assert_array_equal(rig.time(3), [0.0, 0.001, 0.002])


def test_zero_drive_keeps_operating_point(rig2, rig3):
    for rig in (rig2, rig3):
        resp = rig.play(np.zeros(5000))
        assert np.max(np.abs(resp[:, 0] - Y_B)) < 1e-12
        assert np.max(np.abs(resp[:, 1])) < 1e-12


def test_repeated_play_is_bit_identical(rig2, rig3, random_drive):
    for rig in (rig2, rig3):
        first = rig.play(random_drive)
        rig.play(np.full(300, 2000.0))  # something different in between
        second = rig.play(random_drive)
        np.testing.assert_array_equal(first, second)


@pytest.mark.slow
def test_fast_and_fmpy_playback_and_versions_agree(fmu2_path, fmu3_path, rig2, random_drive):
    ref = rig2.play(random_drive)
    for path in (fmu2_path, fmu3_path):
        with FmuRig(path, outputs=["y", "v", "a"], playback="fmpy") as slow:
            np.testing.assert_array_equal(slow.play(random_drive), ref)
    with FmuRig(fmu3_path, outputs=["y", "v", "a"]) as fast3:
        np.testing.assert_array_equal(fast3.play(random_drive), ref)


def test_matches_python_rig(rig2, random_drive):
    resp = rig2.play(random_drive)
    stand_in = PythonRig("suspension", outputs=["y", "v", "a"]).play(random_drive)
    assert np.max(np.abs(resp[:, 0] - stand_in[:, 0])) <= 1e-9
    scale = np.abs(resp).max(axis=0)
    assert np.all(np.abs(resp - stand_in).max(axis=0) <= 1e-9 * scale)


def test_sample_convention(rig2):
    """Row k: displacement at t_k depends on drive rows < k; acceleration shows row k (feedthrough)."""
    drive = np.zeros(50)
    drive[10] = 1000.0
    resp = rig2.play(drive)
    y, a = resp[:, 0], resp[:, 2]
    assert np.all(y[:11] == Y_B)           # the pulse at row 10 cannot move y before t_11
    assert y[11] > Y_B                      # ...and moves it at t_11
    assert np.all(a[:10] == 0.0)
    assert a[10] == pytest.approx(1000.0 / M)  # F/m at the instant the pulse is applied


def test_linear_variant_matches_python_control(fmu2_path, random_drive):
    h = 0.001
    with FmuRig(fmu2_path, outputs=["y"], start_values={"linear": True}) as rig:
        y = rig.play(random_drive)[:, 0]
    sys_c = control.ss([[0.0, 1.0], [-K_J / M, -B / M]], [[0.0], [1.0 / M]], [[1.0, 0.0]], [[0.0]])
    sys_d = control.c2d(sys_c, h, method="zoh")
    t = np.arange(len(random_drive)) * h
    ref = control.forced_response(sys_d, T=t, U=random_drive).outputs + Y_B
    err = np.max(np.abs(y - ref))
    assert np.std(y) > 1e-3                 # the drive really moves the plant (mm)
    assert err < 1e-9, err                  # RK4 with 2 sub-steps vs exact ZOH discretization


def test_nonlinear_differs_from_linear(fmu2_path, random_drive):
    with FmuRig(fmu2_path, outputs=["y"]) as nl, FmuRig(fmu2_path, outputs=["y"],
                                                        start_values={"linear": "true"}) as lin:
        d = 4.0 * random_drive
        assert np.max(np.abs(nl.play(d) - lin.play(d))) > 1e-3


def test_start_values_change_the_plant(fmu2_path):
    drive = np.full(3000, 500.0)
    with FmuRig(fmu2_path, outputs=["y"]) as a, FmuRig(fmu2_path, outputs=["y"],
                                                       start_values={"m": 400.0, "nSubSteps": 4}) as b:
        assert not np.allclose(a.play(drive), b.play(drive))


# ------------------------------------------------------------------------------ bad input

def test_unknown_variables_list_what_exists(fmu2_path):
    with pytest.raises(VariableError, match=r"no input named 'Force'.*\['F'\]"):
        FmuRig(fmu2_path, inputs=["Force"])
    with pytest.raises(VariableError, match=r"no output named 'z'.*'y', 'v', 'a'"):
        FmuRig(fmu2_path, outputs=["z"])
    with pytest.raises(VariableError, match="no variable named 'mass'.*'m'"):
        FmuRig(fmu2_path, start_values={"mass": 1.0})
    with pytest.raises(VariableError, match="nSubSteps"):
        FmuRig(fmu2_path, start_values={"nSubSteps": 2.5})
    with pytest.raises(VariableError, match="output"):
        FmuRig(fmu2_path, start_values={"y": 0.0})


def test_bad_drives(rig2):
    with pytest.raises(DriveError, match=r"row 3 .*'F'"):
        rig2.play([0.0, 1.0, 2.0, np.nan, 4.0])
    with pytest.raises(DriveError, match="non-finite"):
        rig2.play(np.array([0.0, np.inf]))
    with pytest.raises(DriveError, match=r"2 columns but the rig has 1 input"):
        rig2.play(np.zeros((10, 2)))
    with pytest.raises(DriveError, match="shape"):
        rig2.play(np.zeros((10, 1, 1)))
    with pytest.raises(DriveError, match="no rows"):
        rig2.play(np.zeros((0, 1)))
    with pytest.raises(DriveError, match="numeric"):
        rig2.play(["a", "b"])
    assert rig2.play(np.zeros(3)).shape == (3, 3)  # still usable


def test_missing_and_corrupt_files(tmp_path, fmu2_path):
    with pytest.raises(FmuLoadError, match="not found.*missing.fmu"):
        FmuRig(tmp_path / "missing.fmu")
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"\x00garbage" * 100)
    with pytest.raises(FmuLoadError, match="not a valid zip"):
        FmuRig(junk)
    truncated = tmp_path / "truncated.fmu"
    truncated.write_bytes(fmu2_path.read_bytes()[:2000])
    with pytest.raises(FmuLoadError, match="truncated.fmu"):
        FmuRig(truncated)
    no_md = tmp_path / "nomd.fmu"
    with zipfile.ZipFile(no_md, "w") as zf:
        zf.writestr("readme.txt", "hello")
    with pytest.raises(FmuLoadError, match="no modelDescription.xml"):
        FmuRig(no_md)


def test_zip_entries_escaping_the_folder_are_refused(tmp_path, fmu2_path, rewrite_fmu):
    evil = tmp_path / "evil.fmu"
    rewrite_fmu(fmu2_path, evil, extra={"../../escaped.txt": "boom"})
    with pytest.raises(FmuLoadError, match="outside the extraction folder"):
        FmuRig(evil)
    evil_abs = tmp_path / "evil_abs.fmu"
    rewrite_fmu(fmu2_path, evil_abs, extra={"/tmp/dfid_abs_escape.txt": "boom"})
    with pytest.raises(FmuLoadError, match="outside the extraction folder"):
        FmuRig(evil_abs)
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_kinds_that_cannot_be_played_are_refused(tmp_path, fmu2_path, fmu3_path, rewrite_fmu):
    # a model-exchange-only description over a co-simulation-only binary: the FMU itself refuses
    me = tmp_path / "me_only.fmu"

    def to_me(md):
        start = md.index("<CoSimulation")
        end = md.index("/>", start) + 2
        return md[:start] + '<ModelExchange modelIdentifier="Suspension"/>' + md[end:]

    rewrite_fmu(fmu2_path, me, edit_md=to_me)
    with pytest.raises(FmuLoadError, match="me_only.fmu cannot be loaded.*co-simulation only"):
        FmuRig(me)
    with pytest.raises(FmuKindError, match="without co-simulation.*model-exchange"):
        FmuRig(me, interface="cs")
    # FMI 1.0
    fmi1 = tmp_path / "fmi1.fmu"
    rewrite_fmu(fmu2_path, fmi1, edit_md=lambda md: md.replace('fmiVersion="2.0"', 'fmiVersion="1.0"'))
    with pytest.raises((FmuKindError, FmuLoadError), match="fmi1.fmu"):
        FmuRig(fmi1)
    # FMI 3.0 scheduled execution only
    se = tmp_path / "se_only.fmu"

    def to_se(md):
        start = md.index("<CoSimulation")
        end = md.index(">", start) + 1
        tail = "/>" if md[end - 2] == "/" else ">"
        return (md[:start] + '<ScheduledExecution modelIdentifier="Suspension3"' + tail
                + md[end:].replace("</CoSimulation>", "</ScheduledExecution>", 1))

    rewrite_fmu(fmu3_path, se, edit_md=to_se)
    with pytest.raises(FmuKindError, match="scheduled execution FMU without co-simulation or model exchange"):
        FmuRig(se)


def test_missing_platform_binary(tmp_path, fmu2_path, rewrite_fmu):
    nobin = tmp_path / "nobin.fmu"
    rewrite_fmu(fmu2_path, nobin, drop_binaries=True)
    with pytest.raises(FmuLoadError, match="no binary for this platform"):
        FmuRig(nobin)


def test_extracted_folder_works(tmp_path, fmu2_path, rig2):
    folder = tmp_path / "extracted"
    with zipfile.ZipFile(fmu2_path) as zf:
        zf.extractall(folder)
    with FmuRig(folder, outputs=["y", "v", "a"]) as rig:
        np.testing.assert_array_equal(rig.play(np.ones(100)), rig2.play(np.ones(100)))


@pytest.mark.parametrize("playback", ["fast", "fmpy"])
@pytest.mark.parametrize("which", ["fmu2_path", "fmu3_path"])
def test_failed_step_names_row_and_time_and_keeps_rows(which, playback, request, random_drive):
    path = request.getfixturevalue(which)
    drive = np.zeros(100)
    drive[40:] = 1e12 * np.sign(np.sin(np.arange(60) * 0.3) + 0.1)
    with pytest.raises(StepError) as ref:  # the stand-in fails at the same row
        PythonRig(outputs=["y"]).play(drive)
    with FmuRig(path, outputs=["y"], playback=playback) as rig:
        good = rig.play(random_drive[:500])
        with pytest.raises(StepError, match="stepping.*status error.*non-finite") as info:
            rig.play(drive)
        err = info.value
        assert 40 <= err.step < 100 and err.step == ref.value.step
        assert f"row {err.step} (t = {err.time:g} s)" in str(err)
        assert err.time == pytest.approx(0.001 * err.step) and err.status == "error"
        assert err.partial_response.shape == (err.step + 1, 1)
        assert np.all(np.isfinite(err.partial_response))
        np.testing.assert_array_equal(err.partial_response, ref.value.partial_response)
        np.testing.assert_array_equal(rig.play(random_drive[:500]), good)  # the rig recovers


def test_closed_rig(fmu2_path):
    rig = FmuRig(fmu2_path)
    rig.close()
    rig.close()
    with pytest.raises(FmuLoadError, match="closed"):
        rig.play(np.zeros(3))


def test_extraction_folder_is_removed(fmu2_path):
    rig = FmuRig(fmu2_path)
    folder = rig._tmpdir
    assert folder is not None
    rig.close()
    import os
    assert not os.path.exists(folder)


def test_copy_of_fmu_is_independent(tmp_path, fmu2_path, random_drive):
    copy = tmp_path / "copy.fmu"
    shutil.copy(fmu2_path, copy)
    with FmuRig(fmu2_path, outputs=["y"]) as a, FmuRig(copy, outputs=["y"]) as b:
        np.testing.assert_array_equal(a.play(random_drive), b.play(random_drive))


@pytest.mark.parametrize("which", ["fmu2_path", "fmu3_path"])
def test_serialized_state_round_trip(which, request, random_drive):
    """Serialize the state mid-run, deserialize it, and continue: the same samples as without."""
    import fmpy
    from fmpy import read_model_description

    path = request.getfixturevalue(which)
    md = read_model_description(str(path))
    unzip = fmpy.extract(str(path))
    if md.fmiVersion == "2.0":
        from fmpy.fmi2 import FMU2Slave as Slave
    else:
        from fmpy.fmi3 import FMU3Slave as Slave
    fmu = Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    if md.fmiVersion == "2.0":
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        get, set_, save, load, ser, deser = (fmu.getReal, fmu.setReal, fmu.getFMUstate, fmu.setFMUstate,
                                             fmu.serializeFMUstate, fmu.deSerializeFMUstate)
    else:
        fmu.enterInitializationMode(startTime=0.0)
        get, set_, save, load, ser, deser = (fmu.getFloat64, fmu.setFloat64, fmu.getFMUState, fmu.setFMUState,
                                             fmu.serializeFMUState, fmu.deserializeFMUState)
    fmu.exitInitializationMode()

    def run(k0, k1):
        out = []
        for k in range(k0, k1):
            set_([1], [random_drive[k]])
            out.append(get([2])[0])
            fmu.doStep(k * 0.001, 0.001)
        return out

    run(0, 300)
    blob = ser(save())
    ref = run(300, 600)
    load(deser(blob))
    again = run(300, 600)
    assert again == ref
    fmu.terminate()
    fmu.freeInstance()


# ------------------------------------------------------------------------------ version adapters

@pytest.mark.parametrize("which, major", [("fmu2_path", 2), ("fmu3_path", 3)])
def test_one_adapter_per_fmi_version(which, major, request):
    import fmpy

    from dfid_fmi.rig.fmu import Fmi2Adapter, Fmi3Adapter, fmi_adapter, read_fmu_description

    path = request.getfixturevalue(which)
    adapter = fmi_adapter(read_fmu_description(path), path, lambda status, message: None)
    assert type(adapter) is (Fmi2Adapter if major == 2 else Fmi3Adapter)
    assert adapter.major == major and adapter.slave is None
    assert adapter.platform == (fmpy.platform if major == 2 else fmpy.platform_tuple)
    adapter.close()  # nothing loaded: a no-op


def test_bad_options_name_the_parameter(fmu2_path):
    from dfid_fmi import DfidConfigError

    with pytest.raises(DfidConfigError, match="playback must be 'fast' or 'fmpy'.*'slow'"):
        FmuRig(fmu2_path, playback="slow")
    with pytest.raises(DfidConfigError, match="step_size must be a positive number"):
        FmuRig(fmu2_path, step_size=-0.001)
    with pytest.raises(DfidConfigError, match="step_size must be a number.*'1 ms'"):
        FmuRig(fmu2_path, step_size="1 ms")
    with pytest.raises(DfidConfigError, match="start_time"):
        FmuRig(fmu2_path, start_time="soon")
    with pytest.raises(ValueError):  # DfidConfigError is a ValueError, for callers that catch that
        FmuRig(fmu2_path, playback="slow")


def test_no_default_step_size_asks_for_one(tmp_path, fmu2_path, rewrite_fmu):
    from dfid_fmi import DfidConfigError

    nostep = tmp_path / "nostep.fmu"
    rewrite_fmu(fmu2_path, nostep, edit_md=lambda md: md.replace('stepSize="0.001"', ""))
    with pytest.raises(DfidConfigError, match="nostep.fmu declares no default step size.*step_size"):
        FmuRig(nostep)
    with FmuRig(nostep, step_size=0.001, outputs=["y"]) as rig:
        assert rig.play(np.zeros(3)).shape == (3, 1)


@pytest.mark.parametrize("which", ["fmu2_path", "fmu3_path"])
def test_fmu_without_saved_state_is_reinitialized(which, request, tmp_path, random_drive, rewrite_fmu):
    """An FMU that cannot save its state is reset and initialized again before every play."""
    path = request.getfixturevalue(which)
    nostate = tmp_path / "nostate.fmu"

    def no_state(md):
        for spelling in ("canGetAndSetFMUstate", "canGetAndSetFMUState"):
            md = md.replace(f'{spelling}="true"', f'{spelling}="false"')
        return md

    rewrite_fmu(path, nostate, edit_md=no_state)
    drive = random_drive[:2000]
    with FmuRig(path, outputs=["y", "v", "a"]) as ref, FmuRig(nostate, outputs=["y", "v", "a"]) as rig:
        assert ref._state is not None and rig._state is None   # saved state vs reset + initialize
        expected = ref.play(drive)
        np.testing.assert_array_equal(rig.play(drive), expected)
        rig.play(np.full(300, 2000.0))
        np.testing.assert_array_equal(rig.play(drive), expected)
