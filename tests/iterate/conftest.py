import pytest

from dfid_fmi import PythonRig
from dfid_fmi.identify import linearize_suspension
from dfid_fmi.targets import filtered_noise_target


@pytest.fixture(scope="session")
def linear_rig():
    return PythonRig("suspension", outputs=["y"], start_values={"linear": True})


@pytest.fixture(scope="session")
def nonlinear_rig():
    return PythonRig("suspension", outputs=["y"])


@pytest.fixture(scope="session")
def model():
    """The linear model of the suspension (python-control), as the laws' Ĝ."""
    return linearize_suspension(step_size=0.001, n_taps=1000)


@pytest.fixture(scope="session")
def target():
    """8 s of displacement around y_B with most energy below 4 Hz."""
    return filtered_noise_target(8.0, 0.001, cutoff_hz=4.0, rms=0.01, seed=3)
