"""MIMO: the half-car FMU, MIMO identification, MIMO update laws, per-channel logs."""

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import dfid_fmi
from dfid_fmi import FmuRig, PythonRig
from dfid_fmi.identify import (band_limited_noise, estimate_frf_mimo, identify, linearize_suspension, lms_fir,
                               ls_fir, numeric_linearization, suspension_state_space)
from dfid_fmi.iterate import InverseFRF, PTFxLMS, pt_fxlms_batch, pt_fxlms_per_sample, run_dfid
from dfid_fmi.rig.python_plants import linear_plant
from dfid_fmi.targets import filtered_noise_target, preset_target

H = 0.001


@pytest.fixture(scope="module")
def halfcar_path():
    return dfid_fmi.bundled_fmu("halfcar")


@pytest.fixture(scope="module")
def linear_halfcar(halfcar_path):
    with FmuRig(halfcar_path, outputs=["y_front", "y_rear"], start_values={"linear": True}) as rig:
        yield rig


@pytest.fixture(scope="module")
def reference_taps(linear_halfcar):
    return numeric_linearization(linear_halfcar, n_taps=1500, amplitude=10.0).taps


def test_halfcar_fmu(halfcar_path, linear_halfcar):
    assert validate_fmu(str(halfcar_path)) == []
    with FmuRig(halfcar_path) as rig:
        assert rig.inputs == ("F_front", "F_rear")
        assert rig.outputs == ("y_front", "y_rear", "a_body", "pitch")
        rest = rig.play(np.zeros((3000, 2)))
        np.testing.assert_array_equal(rest[:, :2], -0.05)   # zero drive = the operating point
        np.testing.assert_array_equal(rest[:, 2:], 0.0)
        for j in range(2):   # each actuator moves both sensors
            d = np.zeros((3000, 2))
            d[:, j] = 1000.0 * np.sin(2 * np.pi * np.arange(3000) * H)
            y = rig.play(d)
            assert np.ptp(y[:, 0]) > 1e-4 and np.ptp(y[:, 1]) > 1e-4
            assert np.ptp(y[:, j]) > np.ptp(y[:, 1 - j])


@pytest.mark.slow
def test_mimo_fir_recovery(linear_halfcar, reference_taps):
    u = 2000.0 * band_limited_noise(20, H, (0, 400), 1.0, seed=3, n_channels=2, tail_s=1.5)
    y = linear_halfcar.play(u) - linear_halfcar.play(np.zeros_like(u))
    rel = lambda t: np.linalg.norm(t - reference_taps) / np.linalg.norm(reference_taps)  # noqa: E731
    ls = ls_fir(u, y, 1500)
    assert ls.shape == (1500, 2, 2)
    assert rel(ls) < 1e-2          # the 1500-tap truncation (0.8 % of the peak) and the ridge bound it
    lms, curve = lms_fir(u, y, 1500, epochs=6)
    assert lms.shape == (1500, 2, 2) and curve.shape == (6, 2)
    assert rel(lms) < 3e-2


def test_mimo_h1_and_coherence(linear_halfcar, reference_taps):
    u = 2000.0 * band_limited_noise(120, H, (0, 40), 1.0, seed=4, n_channels=2)
    y = linear_halfcar.play(u) - linear_halfcar.play(np.zeros_like(u))
    f, h, ordinary, multiple = estimate_frf_mimo(u, y, 1 / H, nperseg=16384)
    ref = np.fft.rfft(numeric_linearization(linear_halfcar, n_taps=16384, amplitude=10.0).taps, n=16384, axis=0)
    band = (f > 0.5) & (f < 30)
    err = np.abs(h[band] - ref[band]) / np.abs(ref[band]).max()
    # measured: 6.7 % (60 s, 8192) -> 3.4 % (120 s, 16384) -> 1.7 % (240 s): the Hann window's bias
    # at the lightly damped ~2.5 Hz pitch mode dominates, worst in the small cross terms
    assert err.max() < 0.05
    assert multiple[band].min() > 0.95                    # linear plant, all inputs together
    assert ordinary[band].max() < 1.0 and ordinary[band].min() >= 0.0


def test_identify_mimo(linear_halfcar):
    model = identify(linear_halfcar, "ls", rms=2000.0, duration_s=20, n_taps=1500)
    assert model.taps.shape == (1500, 2, 2) and model.inputs == ("F_front", "F_rear")
    assert model.quality["fresh"] < -40
    h1 = identify(linear_halfcar, "h1", rms=2000.0, duration_s=30, n_taps=1500, nperseg=4096, validate=False)
    assert h1.coherence.shape == h1.frf.shape
    assert model.to_frd().noutputs == 2


def test_mimo_per_sample_equals_batch(reference_taps):
    rng = np.random.default_rng(2)
    e = rng.standard_normal((3000, 2))
    w0 = rng.standard_normal((3000, 2))
    lit = pt_fxlms_per_sample(w0, e, reference_taps, 1e7)
    fast = w0 + 1e7 * pt_fxlms_batch(e, reference_taps)
    assert np.max(np.abs(lit - fast)) <= 1e-12 * np.max(np.abs(lit))


def test_mimo_per_sample_equals_batch_over_iterations(linear_halfcar, reference_taps):
    from dfid_fmi.identify import LinearModel

    model = LinearModel(taps=reference_taps, step_size=H, inputs=linear_halfcar.inputs,
                        outputs=linear_halfcar.outputs)
    tgt = np.hstack([filtered_noise_target(6, H, seed=1), filtered_noise_target(6, H, seed=2)])
    runs = [run_dfid(linear_halfcar, tgt, PTFxLMS(1.0, implementation=impl), model=model, max_iter=3,
                     threshold_db=-np.inf, keep_responses=True) for impl in ("per-sample", "batch")]
    for a, b in zip(runs[0].drives, runs[1].drives):
        assert np.max(np.abs(a - b)) <= 1e-12 * max(np.max(np.abs(b)), 1e-300)


def _twin_suspension():
    """Two identical, independent linear suspensions as one 2x2 plant."""
    s = suspension_state_space()
    a = np.block([[s.A, np.zeros((2, 2))], [np.zeros((2, 2)), s.A]])
    b = np.block([[s.B, np.zeros((2, 1))], [np.zeros((2, 1)), s.B]])
    c = np.block([[s.C, np.zeros((1, 2))], [np.zeros((1, 2)), s.C]])
    return linear_plant(a, b, c, offset=[-0.05, -0.05], inputs=["F1", "F2"], outputs=["y1", "y2"])


@pytest.mark.parametrize("make", [lambda: PTFxLMS(1.0), lambda: InverseFRF(0.7)], ids=["pt-fxlms", "inverse-frf"])
def test_mimo_reduces_to_siso(make):
    from dfid_fmi.identify import LinearModel

    siso_model = linearize_suspension(n_taps=1000)
    g = siso_model.siso_taps
    taps = np.zeros((1000, 2, 2))
    taps[:, 0, 0] = taps[:, 1, 1] = g
    mimo_model = LinearModel(taps=taps, step_size=H, inputs=("F1", "F2"), outputs=("y1", "y2"))
    t1, t2 = filtered_noise_target(6, H, seed=5), filtered_noise_target(6, H, seed=6)
    mimo = run_dfid(PythonRig(_twin_suspension()), np.hstack([t1, t2]), make(), model=mimo_model, max_iter=4,
                    threshold_db=-np.inf)
    siso_rig = PythonRig("suspension", outputs=["y"], start_values={"linear": True})
    for j, t in enumerate((t1, t2)):
        siso = run_dfid(siso_rig, t, make(), model=siso_model, max_iter=4, threshold_db=-np.inf)
        assert np.max(np.abs(mimo.drive[:, j] - siso.drive[:, 0])) <= 1e-9 * np.max(np.abs(siso.drive))
        np.testing.assert_allclose(mimo.log[f"nee_db[y{j + 1}]"], siso.log["nee_db"], atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("make, max_iter", [(lambda: PTFxLMS(1.0), 40), (lambda: InverseFRF(1.0), 10)],
                         ids=["pt-fxlms", "inverse-frf"])
def test_halfcar_2x2_reaches_threshold(halfcar_path, make, max_iter):
    with FmuRig(halfcar_path, outputs=["y_front", "y_rear"]) as rig:
        tgt = np.hstack([preset_target("paper-like", 10, H, seed=0), preset_target("paper-like", 10, H, seed=1)])
        model = identify(rig, "ls", rms=2000.0, duration_s=30, n_taps=1500, validate=False)
        res = run_dfid(rig, tgt, make(), model=model, max_iter=max_iter, stop_rule="every", threshold_on="nee")
    assert res.converged
    last = res.log.iloc[res.iterations_to_threshold]
    assert last["nee_db[y_front]"] <= -40 and last["nee_db[y_rear]"] <= -40


def test_channel_weights_and_stop_rule(linear_halfcar, reference_taps):
    from dfid_fmi.identify import LinearModel

    model = LinearModel(taps=reference_taps, step_size=H, inputs=linear_halfcar.inputs, outputs=linear_halfcar.outputs)
    tgt = np.hstack([filtered_noise_target(6, H, seed=1), filtered_noise_target(6, H, seed=2, rms=0.001)])
    res = run_dfid(linear_halfcar, tgt, PTFxLMS(1.0), model=model, max_iter=2, threshold_db=-np.inf,
                   channel_weights=[0.0, 1.0])
    e = tgt - res.response
    assert res.log["nee_db"].iloc[res.best_iteration] == pytest.approx(
        10 * np.log10(np.sum(e[:, 1] ** 2) / np.sum(tgt[:, 1] ** 2)))
    with pytest.raises(ValueError, match="channel_weights"):
        run_dfid(linear_halfcar, tgt, PTFxLMS(1.0), model=model, channel_weights=[1.0])
    with pytest.raises(ValueError, match="stop_rule"):
        run_dfid(linear_halfcar, tgt, PTFxLMS(1.0), model=model, stop_rule="any")


def test_keep_responses_spills_to_disk(tmp_path, linear_halfcar, reference_taps):
    from dfid_fmi.identify import LinearModel

    model = LinearModel(taps=reference_taps, step_size=H, inputs=linear_halfcar.inputs, outputs=linear_halfcar.outputs)
    tgt = np.hstack([filtered_noise_target(4, H, seed=1), filtered_noise_target(4, H, seed=2)])
    res = run_dfid(linear_halfcar, tgt, PTFxLMS(1.0), model=model, max_iter=2, threshold_db=-np.inf,
                   keep_responses=True, keep_dir=tmp_path / "keep")
    assert len(sorted((tmp_path / "keep").glob("response_*.npy"))) == 3
    assert isinstance(res.responses[0], np.memmap)
    np.testing.assert_array_equal(res.responses[-1], res.response)
