"""The faster methods: monotone decrease on the linear plant and locality under time slices."""

import numpy as np
import pytest

from dfid_fmi.identify import band_limited_noise, linearize_suspension
from dfid_fmi.identify.narx import fit_narx
from dfid_fmi.iterate import (ConjugateGradientPT, InverseFRF, LineSearchPT, NonlinearModelIteration, NormOptimalILC,
                              RefitInverse, run_dfid)
from dfid_fmi.targets import blend_intervals

H = 0.001


@pytest.fixture(scope="module")
def id_record(linear_rig):
    u = band_limited_noise(20, H, (0, 40), 2500.0, seed=9, tail_s=1.0)
    return u, linear_rig.play(u)


def _laws(id_record):
    narx = fit_narx(*id_record, H, operating_point=-0.05)
    return {"pt-linesearch": LineSearchPT(), "pt-cg": ConjugateGradientPT(), "norm-optimal": NormOptimalILC(),
            "refit-inverse": RefitInverse(id_data=[id_record]), "nonlinear-model": NonlinearModelIteration(narx)}


@pytest.mark.parametrize("name", ["pt-linesearch", "pt-cg", "norm-optimal", "refit-inverse", "nonlinear-model"])
def test_monotone_decrease_on_linear_plant(name, linear_rig, model, target, id_record):
    law = _laws(id_record)[name]
    res = run_dfid(linear_rig, target, law, model=model, max_iter=4, threshold_db=-300, rollback_margin_db=0.0)
    nee = res.log["nee_dyn_db"].to_numpy()
    played = nee[: len(res.log)]
    # every physical test improves, until the model iteration's own tolerance (-80 dB) is reached
    steps = np.diff(played)
    assert np.all((steps < 0) | (played[1:] < -79.0)), played
    assert np.all(steps < 1e-6), played
    assert played[-1] < played[0] - 20
    assert not res.log["event"].fillna("").str.contains("rollback").any()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pt-linesearch", "pt-cg", "norm-optimal", "refit-inverse", "nonlinear-model"])
def test_locality_under_slices(name, linear_rig, model, target, id_record):
    converged = run_dfid(linear_rig, target, InverseFRF(1.0), model=model, max_iter=3, threshold_db=-300).drive
    intervals = [(2.0, 3.0), (4.0, 5.0)]
    tgt = blend_intervals(target, H, intervals, taper_s=0.2, baseline=-0.05)   # case 3
    start = linear_rig.play(converged)
    res = run_dfid(linear_rig, tgt, _laws(id_record)[name], model=model, drive0=converged, max_iter=3,
                   threshold_db=-300, slices=intervals, keep_responses=True)
    t = np.arange(target.shape[0]) * H
    outside = ~(((t >= 2.0) & (t <= 3.0)) | ((t >= 4.0) & (t <= 5.0)))
    for drive in res.drives:
        assert np.array_equal(drive[outside], converged[outside])      # drive untouched outside
    before = t < 2.0
    np.testing.assert_array_equal(res.response[before], start[before])  # causality: nothing changes before
    inside = ~outside
    e0 = np.sum((tgt - start)[inside] ** 2)
    e1 = np.sum((tgt - res.response)[inside] ** 2)
    assert e1 < 0.1 * e0                                                # it did work inside the slices
    far = t > 6.0                                                       # > 1 s after the last slice
    dyn = np.sum((tgt - tgt.mean())[far] ** 2)
    assert np.sum((tgt - res.response)[far] ** 2) < 10 ** (-3.5) * dyn   # converged response kept there


@pytest.mark.slow
def test_nonlinear_model_on_the_cubic_plant_beats_the_linear_inverse(nonlinear_rig, model, target):
    u = band_limited_noise(20, H, (0, 40), 2500.0, seed=9, tail_s=1.0)
    narx = fit_narx(u, nonlinear_rig.play(u), H, operating_point=-0.05)
    big = (target - target.mean()) * 2.0 + target.mean()          # into the stiffening region
    nm = run_dfid(nonlinear_rig, big, NonlinearModelIteration(narx), model=model, max_iter=3, threshold_db=-300)
    inv = run_dfid(nonlinear_rig, big, InverseFRF(1.0), model=model, max_iter=3, threshold_db=-300)
    assert nm.log["nee_dyn_db"].iloc[-1] < inv.log["nee_dyn_db"].iloc[-1] - 10


def test_noisy_rig_floor(linear_rig, model, target):
    from dfid_fmi.rig import NoisyRig

    ref = np.sqrt(np.mean((target - target.mean()) ** 2))
    noisy = NoisyRig(linear_rig, snr_db=40.0, reference_rms=[ref], seed=3)
    a = noisy.play(np.zeros(100))
    b = noisy.play(np.zeros(100))
    assert not np.array_equal(a, b)                       # fresh noise every test
    assert np.std(a) == pytest.approx(ref * 0.01, rel=0.3)
    res = run_dfid(noisy, target, InverseFRF(1.0), model=model, max_iter=8, threshold_db=-300)
    tail = res.log["nee_dyn_db"].to_numpy()[-4:]
    assert np.all(tail > -43) and np.all(tail < -37)    # the floor sits at the 40 dB noise level
    assert NoisyRig(linear_rig, 40.0, seed=3).play(np.zeros(10)).std() == 0.0   # no dynamics yet: no reference


def test_bad_parameters():
    with pytest.raises(ValueError):
        NormOptimalILC(lam=0)
    with pytest.raises(ValueError, match="NarxModel"):   # settings alone are valid; setup needs the model
        NonlinearModelIteration(None).setup(linearize_suspension(n_taps=200), np.zeros((1000, 1)))
    with pytest.raises(ValueError, match="inner"):
        RefitInverse(inner="magic")
