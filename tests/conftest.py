import os

if os.environ.get("PYTEST_XDIST_WORKER"):        # one process per core already: no BLAS/OpenMP threads on top
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

from pathlib import Path

import numpy as np
import pytest

import dfid_fmi

#: the test files that take longest (``--durations``), longest first: with ``--dist loadfile`` a worker takes a
#: whole file, so a long file last in the order would run alone at the end while the other worker idles (the
#: order holds with ``--no-loadscope-reorder``, pyproject's addopts: xdist would otherwise sort files by their
#: number of tests)
HEAVY_FIRST = ("iterate/test_lure_model.py", "identify/test_lure.py", "test_resume.py", "test_campaign.py",
               "test_battery.py", "test_acceptance.py", "test_paper.py", "test_report.py", "test_runfolder.py",
               "test_lock_and_digests.py", "identify/test_auto.py", "test_campaign_dask.py",
               "test_rig_command_faults.py", "test_external.py")


def pytest_collection_modifyitems(config, items):
    """The files of :data:`HEAVY_FIRST` first, in that order; the others after them, as collected."""
    here = Path(__file__).parent
    rank = {here / name: i for i, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(Path(item.path), len(rank)))          # stable: a file's own order kept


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

