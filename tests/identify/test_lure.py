"""Lur'e models: linear dynamics with a static nonlinearity of the output fed back."""

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.identify import LureModel, band_limited_noise, fit_lure
from dfid_fmi.identify.lure import BASIS, HYSTERESIS_WIDTHS
from dfid_fmi.metrics import nee_db


def _nee_dyn(sim, y):
    e = sim - y
    return nee_db(e - e.mean(), y - y.mean())


def _identified(name, kind):
    """A zoo plant identified as `dfid run` does for its 10 s target, its identification record, and a fresh
    excitation's record."""
    from dfid_fmi.identify.narx import identification_data
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = zoo_rig(name)
    model = identify_model(IdentificationSpec(), rig, zoo_targets(name, duration_s=10.0)[kind], progress=False)
    info, record = model.info, identification_data(rig, model)
    if "duration_s" not in info:            # test-level: white noise in the band at the excitation's RMS
        info = {**info["auto"], "seed": 0}
    fresh = band_limited_noise(info["duration_s"], rig.step_size, tuple(info["band_hz"]), 1.0, seed=info["seed"] + 1,
                               n_channels=1, tail_s=1.0) * np.asarray(info["rms"])
    return rig, model, record, (fresh, rig.play(fresh))


@pytest.fixture(scope="module")
def asym():
    """The zoo's asymmetric damper, identified as `dfid run` does, and a fresh excitation's record."""
    return _identified("asym-damper", "paper-like")


@pytest.mark.slow
def test_predicts_fresh_data_of_a_rectifying_damper_far_better_than_the_linear_model(asym):
    rig, model, (u, y), (u2, y2) = asym
    lure = fit_lure([(u, y)], model.n_taps, rig.step_size, float(model.operating_point[0]), g0=model.taps[:, 0, 0])
    own = _nee_dyn(lure.simulate(u2)[:, 0], y2[:, 0])
    linear = _nee_dyn(model.predict(u2)[:, 0], y2[:, 0])
    # measured: -50.6 dB against the linear model's -16.7 dB
    assert own < linear - 20 and own < -35, (own, linear)
    assert lure.simulate(u2).shape == (u2.shape[0], 1)


@pytest.mark.slow
def test_auto_keeps_the_structure_that_runs_its_records_best(asym):
    rig, model, (u, y), _ = asym
    lure = fit_lure([(u, y)], model.n_taps, rig.step_size, float(model.operating_point[0]), g0=model.taps[:, 0, 0])
    scores = lure.info["structures_db"]
    assert set(scores) == {"one-path", "two-path", "one-path + hysteresis", "two-path + hysteresis"}
    best = min(scores, key=scores.get)
    assert best == lure.structure + (" + hysteresis" if lure.widths else "")
    assert lure.info["fit_db"] == scores[best]
    if lure.structure == "one-path":
        assert lure.g_f is lure.g_u


def _damped_fir(n, h, f_hz=3.0, zeta=0.1):
    t = np.arange(n) * h
    wd = 2 * np.pi * f_hz * np.sqrt(1 - zeta ** 2)
    return h * np.exp(-zeta * 2 * np.pi * f_hz * t) * np.sin(wd * t)


def test_a_divergent_free_run_is_nan_from_where_it_leaves_the_data():
    h = 0.001
    g = _damped_fir(400, h)
    theta = np.zeros(2 * len(BASIS) + len(HYSTERESIS_WIDTHS))
    theta[BASIS.index(("x^3", 0.0))] = -1e6                      # a softening spring that runs away
    model = LureModel(g, g, theta, y_scale=1e-3, v_scale=1.0, step_size=h)
    y = model.simulate(np.ones(2000) * 10.0)[:, 0]
    first = int(np.argmax(np.isnan(y)))
    assert first > 0 and np.all(np.isfinite(y[:first])) and np.all(np.isnan(y[first:]))
    assert np.all(np.abs(y[:first]) <= 1e3 * model.y_scale)


def test_an_implicit_rate_solves_its_equation_and_sticks_where_the_explicit_one_chatters():
    """A steep friction-like force of the rate: each implicit step solves y = G_u u - G_f F(y, (y - y_prev)/h);
    fed back one sample late the same force is an explicit Euler step of a stiff damper and chatters."""
    h = 0.001
    n = 600
    t = (np.arange(n) + 1) * h                                     # a response from the first sample: g_f[0] != 0
    g = h * np.exp(-0.1 * 2 * np.pi * 3.0 * t) * np.sin(2 * np.pi * 3.0 * t)
    theta = np.zeros(2 * len(BASIS) + len(HYSTERESIS_WIDTHS))
    v_scale = 1.0
    theta[len(BASIS) + BASIS.index(("tanh", 0.01))] = 5.0 * h * v_scale / g[0]   # slope 5 x the explicit limit 2
    stick = 0.01 * theta[len(BASIS) + BASIS.index(("tanh", 0.01))]       # the largest friction force
    u = 2.0 * stick * np.sin(2 * np.pi * 1.0 * np.arange(3000) * h)      # sticks at every reversal
    implicit = LureModel(g, g, theta, y_scale=1.0, v_scale=v_scale, step_size=h, rate="implicit")
    explicit = LureModel(g, g, theta, y_scale=1.0, v_scale=v_scale, step_size=h)
    y = implicit.simulate(u)[:, 0]
    assert np.all(np.isfinite(y))
    force = implicit.features(y) @ theta
    again = np.convolve(u, g)[:u.size] - np.convolve(force, g)[:u.size]
    assert np.max(np.abs(again - y)) <= 1e-9 * np.max(np.abs(y)), np.max(np.abs(again - y))
    ye = explicit.simulate(u)[:, 0]
    flips = [int(np.sum(np.diff(np.sign(np.diff(x))) != 0)) for x in (y, ye)]
    stuck = [float(np.mean(np.abs(np.diff(x)) / h < 0.01 * v_scale)) for x in (y, ye)]
    # measured: 22 reversals of the rate and 39 % of the time stuck, against 906 and 8.6 % explicit
    assert np.all(np.isfinite(ye)) and flips[0] < 40 and flips[1] > 10 * flips[0], flips
    assert stuck[0] > 3 * stuck[1], stuck
    with pytest.raises(DfidConfigError, match="rate must be") as exc:
        LureModel(g, g, theta, y_scale=1.0, v_scale=1.0, step_size=h, rate="central")
    assert exc.value.field == "rate"


@pytest.mark.slow
def test_an_implicit_rate_predicts_a_sticking_friction_carriage_where_the_explicit_one_does_not():
    """The zoo's friction carriage (Coulomb + Stribeck, smoothed over 1 mm/s), identified as `dfid run` does,
    judged on the target's own drive (out of sample, at the target's level)."""
    from dfid_fmi.identify.narx import identification_data
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = zoo_rig("friction")
    zt = zoo_targets("friction", duration_s=10.0)
    model = identify_model(IdentificationSpec(), rig, zt["broadband"], progress=False)
    u, y = identification_data(rig, model)
    args = ([(u, y)], model.n_taps, rig.step_size, float(model.operating_point[0]))
    implicit = fit_lure(*args, g0=model.taps[:, 0, 0])
    explicit = fit_lure(*args, g0=model.taps[:, 0, 0], rate="explicit")
    d, target = zt.drives["broadband"][:, 0], zt["broadband"][:, 0]
    own, late = _nee_dyn(implicit.simulate(d)[:, 0], target), _nee_dyn(explicit.simulate(d)[:, 0], target)
    linear = _nee_dyn(model.predict(d)[:, 0], target)
    # measured: -41.6 dB implicit, -27.5 explicit, -12.5 dB for the linear model
    assert implicit.rate == "implicit" and explicit.rate == "explicit"
    assert own < late - 8 and own < linear - 20, (own, late, linear)


def test_errors_name_the_setting():
    u = np.ones(100)
    with pytest.raises(DfidConfigError, match="structure must be") as exc:
        fit_lure([(u, u)], 10, 0.001, structure="three-path")
    assert exc.value.field == "structure"
    with pytest.raises(DfidConfigError, match="n_alt") as exc:
        fit_lure([(u, u)], 10, 0.001, n_alt=0)
    with pytest.raises(DfidConfigError, match="single-input single-output") as exc:
        fit_lure([(np.ones((100, 1)), np.ones((90, 1)))], 10, 0.001)
    assert exc.value.field == "records"
    with pytest.raises(DfidConfigError, match="100 and 90 rows") as exc:
        fit_lure([(np.ones((100, 2)), np.ones((90, 2)))], 10, 0.001)
    assert exc.value.field == "records"
    with pytest.raises(DfidConfigError, match="one-path") as exc:
        fit_lure([(np.ones((100, 2)), np.ones((100, 2)))], 10, 0.001, structure="two-path")
    assert exc.value.field == "structure"
    with pytest.raises(DfidConfigError, match="non-zero drive"):
        fit_lure([(np.zeros(100), u)], 10, 0.001)
    with pytest.raises(DfidConfigError, match="rate must be") as exc:
        fit_lure([(u, u)], 10, 0.001, rate="central")
    assert exc.value.field == "rate"



@pytest.mark.slow
def test_several_channels_predict_a_coupled_plant_with_stiffening_corners_far_better_than_the_linear_model():
    """The zoo's beam on two actuators (cubic corner springs, coupled): the forces enter where the drives do."""
    from dfid_fmi.identify.narx import identification_data
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = zoo_rig("coupled-2x2")
    zt = zoo_targets("coupled-2x2", duration_s=10.0)
    model = identify_model(IdentificationSpec(), rig, zt["paper-like"], progress=False)
    u, y = identification_data(rig, model)
    lure = fit_lure([(u, y)], model.n_taps, rig.step_size, model.operating_point, g0=model.taps)
    u2, y2 = zt.drives["paper-like"], zt["paper-like"]              # out of sample: the target's own drive
    own = _nee_dyn(lure.simulate(u2), y2)
    linear = _nee_dyn(model.predict(u2), y2)
    # measured: -39.0 dB against the linear model's -7.2 dB; its own record -44.7 dB (8 alternations, 3290 taps)
    assert own < linear - 20 and own < -30, (own, linear)
    assert lure.simulate(u2).shape == u2.shape and lure.structure == "one-path"
    assert lure.info["fit_db"] < -35, lure.info


@pytest.mark.slow
def test_hysteresis_operators_predict_an_elastomer_mount_where_static_functions_do_not():
    """The zoo's Bouc-Wen mount, identified as `dfid run` does, judged on a fresh excitation."""
    rig, model, (u, y), (fresh, y2) = _identified("bouc-wen", "broadband")
    y2 = y2[:, 0]
    args = ([(u, y)], model.n_taps, rig.step_size, float(model.operating_point[0]))
    auto = fit_lure(*args, g0=model.taps[:, 0, 0])                   # both structures, with and without operators
    assert auto.widths == HYSTERESIS_WIDTHS and len(auto.info["structures_db"]) == 4
    static = fit_lure(*args, g0=model.taps[:, 0, 0], hysteresis=False)
    # hysteresis=True fits what auto kept (one structure here: auto's other fits are above)
    with_ops = fit_lure(*args, g0=model.taps[:, 0, 0], hysteresis=True, structure=auto.structure)
    assert with_ops.widths == HYSTERESIS_WIDTHS and static.widths == ()
    assert np.array_equal(with_ops.theta, auto.theta) and np.array_equal(with_ops.g_u, auto.g_u)
    own, own_static = _nee_dyn(with_ops.simulate(fresh)[:, 0], y2), _nee_dyn(static.simulate(fresh)[:, 0], y2)
    linear = _nee_dyn(model.predict(fresh)[:, 0], y2)
    # measured: -30.0 dB with the operators, -18.7 without, -13.6 for the linear model
    assert own < own_static - 6 and own < linear - 10, (own, own_static, linear)
    with pytest.raises(DfidConfigError, match="hysteresis must be") as exc:
        fit_lure(*args, hysteresis="yes")
    assert exc.value.field == "hysteresis"
