"""The (Q, P, M) taps contract of every FIR kernel, the public helpers, and the error types."""

import re
import warnings

import numpy as np
import pytest

from dfid_fmi import DfidConfigError, PythonRig, StepError
from dfid_fmi.identify import (METHODS, CoherenceWarning, ExcitationError, band_limited_noise, estimate_frf,
                               estimate_frf_mimo, fade_and_scale, frf_to_fir, identify, linearize_suspension,
                               lms_fir, ls_fir, ls_fir_records, nlms_epoch, numeric_linearization)
from dfid_fmi.identify.narx import fit_narx
from dfid_fmi.rig.python_plants import linear_plant

H = 0.001
K, Q = 4000, 40


def _record(m_n, p_n, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((K, m_n))
    g = rng.standard_normal((Q // 2, p_n, m_n))
    y = np.zeros((K, p_n))
    for p in range(p_n):
        for m in range(m_n):
            y[:, p] += np.convolve(u[:, m], g[:, p, m])[:K]
    return u, y


def _frf(m_n, p_n):
    u, y = _record(m_n, p_n)
    if m_n == 1:
        return estimate_frf(u, y, 1 / H, nperseg=256)[:2]
    return estimate_frf_mimo(u, y, 1 / H, nperseg=256)[:2]


KERNELS = {
    "lms_fir": lambda u, y: lms_fir(u, y, n_taps=Q, epochs=3)[0],
    "ls_fir": lambda u, y: ls_fir(u, y, n_taps=Q),
    "ls_fir_records": lambda u, y: ls_fir_records([(u[:K // 2], y[:K // 2]), (u[K // 2:], y[K // 2:])], Q),
    "frf_to_fir": lambda u, y: frf_to_fir(*_frf(u.shape[1], y.shape[1]), Q, 1 / H),
}
MIMO_KERNELS = ("lms_fir", "ls_fir", "frf_to_fir")   # ls_fir_records is single-input


@pytest.mark.parametrize("kernel", sorted(KERNELS))
@pytest.mark.parametrize("p_n", [1, 2])
def test_siso_taps_are_q_p_1(kernel, p_n):
    u, y = _record(1, p_n)
    taps = KERNELS[kernel](u, y)
    assert taps.shape == (Q, p_n, 1)
    if kernel != "frf_to_fir":
        # a 1-D drive (and, for one output, a 1-D response) gives the same (Q, P, 1) taps
        y1 = y[:, 0] if p_n == 1 else y
        np.testing.assert_array_equal(KERNELS[kernel](u[:, 0], y1), taps)


@pytest.mark.parametrize("kernel", MIMO_KERNELS)
@pytest.mark.parametrize("p_n", [1, 3])
def test_mimo_taps_are_q_p_m(kernel, p_n):
    u, y = _record(2, p_n)
    assert KERNELS[kernel](u, y).shape == (Q, p_n, 2)


@pytest.mark.parametrize("m_n, p_n", [(1, 1), (1, 2), (2, 1), (2, 3)])
def test_lms_learning_curve_is_epochs_by_p(m_n, p_n):
    u, y = _record(m_n, p_n)
    taps, curve = lms_fir(u, y, n_taps=Q, epochs=4)
    assert taps.shape == (Q, p_n, m_n) and curve.shape == (4, p_n)


def test_frf_to_fir_reads_1d_and_2d_frfs_as_one_input():
    f, h = _frf(1, 2)
    assert frf_to_fir(f, h[:, 0], Q, 1 / H).shape == (Q, 1, 1)
    np.testing.assert_array_equal(frf_to_fir(f, h, Q, 1 / H), frf_to_fir(f, h[:, :, None], Q, 1 / H))


def test_ls_fir_records_rejects_multi_input_records():
    u, y = _record(2, 1)
    with pytest.raises(DfidConfigError, match="one-column drive") as info:
        ls_fir_records([(u, y)], Q)
    assert info.value.field == "records"


def test_linearizations_and_identify_give_q_p_m():
    assert linearize_suspension(step_size=H, n_taps=Q).taps.shape == (Q, 1, 1)
    rig = PythonRig("suspension", outputs=["y"])
    assert numeric_linearization(rig, n_taps=Q, amplitude=1.0).taps.shape == (Q, 1, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for method in METHODS:
            model = identify(rig, method, rms=2500.0, duration_s=3, n_taps=Q, epochs=2, nperseg=1024,
                             validate=False)
            assert model.taps.shape == (Q, 1, 1), method


def test_nlms_epoch_is_the_lms_kernel():
    u, y = _record(1, 1)
    w = np.zeros(Q)
    energy = nlms_epoch(u[:, 0].copy(), y[:, 0].copy(), w, 0.5, 1e-3)
    assert energy > 0 and np.any(w)
    w2 = np.zeros(Q)
    assert nlms_epoch(u[:, 0].copy(), y[:, 0].copy(), w2, 0.5, 1e-3) == energy   # deterministic
    np.testing.assert_array_equal(w, w2)


def test_fade_and_scale():
    x = np.ones((1000, 2))
    out = fade_and_scale(x, 3.0, H, fade_s=0.1, tail_s=0.05)
    assert np.all(x == 1.0)                                # the input is not modified
    assert out.shape == (1050, 2) and np.all(out[1000:] == 0)
    assert out[0, 0] == 0.0
    np.testing.assert_allclose(np.sqrt(np.mean(out[:1000] ** 2, axis=0)), 3.0, rtol=1e-12)
    assert fade_and_scale(np.ones(10), 1.0, H).shape == (10, 1)
    with pytest.raises(DfidConfigError, match="rms"):
        fade_and_scale(x, 0.0, H)


# --------------------------------------------------------------------------- the excitation-failure message

class _LimitedRig(PythonRig):
    """The suspension, failing (StepError) at the first drive row above ``limit`` in magnitude."""

    limit = 1000.0

    def _play(self, drive):
        over = np.nonzero(np.any(np.abs(drive) > self.limit, axis=1))[0]
        if over.size:
            k = int(over[0])
            raise StepError(f"force {np.max(np.abs(drive[k])):.0f} N above the actuator limit", step=k,
                            time=k * self.step_size, status="limit")
        return super()._play(drive)


def test_excitation_failure_names_row_time_and_cause_for_a_scalar_rms():
    rig = _LimitedRig("suspension", outputs=["y"])
    with pytest.raises(ExcitationError) as info:
        identify(rig, "ls", rms=2500.0, duration_s=2, n_taps=100)
    msg = str(info.value)
    assert "rms 2500 per input ['F']" in msg
    where = re.search(r"made the rig fail at row (\d+) \(t = ([0-9.e+-]+) s\)", msg)
    assert where, f"the message lost the row and time: {msg!r}"
    assert int(where.group(1)) == info.value.__cause__.step
    assert float(where.group(2)) == pytest.approx(info.value.__cause__.time)
    assert "above the actuator limit" in msg and msg.endswith("Lower the rms.")


def test_excitation_failure_names_row_time_and_cause_for_rms_per_input():
    plant = linear_plant([[0, 1], [-100, -2]], [[0, 0], [1, 1]], [[1, 0]], step_size=H)

    class Limited2(_LimitedRig):
        pass

    rig = Limited2(plant)
    with pytest.raises(ExcitationError, match=r"rms \[2000\.0, 10\.0\] for inputs \['u1', 'u2'\]\) made the rig "
                                              r"fail at row \d+ \(t = .* s\): force .* Lower the rms\."):
        identify(rig, "ls", rms=[2000.0, 10.0], duration_s=2, n_taps=100)


# --------------------------------------------------------------------------- user-input errors

@pytest.fixture(scope="module")
def rig():
    return PythonRig("suspension", outputs=["y"])


@pytest.mark.parametrize("kwargs, field, match", [
    (dict(method="magic", rms=1.0), "method", "unknown identification method 'magic'"),
    (dict(method=3, rms=1.0), "method", "unknown identification method"),
    (dict(method="ls"), "rms", "pass rms"),
    (dict(method="ls", rms=-1.0), "rms", "rms must be positive"),
    (dict(method="ls", rms=[1.0, 2.0]), "rms", "one per input"),
    (dict(method="ls", rms=1.0, band_hz=(40, 10)), "band_hz", "low < high"),
    (dict(method="ls", rms=1.0, band_hz=(0, 900)), "band_hz", "Nyquist"),
    (dict(method="ls", rms=1.0, duration_s=0.0), "duration_s", "duration_s"),
    (dict(method="ls", rms=1.0, duration_s=0.5, tail_s=0.0, n_taps=5000), "n_taps", "larger than the data"),
    (dict(method="ls", excitation=np.ones((100, 2))), "excitation", "inputs"),
    (dict(method="ls", excitation=np.ones(3000), n_taps=50, fresh_excitation=np.ones((100, 2))), "fresh_excitation",
     r"fresh_excitation has shape \(100, 2\) but the rig has inputs \['F'\]"),
    (dict(method="lms", rms=1.0, duration_s=1, n_taps=50, mu_n=3.0), "mu_n", "mu_n"),
    (dict(method="lms", rms=1.0, duration_s=1, n_taps=50, epochs=0), "epochs", "epochs"),
    (dict(method="h1", rms=1.0, duration_s=1, n_taps=50, nperseg=10**6), "nperseg", "nperseg"),
    (dict(method="linearize", n_taps=1), "n_taps", "n_taps"),
])
def test_identify_setting_errors_are_config_errors(rig, kwargs, field, match):
    with pytest.raises(DfidConfigError, match=match) as info:
        identify(rig, **kwargs)
    assert info.value.field == field
    assert isinstance(info.value, ValueError)   # pytest.raises(ValueError) keeps working


def test_h2_on_a_mimo_rig_names_the_method():
    plant = linear_plant([[0, 1], [-100, -2]], [[0, 0], [1, 1]], [[1, 0]], step_size=H)
    with pytest.raises(DfidConfigError, match="single-input only") as info:
        identify(PythonRig(plant), "h2", rms=1.0)
    assert info.value.field == "method"


@pytest.mark.parametrize("call, field", [
    (lambda: ls_fir(np.ones(50), np.ones(50), n_taps=60), "n_taps"),
    (lambda: ls_fir(np.ones(50), np.ones(40), n_taps=10), "y"),
    (lambda: ls_fir(np.zeros(50), np.ones(50), n_taps=10), "u"),
    (lambda: ls_fir(np.full(50, np.nan), np.ones(50), n_taps=10), "u"),
    (lambda: lms_fir(np.ones(50), np.ones(50), n_taps=0), "n_taps"),
    (lambda: lms_fir(np.ones(50), np.ones(50), n_taps=10, decay_epochs=0), "decay_epochs"),
    (lambda: ls_fir_records([(np.zeros(50), np.ones(50))], 10), "records"),
    (lambda: estimate_frf(np.ones(100), np.ones(100), 1000.0, estimator="h3", nperseg=16), "estimator"),
    (lambda: estimate_frf(np.ones((100, 2)), np.ones(100), 1000.0, nperseg=16), "u"),
    (lambda: frf_to_fir(np.arange(5.0), np.ones(5), 20, 1000.0), "n_taps"),
    (lambda: band_limited_noise(1.0, H, "wide"), "band_hz"),
    (lambda: linearize_suspension(k=1.0), "k"),
    (lambda: fit_narx(np.zeros(100), np.zeros(100), H), "drive"),
    (lambda: fit_narx(np.ones(100), np.arange(100.0), H, na=-1), "na"),
])
def test_kernel_setting_errors_name_the_parameter(call, field):
    with pytest.raises(DfidConfigError) as info:
        call()
    assert info.value.field == field
    assert field in str(info.value) or field in ("u", "y", "drive", "records", "k")


def test_coherence_warning_points_at_the_caller_of_identify(rig):
    u = band_limited_noise(5, H, (0, 40), rms=2500.0, seed=5)
    with pytest.warns(CoherenceWarning) as record:
        identify(rig, "h1", excitation=u, n_taps=Q, nperseg=1024)
    assert record[0].filename == __file__
