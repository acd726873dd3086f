"""FIR recovery, H1 against python-control, linearization, model objects."""

import warnings

import control
import numpy as np
import pytest

from dfid_fmi import FmuRig, PythonRig
from dfid_fmi.identify import (CoherenceWarning, ExcitationError, LinearModel, band_limited_noise, estimate_frf,
                               identify, linearize_suspension, lms_fir, ls_fir, numeric_linearization,
                               suspension_state_space)

H = 0.001
Q = 1000


@pytest.fixture(scope="module")
def linear_rig(fmu2_path):
    with FmuRig(fmu2_path, inputs=["F"], outputs=["y"], start_values={"linear": True}) as rig:
        yield rig


@pytest.fixture(scope="module")
def true_taps():
    return linearize_suspension(step_size=H, n_taps=Q).siso_taps


@pytest.fixture(scope="module")
def wideband(linear_rig):
    u = band_limited_noise(20, H, (0, 400), rms=2500.0, seed=11, tail_s=Q * H)
    y = linear_rig.play(u) - linear_rig.play(np.zeros_like(u))
    return u, y


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def test_ls_fir_recovers_known_fir(wideband, true_taps):
    u, y = wideband
    taps = ls_fir(u, y, n_taps=Q)[:, 0, 0]
    # the ridge (1e-4) and the truncated tail of the 1000-tap FIR bound the accuracy
    assert _rel(taps, true_taps) < 3e-3


def test_ls_fir_stays_sane_outside_a_narrow_band(linear_rig, true_taps):
    u = band_limited_noise(20, H, (0, 40), rms=2500.0, seed=11, tail_s=Q * H)
    y = linear_rig.play(u) - linear_rig.play(np.zeros_like(u))
    assert _rel(ls_fir(u, y, n_taps=Q)[:, 0, 0], true_taps) < 5e-2
    assert _rel(ls_fir(u, y, n_taps=Q, ridge=1e-10)[:, 0, 0], true_taps) > 1.0  # why the ridge is there


def _lagged(u, n_taps):
    """The regression matrix [u_a[k - q]] (K, M·Q) of a FIR bank, written out."""
    k = u.shape[0]
    return np.column_stack([np.concatenate([np.zeros(q), u[:k - q, a]]) for a in range(u.shape[1])
                            for q in range(n_taps)])


@pytest.mark.parametrize("ridge", [1e-4, 1e-12])
def test_several_inputs_solve_the_written_out_least_squares(ridge):
    """ls_fir's block Levinson solve against the normal equations of the written-out regression; at ridge 1e-12
    on nearly collinear inputs the recursion alone leaves a residual of ~1e4, the Cholesky fallback ~1e-4."""
    from scipy import signal

    rng = np.random.default_rng(5)
    n_taps, k = 120, 6000
    u = signal.lfilter([1.0], [1.0, -0.9], rng.normal(size=(k, 3)), axis=0)
    u[:, 1] = u[:, 0] + (1e-6 if ridge < 1e-8 else 0.7) * u[:, 1]
    u[-n_taps:] = 0.0                                   # a silent tail: the correlations are the exact normal matrix
    y = rng.normal(size=(k, 2))
    phi = _lagged(u, n_taps)
    normal = phi.T @ phi + ridge * np.mean(np.sum(u ** 2, axis=0)) * np.eye(phi.shape[1])
    taps = ls_fir(u, y, n_taps=n_taps, ridge=ridge)
    assert taps.shape == (n_taps, 2, 3)
    w = np.transpose(taps, (2, 0, 1)).reshape(-1, 2)               # (M·Q, P), the regression's column order
    residual = np.linalg.norm(normal @ w - phi.T @ y) / np.linalg.norm(phi.T @ y)
    if ridge >= 1e-8:
        assert residual < 1e-10 and _rel(w, np.linalg.solve(normal, phi.T @ y)) < 1e-10, residual
    else:
        assert residual < 1e-2, residual


def test_lms_fir_recovers_known_fir(wideband, true_taps):
    u, y = wideband
    taps, curve = lms_fir(u, y, n_taps=Q, epochs=15)
    assert taps.shape == (Q, 1, 1) and curve.shape == (15, 1)
    assert _rel(taps[:, 0, 0], true_taps) < 2e-2
    assert curve[-1, 0] < curve[0, 0] - 10  # it learned


def test_h1_matches_python_control_in_band(linear_rig):
    u = band_limited_noise(60, H, (0, 40), rms=2500.0, seed=2)
    y = linear_rig.play(u) - linear_rig.play(np.zeros_like(u))
    f, h, coh = estimate_frf(u, y, 1 / H, nperseg=8192)
    sysd = control.c2d(suspension_state_space(), H, method="zoh")
    band = (f >= 0.5) & (f <= 35.0)
    ref = np.asarray(control.frequency_response(sysd, 2 * np.pi * f[band]).complex).reshape(-1)
    mag_err = np.abs(np.abs(h[band, 0]) / np.abs(ref) - 1)
    phase_err = np.degrees(np.abs(np.angle(h[band, 0] / ref)))
    # within 3 % in magnitude: the Hann window's bias at 0.12 Hz resolution peaks (2 %) near
    # the 2.5 Hz resonance
    assert mag_err.max() < 0.03, mag_err.max()
    assert phase_err.max() < 2.5, phase_err.max()   # and 2.5 degrees in phase (same bias)
    assert coh[band, 0].min() > 0.99


def test_linearized_fir_matches_measured_pulse_response(linear_rig, true_taps):
    measured = numeric_linearization(linear_rig, n_taps=Q, amplitude=10.0)
    assert measured.operating_point[0] == pytest.approx(-0.05)
    assert measured.siso_taps[0] == 0.0  # displacement has no feedthrough (sample convention)
    assert _rel(measured.siso_taps, true_taps) < 1e-8


def test_numeric_linearization_cancels_even_nonlinearity(fmu2_path, true_taps):
    with FmuRig(fmu2_path, outputs=["y"]) as nonlinear:
        model = numeric_linearization(nonlinear, n_taps=Q, amplitude=50.0)
    assert _rel(model.siso_taps, true_taps) < 1e-4


def test_identify_lms_on_fmu_and_quality(linear_rig):
    model = identify(linear_rig, "lms", rms=2500.0, duration_s=20, n_taps=Q, epochs=10, seed=4)
    assert model.method == "lms" and model.learning_curve_db.shape == (10,)
    assert model.quality["identification"] < -45 and model.quality["fresh"] < -45
    assert model.info["rms"] == 2500.0 and model.info["band_hz"] == [0.0, 40.0]


def test_nonlinear_plant_floor(fmu2_path):
    """On the cubic plant the linear model's NEE has a floor set by the nonlinearity."""
    with FmuRig(fmu2_path, outputs=["y"]) as rig:
        ls = identify(rig, "ls", rms=2500.0, duration_s=20, n_taps=Q, seed=4)
        small = identify(rig, "ls", rms=250.0, duration_s=20, n_taps=Q, seed=4)
    assert -25 < ls.quality["fresh"] < -8
    assert small.quality["fresh"] < ls.quality["fresh"] - 15  # smaller excursions: more linear


def test_coherence_warning_names_the_band(linear_rig):
    u = band_limited_noise(20, H, (0, 40), rms=2500.0, seed=5)
    with pytest.warns(CoherenceWarning, match=r"below 0\.75 inside the excited band 0–500 Hz at 4\d\.\d\d–"):
        identify(linear_rig, "h1", excitation=u, n_taps=Q, nperseg=4096)


def test_no_warning_when_coherent(linear_rig):
    with warnings.catch_warnings():
        warnings.simplefilter("error", CoherenceWarning)
        model = identify(linear_rig, "h1", rms=2500.0, duration_s=30, n_taps=Q, validate=False)
    assert model.coherence.shape == model.frf.shape


def test_too_large_excitation_names_the_rms():
    rig = PythonRig(outputs=["y"])
    with pytest.raises(ExcitationError, match=r"rms 1e\+13 per input \['F'\]\) made the rig fail at row \d+ "
                                              r"\(t = [0-9.e+-]+ s\): .*Lower the rms\."):
        identify(rig, "ls", rms=1e13, duration_s=2, n_taps=100)


def test_more_taps_than_data(linear_rig):
    with pytest.raises(ValueError, match="larger than the data"):
        identify(linear_rig, "ls", excitation=np.ones(500), n_taps=1000)
    with pytest.raises(ValueError, match="larger than the data"):
        ls_fir(np.ones(50), np.ones(50), n_taps=60)
    with pytest.raises(ValueError, match="rms"):
        identify(linear_rig, "lms")
    with pytest.raises(ValueError, match="unknown identification method"):
        identify(linear_rig, "magic", rms=1.0)


@pytest.mark.parametrize("method", ["lms", "h1"])
def test_save_load_round_trip(tmp_path, linear_rig, method):
    model = identify(linear_rig, method, rms=2500.0, duration_s=10, n_taps=500, epochs=3, nperseg=2048)
    path = model.save(tmp_path / "model.npz")
    back = LinearModel.load(path)
    for attr in ("taps", "operating_point", "frequencies_hz", "frf", "coherence", "learning_curve_db"):
        a, b = getattr(model, attr), getattr(back, attr)
        if a is None:
            assert b is None
        else:
            np.testing.assert_array_equal(a, b)
    assert (back.step_size, back.inputs, back.outputs, back.method) == \
           (model.step_size, model.inputs, model.outputs, model.method)
    assert back.quality == model.quality and back.info == model.info


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        LinearModel.load(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros(3))
    with pytest.raises(ValueError, match="is not a saved model"):
        LinearModel.load(bad)


def test_model_views(true_taps):
    model = LinearModel(taps=true_taps, step_size=H, inputs=("F",), outputs=("y",), method="x")
    frd = model.to_frd()
    f0 = 2.0
    i = int(np.argmin(np.abs(model.frequencies_hz - f0)))
    resp = np.asarray(frd(2 * np.pi * model.frequencies_hz[i] * 1j)).reshape(-1)[0] \
        if False else frd.eval(2 * np.pi * model.frequencies_hz[i])
    np.testing.assert_allclose(complex(np.asarray(resp).reshape(-1)[0]), model.frf[i, 0, 0], rtol=1e-9)
    df = model.to_pandas()
    assert list(df.columns) == ["y/F"] and df.index.name == "time" and len(df) == Q
    assert "y/F magnitude" in model.to_pandas("frf").columns
    import matplotlib
    matplotlib.use("Agg")
    fig = model.plot()
    assert len(fig.axes) == 3
