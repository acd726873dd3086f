import numpy as np
import pytest

from dfid_fmi.iterate import PTFxLMS, max_gain_squared, pt_fxlms_batch, pt_fxlms_per_sample, run_dfid


def test_batch_equals_literal_per_sample_law_one_batch(model):
    rng = np.random.default_rng(0)
    e = rng.standard_normal((3000, 1))
    w0 = rng.standard_normal((3000, 1))
    mu = 0.3 / max_gain_squared(model.taps)
    lit = pt_fxlms_per_sample(w0, e, model.taps, mu)
    fast = w0 + mu * pt_fxlms_batch(e, model.taps)
    assert np.max(np.abs(lit - fast)) <= 1e-12 * np.max(np.abs(lit))


def test_batch_ignores_no_sample_and_does_not_wrap(model):
    """An error only at the first sample changes only w[0]; one at the last row changes the Q rows behind it."""
    taps = model.taps
    tol = 1e-12 * np.abs(taps).max()   # FFT round-off
    e = np.zeros((2000, 1))
    e[0] = 1.0
    g = pt_fxlms_batch(e, taps)
    assert abs(g[0, 0] - taps[0, 0, 0]) < tol and np.all(np.abs(g[1:]) < tol)
    e = np.zeros((2000, 1))
    e[-1] = 1.0
    g = pt_fxlms_batch(e, taps)
    assert np.all(np.abs(g[-1000:, 0] - taps[::-1, 0, 0]) < tol)
    assert np.all(np.abs(g[:-1000]) < tol)   # nothing wrapped to the start of the batch
    lit = pt_fxlms_per_sample(np.zeros((2000, 1)), e, taps, 1.0)
    assert np.all(np.abs(lit - g) < tol)
    assert np.all(lit[:-1000] == 0)


def test_per_sample_and_batch_give_the_same_drive_over_iterations(linear_rig, model, target):
    runs = [run_dfid(linear_rig, target, PTFxLMS(1.0, implementation=impl), model=model, max_iter=4,
                     threshold_db=-np.inf, keep_responses=True) for impl in ("per-sample", "batch")]
    for a, b in zip(runs[0].drives, runs[1].drives):
        assert np.max(np.abs(a - b)) <= 1e-12 * max(np.max(np.abs(b)), 1e-300)
    assert len(runs[0].drives) == 5


def test_step_bound_is_the_models_largest_gain(model):
    """Power iteration on ĜᵀĜ: its largest eigenvalue is max|Ĝ(f)|², so μₙ < 2 is the stability bound."""
    rng = np.random.default_rng(1)
    v = rng.standard_normal((6000, 1))
    from dfid_fmi.identify.model import fir_filter
    for _ in range(200):
        w = pt_fxlms_batch(fir_filter(model.taps, v), model.taps)
        lam = float(np.linalg.norm(w) / np.linalg.norm(v))
        v = w / np.linalg.norm(w)
    bound = max_gain_squared(model.taps)
    assert lam <= bound * (1 + 1e-9)
    assert lam > 0.99 * bound


def test_monotone_decrease_on_linear_plant(linear_rig, model, target):
    res = run_dfid(linear_rig, target, PTFxLMS(1.0), model=model, max_iter=6, threshold_db=-np.inf)
    nee = res.log["nee_db"].to_numpy()
    assert np.all(np.diff(nee) < 0)
    assert nee[-1] < nee[0] - 20


def test_raw_step_like_the_paper(linear_rig, model, target):
    law = PTFxLMS(4.8e-9, normalized=False)
    res = run_dfid(linear_rig, target, law, model=model, max_iter=2, threshold_db=-np.inf)
    assert law.mu == 4.8e-9 and res.log["step"].iloc[1] == pytest.approx(4.8e-9)


def test_bad_parameters():
    with pytest.raises(ValueError, match="step"):
        PTFxLMS(-1.0)
    with pytest.raises(ValueError, match="implementation"):
        PTFxLMS(1.0, implementation="gpu")
