import os

if os.environ.get("PYTEST_XDIST_WORKER"):        # one process per core already: no BLAS/OpenMP threads on top
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import numpy as np
import pytest

import dfid_fmi


@pytest.fixture(scope="session")
def fmu2_path():
    """The bundled FMI 2.0 suspension FMU (built when missing)."""
    return dfid_fmi.bundled_fmu("suspension", 2)


@pytest.fixture(scope="session")
def fmu3_path():
    """The bundled FMI 3.0 suspension FMU (built when missing)."""
    return dfid_fmi.bundled_fmu("suspension", 3)


@pytest.fixture(scope="session")
def random_drive():
    """25 s of 1 kHz band-limited force (N), a few hundred newtons rms up to ~20 Hz."""
    from scipy import signal

    rng = np.random.default_rng(1234)
    white = rng.normal(size=25_000)
    b, a = signal.butter(4, 20.0, fs=1000.0)
    return 1500.0 * signal.lfilter(b, a, white) / 0.2
