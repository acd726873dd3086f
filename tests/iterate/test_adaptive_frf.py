"""adaptive-frf: the model learns from the tests; padding, band and edge fixes."""

import numpy as np
import pytest

from dfid_fmi.identify import LinearModel
from dfid_fmi.iterate import AdaptiveInverseFRF, run_dfid


def _scaled(model, gain):
    return LinearModel(taps=model.taps * gain, step_size=model.step_size, inputs=model.inputs,
                       outputs=model.outputs, method="scaled", operating_point=model.operating_point)


@pytest.mark.parametrize("update", ["lsq", "broyden"])
def test_learning_from_the_tests_beats_a_wrong_model(update, linear_rig, model, target):
    wrong = _scaled(model, 2.0)           # twice the gain: the plain inverse halves the error per test
    # the secant update alone (depth=0: no Anderson acceleration, which has its own test below)
    runs = {u: run_dfid(linear_rig, target, AdaptiveInverseFRF(update=u, depth=0), model=wrong, max_iter=8,
                        threshold_db=-60, threshold_on="nee_dyn") for u in ("none", update)}
    plain, learned = (runs[u].log["nee_dyn_db"].to_numpy() for u in ("none", update))
    assert learned[4] < plain[4] - 10          # after four tests the learned model is far ahead
    assert learned.min() < -40


def test_drive_row_0_stays_at_rest_and_the_edges_fade(linear_rig, model, target):
    res = run_dfid(linear_rig, target, AdaptiveInverseFRF(), model=model, max_iter=3, threshold_db=-300)
    assert res.drive[0, 0] == 0.0 and res.drive[-1, 0] == 0.0
    law = AdaptiveInverseFRF(edge_s=0.0)
    law.setup(model, target)
    assert np.all(law.fade == 1.0)


def test_no_wrap_around_padding(model, target):
    law = AdaptiveInverseFRF()
    law.setup(model, target)
    assert law.n_fft >= 2 * target.shape[0] + 2 * model.taps.shape[0]


def test_bad_update_option():
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="update must be"):
        AdaptiveInverseFRF(update="magic")


@pytest.mark.slow
def test_the_windowed_anderson_acceleration_saves_tests_on_a_nonlinear_plant():
    """Quarter car on a pad (bump stop, asymmetric damper), identified as `dfid run` does: with the
    acceleration (default depth 5) fewer tests to -40 dB than the secant update alone (measured 6 vs 11)."""
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = zoo_rig("quarter-car-pad")
    target = zoo_targets("quarter-car-pad")["paper-like"]
    model = identify_model(IdentificationSpec(), rig, target, progress=False)
    tests = {depth: run_dfid(rig, target, AdaptiveInverseFRF(depth=depth), model=model, max_iter=15,
                             threshold_db=-40).iterations_to_threshold for depth in (0, 5)}
    assert tests[5] is not None and (tests[0] is None or tests[5] < tests[0])


def test_acceleration_options_are_checked():
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="depth"):
        AdaptiveInverseFRF(depth=-1)
    with pytest.raises(DfidConfigError, match="window_s"):
        AdaptiveInverseFRF(window_s=0.0)


# --------------------------------------------------------------------------- blocked form (long records)

def test_long_records_use_the_blocked_form_with_grid_sized_arrays(model):
    k = 600_000                                       # 10 min at 1 kHz
    target = np.zeros((k, 1))
    target[:, 0] = 0.01 * np.sin(2 * np.pi * 2.0 * np.arange(k) * 0.001)
    law = AdaptiveInverseFRF()
    law.setup(model, target)
    d = law.describe()
    assert d["form"] == "blocked" and law.frf.h.shape[0] == law.n_fft // 2 + 1 < k
    short = AdaptiveInverseFRF()
    short.setup(model, target[:20_000])
    assert short.describe()["form"] == "exact"
    du = law.correction(np.zeros_like(target), target)
    assert du.shape == target.shape and du[0, 0] == 0.0 and law.anderson.past_u.dtype == np.float32


def test_blocked_and_exact_forms_agree(linear_rig, model, target):
    # the blocked form takes the frequency-domain inverse alone: compared with the exact form's (cg_iter=0)
    exact, blocked = AdaptiveInverseFRF(cg_iter=0), AdaptiveInverseFRF(blocked=True, block_fft=4096)
    for law in (exact, blocked):
        law.setup(model, target)
    z = np.zeros_like(target)
    ce, cb = exact.correction(z, target), blocked.correction(z, target)
    assert np.linalg.norm(cb - ce) / np.linalg.norm(ce) < 1e-3     # measured 1.8e-4
    runs = [run_dfid(linear_rig, target, AdaptiveInverseFRF(blocked=b, block_fft=4096, cg_iter=0), model=model,
                     max_iter=6,
                     threshold_db=-300).log["nee_dyn_db"].to_numpy() for b in (False, True)]
    assert runs[1][-1] < -40 and np.max(np.abs(runs[1] - runs[0])) < 1.0    # dB, test by test


# --------------------------------------------------------------------------- the step solved over the record

def _model_residual(law, error, du):
    return error - law.cg.through_model(du)


def test_the_operators_of_the_record_step_are_adjoint(model, target):
    law = AdaptiveInverseFRF()
    law.setup(model, target)
    rng = np.random.default_rng(0)
    x, y = rng.standard_normal(target.shape), rng.standard_normal(target.shape)
    for op in (law.cg.confine, law.cg.through_model):
        lhs, rhs = np.vdot(op(x), y), np.vdot(x, op(y, adjoint=True))
        assert abs(lhs - rhs) <= 1e-9 * abs(lhs)


def test_the_record_step_corrects_the_error_at_the_start_that_the_frequency_domain_inverse_cannot(model):
    # an error that is large from the first samples on: the regularized inverse leads the error it corrects,
    # so part of its correction for the first second falls before t = 0 and is cut off
    h = model.step_size
    k = int(8.0 / h)
    t = np.arange(k) * h
    error = (0.01 * np.sin(2 * np.pi * 1.3 * t) * (1 - np.exp(-t / 0.05)))[:, None]
    first = slice(0, int(1.0 / h))
    residual = {}
    for n in (0, 30):
        law = AdaptiveInverseFRF(cg_iter=n, depth=0)
        law.setup(model, error)
        r = _model_residual(law, error, law.correction(np.zeros_like(error), error))
        residual[n] = (10 * np.log10(np.sum(r[first] ** 2) / np.sum(error[first] ** 2)),
                       10 * np.log10(np.sum(r ** 2) / np.sum(error ** 2)))
    assert residual[30][0] < residual[0][0] - 10          # the first second: on the model, far less error left
    assert residual[30][1] < residual[0][1]               # and over the record


def test_record_step_option_is_checked_and_described(model, target):
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="cg_iter"):
        AdaptiveInverseFRF(cg_iter=-1)
    with pytest.raises(DfidConfigError, match="on_rollback"):
        AdaptiveInverseFRF(on_rollback="keep")
    law = AdaptiveInverseFRF(cg_iter=7)
    law.setup(model, target)
    assert law.describe()["cg_iter"] == 7


# --------------------------------------------------------------------------- a rolled-back test

def test_a_rolled_back_test_is_learned_from_and_the_full_step_comes_back(linear_rig, model, target):
    wrong = _scaled(model, 0.25)          # a quarter of the gain: the first step overshoots four times, rolled back
    runs = {}
    for mode, recovers in (("learn", True), ("forget", True), ("forget", False)):
        law = AdaptiveInverseFRF(on_rollback=mode)
        law.scale_recovers = recovers     # False: the loop's behaviour before (a halved scale stays halved)
        runs[mode, recovers] = run_dfid(linear_rig, target, law, model=wrong, max_iter=12, threshold_db=-40,
                                        threshold_on="nee_dyn")
    nee = {key: r.log["nee_dyn_db"].to_numpy() for key, r in runs.items()}
    assert "rollback" in runs["learn", True].log["event"].iloc[1]
    # the test after the rollback: the rolled-back test's secant pair corrected Ĥ
    assert nee["learn", True][2] < nee["forget", True][2] - 3
    assert runs["learn", True].log["step"].iloc[3] == 1.0                   # the full step is back
    assert runs["learn", True].iterations_to_threshold <= 3
    assert runs["forget", False].iterations_to_threshold >= 6


def test_laws_that_do_not_learn_forget_on_rollback():
    from dfid_fmi.iterate import InverseFRF

    class Probe(InverseFRF):
        forgot = 0

        def reset_memory(self):
            self.forgot += 1

    law = Probe()
    law.rejected(np.zeros((4, 1)), np.zeros((4, 1)))
    assert law.forgot == 1 and not law.scale_recovers


# --------------------------------------------------------------------------- regularization relaxed where confirmed

def test_the_regularization_relaxes_where_the_tests_confirm_the_model(linear_rig, model):
    # a target with content to 150 Hz, where the suspension's gain is 60-70 dB below its peak: a fixed
    # epsilon = 1e-6 under-corrects there at every test even though the model is exact
    from dfid_fmi.identify.excitation import band_limited_noise

    target = linear_rig.play(band_limited_noise(4.0, model.step_size, (0.0, 150.0), 1.0, seed=1))
    laws = {r: AdaptiveInverseFRF(relax_epsilon=r) for r in (False, True)}
    nee = {r: run_dfid(linear_rig, target, law, model=model, max_iter=3, threshold_db=-300,
                       threshold_on="nee_dyn").log["nee_dyn_db"].to_numpy() for r, law in laws.items()}
    assert nee[True][1] == nee[False][1]                # the first step: nothing measured yet, the same step
    assert nee[True][3] < nee[False][3] - 20            # measured -94 against -61 dB
    law = laws[True]
    sig2 = law.frf.sigma2()
    assert np.all(law._regularization(sig2) <= law.epsilon * sig2)     # never more regularization than epsilon's
    f = np.fft.rfftfreq(law.n_fft, model.step_size)
    confirmed = law.frf.model_error2[(f > 1) & (f < 100)]
    assert np.median(confirmed) < 1e-2                  # the exact model predicted the change to 10 % (measured 4 %)


@pytest.mark.slow
def test_mmse_regularization_damps_where_a_test_showed_the_model_wrong():
    """``relax_epsilon="mmse"``: λ(f) = |Ĥ|² δ² within [MMSE_FLOOR σ², σ²], so a frequency the last test showed
    mispredicted (δ ≈ 1) is damped far beyond ε σ², and a confirmed one (δ ≈ 0) inverted fully; on the two-post
    road simulator (tyre lift-off: the response is partly not linear in the drive) the run keeps improving where
    the ε-capped relaxation stalls."""
    from dfid_fmi.identify.auto import model_for_target
    from dfid_fmi.iterate.adaptive_frf import MMSE_FLOOR
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = zoo_rig("road-2post")
    target = zoo_targets("road-2post", duration_s=10.0)["mild"]
    model = model_for_target(rig, target, progress=False, excitation="test-level")
    best = {}
    for relax in (True, "mmse"):
        law = AdaptiveInverseFRF(relax_epsilon=relax)
        log = run_dfid(rig, target, law, model=model, max_iter=6, threshold_db=-40, stop_rule="every",
                       patience=20).log
        best[relax] = log["nee_dyn_db"].min()
        if relax == "mmse":
            sig2 = law.frf.sigma2()
            lam = law._regularization(sig2)
            assert np.all(lam >= MMSE_FLOOR * sig2 * (1 - 1e-12)) and np.all(lam <= sig2 * (1 + 1e-12))
            assert np.max(lam) > 1e3 * law.epsilon * sig2        # damped beyond epsilon where mispredicted
            assert law.describe()["relax_epsilon"] == "mmse"
    assert best["mmse"] < best[True] - 3, best
    law = AdaptiveInverseFRF()                    # relax_epsilon="auto": mmse on a test-level model, else capped
    law.setup(model, target)
    assert model.info["auto"]["excitation"] == "test-level" and law.describe()["relax_epsilon"] == "mmse"
    model.info["auto"]["excitation"] = "band-limited white"
    law.setup(model, target)
    assert law.describe()["relax_epsilon"] is True


def test_relax_epsilon_option_is_checked_and_described(model, target):
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="relax_epsilon"):
        AdaptiveInverseFRF(relax_epsilon="yes")
    law = AdaptiveInverseFRF(relax_epsilon=False)
    law.setup(model, target)
    assert law.describe()["relax_epsilon"] is False


def test_the_secant_smoothing_narrows_at_low_frequency(model):
    # a gain that grows as f^2 (no static gain): on a 20 s record a window of constant width (0.5 Hz) at
    # 0.1 Hz averages it over 0 - 0.35 Hz and overstates it 3-fold; the narrowed window keeps it within 5 %
    law = AdaptiveInverseFRF(smooth_hz=0.5)
    law.setup(model, np.zeros((int(20.0 / model.step_size), 1)))
    df = 1.0 / (law.n_fft * model.step_size)
    f = np.arange(law.frf.h.shape[0]) * df
    gain = f ** 2
    i = int(round(0.1 / df))
    assert law.frf.smooth_bins >= 15                        # the constant window is many bins wide at this grid
    from scipy.ndimage import uniform_filter1d

    assert uniform_filter1d(gain, law.frf.smooth_bins)[i] > 2 * gain[i]
    assert abs(law.frf.smooth(gain)[i] / gain[i] - 1) < 0.05
    assert np.array_equal(law.frf.smooth(gain)[-100:], uniform_filter1d(gain, law.frf.smooth_bins)[-100:])
    z = gain * (1 + 2j)
    assert np.allclose(law.frf.smooth(z), law.frf.smooth(gain) * (1 + 2j))


def test_after_a_rollback_the_model_error_is_the_rolled_back_tests(linear_rig, model, target):
    # the pair (rolled-back test -> best) is the rolled-back pair reversed, which Ĥ has just learned: its
    # "prediction" would confirm the model and relax the regularization right after a failure
    wrong = _scaled(model, 0.25)
    law = AdaptiveInverseFRF()
    law.setup(wrong, target)
    zero = np.zeros_like(target)
    drive = law.correction(zero, target)
    law.rejected(drive, target - linear_rig.play(drive))
    measured = law.frf.model_error2.copy()
    f = np.fft.rfftfreq(law.n_fft, model.step_size)
    assert np.median(measured[(f > 0.5) & (f < 4)]) > 4          # Ĥ at 1/4 of the gain: mispredicted 3-fold
    law.correction(zero, target - linear_rig.play(zero))         # the loop goes on from the best drive
    assert np.array_equal(law.frf.model_error2, measured)


# --------------------------------------------------------------------------- how the secant pairs are weighted

def _two_pair_gain(law, target, blocked):
    """Ĥ in the band after two drive changes: the first 100 times larger with gain 2, the second with gain 1
    (a plant whose gain depends on amplitude), as the blocked or the exact form learns them."""
    rng = np.random.default_rng(3)
    u1 = 100.0 * rng.standard_normal(target.shape)
    u2 = u1 + rng.standard_normal(target.shape)
    drives, responses = [np.zeros_like(target), u1, u2], [np.zeros_like(target), 2.0 * u1, 2.0 * u1 + (u2 - u1)]
    for u, y in zip(drives, responses):
        if blocked:
            law.frf.learn_blocked(u, target - y)
        else:
            law.frf.learn(u, target - y)
    inside = law.frf.weight == 1.0
    return np.median(np.abs(law.frf.h[inside, 0, 0]))


@pytest.mark.parametrize("blocked", [False, True])
def test_equal_pair_weight_gives_every_test_the_same_say(model, target, blocked):
    """Each pair scaled to unit in-band power ("equal", default): Ĥ is midway between the two pairs' secants
    (gain 2 for the large first change, 1 for the small second one); "power": the first pair sets it."""
    gains = {}
    for weight in ("equal", "power"):
        law = AdaptiveInverseFRF(pair_weight=weight, depth=0, blocked=blocked, block_fft=4096)
        law.setup(model, target)
        gains[weight] = _two_pair_gain(law, target, blocked)
    assert abs(gains["equal"] - 1.5) < 0.05
    assert abs(gains["power"] - 2.0) < 0.01


def test_pair_weight_option_is_checked_and_described(model, target):
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="pair_weight must be 'equal' or 'power'"):
        AdaptiveInverseFRF(pair_weight="newest")
    law = AdaptiveInverseFRF()
    law.setup(model, target)
    assert law.describe()["pair_weight"] == "equal"


def _with_unexplained_mean(model, db, mean):
    return LinearModel(taps=model.taps, step_size=model.step_size, inputs=model.inputs, outputs=model.outputs,
                       method="linearized", operating_point=model.operating_point,
                       info={"unexplained_mean_db": [db], "unexplained_mean": [mean]})


@pytest.mark.parametrize("blocked", [False, True])
def test_the_mean_gate_leaves_a_mean_the_motion_makes_to_the_tests(model, target, blocked):
    """``mean_gate_db``: on an output whose identification measured a mean the linear model does not explain
    (above the gate), in the direction of the target's mean, the first step does not correct the error's mean
    and the law does not remember that test; otherwise (below the gate, the other direction, off) the first
    step is the ungated one."""
    y0 = float(model.operating_point[0])
    error = target - y0 + 0.3 * np.std(target)              # an error with a mean of 0.3 σ (and the motion)
    drive0 = np.zeros_like(target)
    steps, laws = {}, {}
    for label, db, sign, gate in (("gated", -10.0, 1.0, -26.0), ("below", -40.0, 1.0, -26.0),
                                  ("other way", -10.0, -1.0, -26.0), ("off", -10.0, 1.0, None)):
        law = laws[label] = AdaptiveInverseFRF(mean_gate_db=gate, blocked=blocked, block_fft=4096)
        law.setup(_with_unexplained_mean(model, db, sign * 1e-3), target + 0.3 * np.std(target))
        steps[label] = law.correction(drive0, error)
        assert law.describe()["first_step_mean_left_on"] == (["y"] if label == "gated" else [])
    # (the blocked form's FIR inverse leaks ~1 % of the mean: its truncation)
    assert abs(steps["gated"].mean()) < 0.03 * abs(steps["off"].mean())             # 30 dB less mean drive
    for label in ("below", "other way"):
        np.testing.assert_array_equal(steps[label], steps["off"])
    assert laws["gated"].anderson.slots == [] and laws["gated"].frf.previous is None          # the zero drive: not remembered
    assert len(laws["off"].anderson.slots) == 1


def test_mean_gate_option_is_checked_and_described(model, target):
    from dfid_fmi.errors import DfidConfigError

    with pytest.raises(DfidConfigError, match="mean_gate_db must be a number"):
        AdaptiveInverseFRF(mean_gate_db="high")
    law = AdaptiveInverseFRF(mean_gate_db=-26.0)
    law.setup(model, target)                     # a model without the measurement: nothing is gated
    assert law.describe()["mean_gate_db"] == -26.0 and law.describe()["first_step_mean_left_on"] == []
    assert AdaptiveInverseFRF().mean_gate_db is None                              # off by default
