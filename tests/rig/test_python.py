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
