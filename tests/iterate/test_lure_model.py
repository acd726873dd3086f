"""lure-model: steps on a refitted Lur'e model while it predicts the tests, adaptive-frf steps after."""

import json

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.identify import LinearModel
from dfid_fmi.iterate import AdaptiveInverseFRF, LureModelIteration, make_law, run_dfid


def _cell(name, kind="paper-like", duration_s=10.0):
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = zoo_rig(name)
    target = zoo_targets(name, duration_s=duration_s)[kind]
    return rig, target, identify_model(IdentificationSpec(), rig, target, progress=False)


@pytest.fixture(scope="module")
def asym():
    return _cell("asym-damper")


def _run(rig, target, model, law, max_iter=6):
    return run_dfid(rig, target, law, model=model, max_iter=max_iter, threshold_db=-40.0, threshold_on="nee_dyn",
                    progress=False)


@pytest.mark.slow
def test_a_rectifying_damper_takes_fewer_tests_than_on_the_linear_model(asym):
    rig, target, model = asym
    lure = make_law("lure-model", rig=rig, model=model)
    with_model = _run(rig, target, model, lure)
    secant = _run(rig, target, model, make_law("adaptive-frf", rig=rig, model=model))
    first, first_secant = with_model.log["nee_dyn_db"][1], secant.log["nee_dyn_db"][1]
    # measured on this 10 s target: -51.9 dB at the first test against -8.4 (adaptive-frf: 4 tests)
    assert lure.stages.startswith("M")
    assert first < first_secant - 20, (first, first_secant)
    assert with_model.iterations_to_threshold is not None and with_model.iterations_to_threshold <= 2
    assert secant.iterations_to_threshold is None or with_model.iterations_to_threshold < secant.iterations_to_threshold
    json.dumps(lure.describe(), allow_nan=False)                   # the log's law record is strict JSON


@pytest.mark.slow
def test_it_hands_over_to_the_secant_stage_and_stays_there(asym):
    rig, target, model = asym
    law = make_law("lure-model", rig=rig, model=model, gain_db=1e3)    # no model test can gain that much
    res = run_dfid(rig, target, law, model=model, max_iter=4, threshold_db=-300.0, threshold_on="nee_dyn",
                   progress=False)
    assert law.stages[0] == "M" and set(law.stages[1:]) == {"S"}, law.stages
    assert len(law.predicted_db) == 1                    # the model's own test, predicted before it was played
    assert res.log["nee_dyn_db"].min() < res.log["nee_dyn_db"][1]


@pytest.mark.slow
def test_a_coupled_plant_with_stiffening_corners_takes_fewer_tests_than_adaptive_frf():
    """Several channels: the forces of the corner springs enter where the actuators push (one-path)."""
    rig, target, model = _cell("coupled-2x2")
    law = make_law("lure-model", rig=rig, model=model)
    with_model = _run(rig, target, model, law, max_iter=4)
    secant = _run(rig, target, model, make_law("adaptive-frf", rig=rig, model=model), max_iter=4)
    assert law.describe()["model_stage"] == "used" and law.stages.startswith("M"), law.describe()
    assert law.checks[0][0] < law.checks[0][1] - 10                 # the margin it is judged by
    n, n_secant = with_model.iterations_to_threshold, secant.iterations_to_threshold
    # measured on this 10 s target: -38.9, -69.3 dB (2 tests) against adaptive-frf's -5.8 ... -27.0 (4 tests, > 4)
    assert n is not None and (n_secant is None or n < n_secant), (n, n_secant)


@pytest.mark.slow
def test_hysteresis_takes_fewer_tests_than_adaptive_frf():
    """The zoo's Bouc-Wen mount: the model with its hysteresis operators earns the model stage."""
    rig, target, model = _cell("bouc-wen", "broadband")
    law = make_law("lure-model", rig=rig, model=model)
    with_model = _run(rig, target, model, law, max_iter=5)
    secant = _run(rig, target, model, make_law("adaptive-frf", rig=rig, model=model), max_iter=5)
    # measured on this 10 s target: -18.7 -32.5 -49.4 dB (3 tests) against adaptive-frf's 5
    assert law.describe()["model_stage"] == "used" and law.stages.startswith("MM") and law.lure.widths
    n, n_secant = with_model.iterations_to_threshold, secant.iterations_to_threshold
    assert n is not None and n <= 3 and (n_secant is None or n < n_secant), (n, n_secant)


@pytest.mark.slow
def test_a_refit_that_diverges_keeps_the_model_that_predicted_the_test(asym):
    """Measured on the zoo's pad quarter car (paper-like, 20 s, before the hysteresis operators): every refit after
    the first test diverged in free run on a record; keeping the model that had predicted that test took 3 tests
    instead of 4."""
    from dfid_fmi.identify.lure import BASIS, LureModel

    rig, target, model = asym
    law = make_law("lure-model", rig=rig, model=model)
    fit = law._fit

    def refit(records):                                              # the set-up fit as it is, every refit runs away
        if law.lure is None:
            return fit(records)
        m = law.lure
        runaway = np.zeros(m.theta.size)
        runaway[BASIS.index(("x^3", 0.0))] = -1e6                   # a softening spring that runs away
        return LureModel(m.g_u, m.g_f, runaway, m.y_scale, m.v_scale, m.step_size, m.operating_point, m.structure,
                         widths=m.widths)

    law._fit = refit
    res = run_dfid(rig, target, law, model=model, max_iter=2, threshold_db=-300.0, threshold_on="nee_dyn",
                   progress=False)
    assert law.kept_previous == 1 and law.stages == "MM", (law.kept_previous, law.stages)
    assert law.checks[1] == (None, None) and law.checks[2][0] < law.checks[2][1] - 10
    assert res.log["nee_dyn_db"][2] < res.log["nee_dyn_db"][1]


def test_where_the_linear_model_is_good_it_is_adaptive_frf_test_for_test():
    rig, target, model = _cell("lightly-damped", duration_s=5.0)
    assert model.quality["fresh"] <= -30.0
    law = make_law("lure-model", rig=rig, model=model)
    a = _run(rig, target, model, law, max_iter=3).log["nee_dyn_db"].to_numpy()
    b = _run(rig, target, model, AdaptiveInverseFRF(), max_iter=3).log["nee_dyn_db"].to_numpy()
    assert np.array_equal(a, b)
    assert law.linear_good and law.lure is None and set(law.stages) == {"S"}


@pytest.mark.slow
def test_a_model_that_does_not_beat_the_linear_one_by_the_margin_is_not_used(asym):
    rig, target, model = asym
    law = make_law("lure-model", rig=rig, model=model, margin_db=200.0)
    a = _run(rig, target, model, law, max_iter=3).log["nee_dyn_db"].to_numpy()
    b = _run(rig, target, model, AdaptiveInverseFRF(), max_iter=3).log["nee_dyn_db"].to_numpy()
    assert np.array_equal(a, b) and set(law.stages) == {"S"}
    assert law.checks and law.checks[0][0] < law.checks[0][1]    # better than linear, but not by 200 dB
    assert len(law.checks) == 1 + law.retry_tests                  # set-up, then refits with the first tests
    assert law.describe()["model_stage"].startswith("none: the Lur'e model does not predict its records 200 dB")


@pytest.mark.parametrize("option, value", [("inner_iter", 0), ("structure", "three-path"), ("n_alt", 0), ("retry_tests", -1),
                                           ("margin_db", float("nan")), ("step", 0.0), ("max_samples", 0)])
def test_bad_options_name_the_option(option, value):
    with pytest.raises(DfidConfigError) as exc:
        LureModelIteration(**{option: value})
    assert exc.value.field == option


def test_without_a_model_stage_it_is_adaptive_frf_and_says_why(linear_rig, model, target):
    """A Lur'e FIR bank beyond MAX_MIMO_UNKNOWNS, no identification record, a record longer than max_samples: the secant
    stage alone."""
    from dfid_fmi.iterate.lure_model import MAX_MIMO_UNKNOWNS

    taps = np.zeros((MAX_MIMO_UNKNOWNS // 2 + 1, 2, 2))
    taps[1] = np.eye(2)
    mimo = LinearModel(taps=taps, step_size=0.001, inputs=("a", "b"), outputs=("x", "y"), operating_point=np.zeros(2))
    law = LureModelIteration(id_data=[(np.ones((100, 2)), np.ones((100, 2)))])
    law.setup(mimo, np.zeros((100, 2)))
    assert law.describe()["model_stage"].startswith("none: the Lur'e model's FIR solve with 2 inputs")
    loaded = LinearModel(taps=model.taps, step_size=model.step_size, inputs=model.inputs, outputs=model.outputs,
                         operating_point=model.operating_point)
    law = make_law("lure-model", rig=linear_rig, model=loaded)        # no record kept: none played again
    assert law.id_data == []
    res = _run(linear_rig, target, loaded, law, max_iter=2)
    ref = _run(linear_rig, target, loaded, AdaptiveInverseFRF(), max_iter=2)
    assert np.array_equal(res.log["nee_dyn_db"].to_numpy(), ref.log["nee_dyn_db"].to_numpy())
    assert law.describe()["model_stage"].startswith("none: no identification record")
    law = LureModelIteration(id_data=[(np.ones(100), np.ones(100))], max_samples=50)
    law.setup(loaded, np.zeros((100, 1)))
    assert "max_samples = 50" in law.describe()["model_stage"]


@pytest.mark.slow
def test_a_sticking_friction_carriage_takes_one_test():
    """The zoo's friction carriage: the identification at the target's level (its probe's pulses stick, so white
    noise at the response's level would drive it several times the drive the target needs: the level gate
    takes the test-level excitation) and the implicit rate (a steep friction that sticks in free run) give a model
    that predicts the target's drive."""
    rig, target, model = _cell("friction", "broadband")
    law = make_law("lure-model", rig=rig, model=model)
    with_model = _run(rig, target, model, law, max_iter=3)
    secant = _run(rig, target, model, make_law("adaptive-frf", rig=rig, model=model), max_iter=3)
    assert model.info["auto"]["excitation"] == "test-level" and law.lure.rate == "implicit"
    n, n_secant = with_model.iterations_to_threshold, secant.iterations_to_threshold
    # the Lur'e model's first test against adaptive-frf's three
    assert n is not None and n <= 2 and (n_secant is None or n < n_secant), (n, n_secant)
