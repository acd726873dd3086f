"""PythonRig: the native stand-in with the FMU's interface."""

import numpy as np
import pytest

from dfid_fmi import DriveError, PythonRig, StepError, VariableError


def test_interface_mirrors_the_fmu():
    rig = PythonRig("suspension")
    assert rig.inputs == ("F",) and rig.outputs == ("y", "v", "a") and rig.step_size == 0.001
    assert PythonRig(outputs=["y"]).play(np.zeros(10)).shape == (10, 1)


def test_zero_drive_and_repeatability(random_drive):
    rig = PythonRig(outputs=["y"])
    np.testing.assert_array_equal(rig.play(np.zeros(1000))[:, 0], -0.05)
    np.testing.assert_array_equal(rig.play(random_drive), rig.play(random_drive))


def test_parameters_by_fmu_names(random_drive):
    lin = PythonRig(outputs=["y"], start_values={"linear": True}).play(4 * random_drive)
    nl = PythonRig(outputs=["y"]).play(4 * random_drive)
    assert np.max(np.abs(lin - nl)) > 1e-3
    with pytest.raises(VariableError, match="no parameter named 'k'.*'c1'"):
        PythonRig(start_values={"k": 1.0})
    with pytest.raises(VariableError, match="no output named 'x'"):
        PythonRig(outputs=["x"])
    with pytest.raises(VariableError, match="linear"):
        PythonRig(start_values={"linear": "maybe"})


def test_failure_and_bad_drive():
    rig = PythonRig(outputs=["y"])
    drive = np.zeros(100)
    drive[40:] = 1e12 * np.sign(np.sin(np.arange(60) * 0.3) + 0.1)
    with pytest.raises(StepError, match=r"failed at drive row \d+ \(t = 0\.0\d+ s\).*non-finite") as info:
        rig.play(drive)
    k = info.value.step
    assert 40 <= k < 100
    assert info.value.partial_response.shape == (k + 1, 1)
    with pytest.raises(DriveError):
        rig.play(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="unknown Python plant"):
        PythonRig("halfcar")


def test_bad_options_raise_config_errors():
    from dfid_fmi import DfidConfigError

    with pytest.raises(DfidConfigError, match="unknown Python plant 'halfcar'.*suspension"):
        PythonRig("halfcar")
    with pytest.raises(DfidConfigError, match="step_size must be a positive number"):
        PythonRig(step_size=0.0)
    with pytest.raises(DfidConfigError, match="start_time must be a number"):
        PythonRig(start_time="later")


@pytest.mark.slow
def test_bump_stop_plant_plays():
    rig = PythonRig("bump-stop")
    assert rig.outputs == ("y",)
    np.testing.assert_array_equal(rig.play(np.zeros(100))[:, 0], -0.05)   # operating point
    resp = rig.play(np.full(2000, -400.0))[:, 0]
    assert resp.min() < -0.05 and np.all(np.isfinite(resp))
    np.testing.assert_array_equal(rig.play(np.full(2000, -400.0))[:, 0], resp)   # repeatable


def test_select_channels_is_the_shared_name_check():
    from dfid_fmi.rig.base import select_channels

    where = "plant P"
    assert select_channels(None, ["a", "b"], "output", where) == ("a", "b")
    assert select_channels("b", ["a", "b"], "output", where) == ("b",)
    assert select_channels(["b", "a"], ["a", "b"], "output", where) == ("b", "a")
    with pytest.raises(VariableError, match=r"plant P has no output named 'x'.*\['a', 'b'\]; inputs: \['u'\]"):
        select_channels(["x"], ["a", "b"], "output", where, {"input": ["u"]})
    with pytest.raises(VariableError, match="duplicate output names"):
        select_channels(["a", "a"], ["a", "b"], "output", where)
    with pytest.raises(VariableError, match="at least one input"):
        select_channels([], ["u"], "input", where)
    with pytest.raises(VariableError, match="declares no inputs"):
        select_channels(None, [], "input", where)


def test_noisy_rig_adds_seeded_noise_through_the_public_play(random_drive):
    from dfid_fmi import DfidConfigError
    from dfid_fmi.rig import NoisyRig

    clean_rig = PythonRig(outputs=["y", "a"])
    clean = clean_rig.play(random_drive)
    ref = np.sqrt(np.mean((clean - clean.mean(axis=0)) ** 2, axis=0))
    noisy = NoisyRig(clean_rig, snr_db=40.0, seed=5)
    first, second = noisy.play(random_drive), noisy.play(random_drive)
    expected = clean + np.random.default_rng([5, 0]).standard_normal(clean.shape) * (ref * 10.0 ** (-40.0 / 20.0))
    np.testing.assert_array_equal(first, expected)
    np.testing.assert_array_equal(noisy.reference_rms, ref)
    assert not np.array_equal(first, second)                 # a new draw every play
    np.testing.assert_array_equal(NoisyRig(clean_rig, 40.0, seed=5).play(random_drive), first)
    with pytest.raises(DriveError):                           # the wrapped rig checks the drive too
        noisy.rig.play(np.zeros((3, 2)))
    with pytest.raises(DfidConfigError, match="snr_db"):
        NoisyRig(clean_rig, snr_db="loud")
