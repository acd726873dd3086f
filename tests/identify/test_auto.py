"""Identification settings derived from the target: band, FIR length, level — and absurd levels refused."""

import numpy as np
import pytest

from dfid_fmi.errors import ExcitationError
from dfid_fmi.identify.auto import (BUDGET_PER_INPUT_S, check_excitation_level, identification_budget_s,
                                    model_for_target)
from dfid_fmi.rig import PythonRig
from dfid_fmi.rig.python_plants import linear_plant


def _oscillator(gain: float):
    """A 2 Hz oscillator whose static gain is ``gain`` (output per input unit)."""
    w = 2 * np.pi * 2.0
    return PythonRig(linear_plant([[0, 1], [-w * w, -0.4 * w]], [[0], [gain * w * w]], [[1, 0]], outputs=["y"],
                                  inputs=["u"]))


def _target(n=4000):
    t = np.arange(n) * 1e-3
    return (0.01 * np.sin(2 * np.pi * 1.0 * t) * np.sin(np.pi * t / t[-1]) ** 2)[:, None]


@pytest.mark.slow
def test_sane_plant_gets_a_level_matching_the_target():
    model = model_for_target(_oscillator(1.0), _target(), duration_s=8.0, progress=False)
    assert 1e-3 < model.info["auto"]["rms"][0] < 1.0
    assert model.quality["fresh"] < -20          # a usable model (the FIR is capped at K/4 here)


@pytest.mark.parametrize("gain", [1e16, 1e-16])
def test_absurd_level_is_refused_with_a_reason(gain):
    with pytest.raises(ExcitationError, match=r"would need an excitation of rms .* on input 'u'.*--step-size"):
        model_for_target(_oscillator(gain), _target(), duration_s=8.0, progress=False)


def test_level_check_is_relative_to_the_declared_scale():
    rig = _oscillator(1.0)
    check_excitation_level(rig, 1e-6, 0.01)        # fine
    with pytest.raises(ExcitationError, match="1 input unit"):
        check_excitation_level(rig, 1e-13, 0.01)
    with pytest.raises(ExcitationError):
        check_excitation_level(rig, float("nan"), 0.01)


class _Counting:
    """Counts the samples a rig plays (the identification's rig time)."""

    def __init__(self, rig):
        self.rig, self.samples = rig, 0

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive):
        self.samples += np.asarray(drive).shape[0]
        return self.rig.play(drive)


def _chain(n):
    """n masses in a chain, lightly damped (ζ ≈ 0.03), forces in, positions out."""
    k = 4e4 * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)) + 4e4 * np.eye(n)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-k / 100.0, -0.03 * 2 * np.sqrt(k.diagonal().max() / 100.0) * np.eye(n)]])
    b = np.vstack([np.zeros((n, n)), np.eye(n) / 100.0])
    c = np.hstack([np.eye(n), np.zeros((n, n))])
    return PythonRig(linear_plant(a, b, c, inputs=[f"F{i}" for i in range(n)], outputs=[f"x{i}" for i in range(n)]))


@pytest.mark.slow
@pytest.mark.parametrize("excitation", ["test-level", "white"])
def test_mimo_identification_keeps_four_samples_per_unknown_within_the_budget(capsys, excitation):
    """With M inputs the least-squares FIR has M·Q unknowns per output: Q is capped at a quarter of the
    excitation's samples over M (and said), and every play fits in the budget (60 s per input by default)."""
    rig = _Counting(_chain(4))
    k = 6000
    t = np.arange(k) * 1e-3
    target = 0.002 * np.sin(2 * np.pi * np.outer(t, [1.0, 1.3, 1.7, 2.1])) * np.sin(np.pi * t / t[-1])[:, None] ** 2
    model = model_for_target(rig, target, progress=False, excitation=excitation, budget_s=60.0)
    samples = int(round(model.info["auto"]["duration_s"] / 1e-3))
    q = model.info["auto"]["n_taps"]                          # the least-squares FIR's (a rational model: its own)
    assert 4 * q * 4 <= samples + 4 * 4                       # M·Q <= samples / 4
    assert rig.samples * 1e-3 <= 60.0 + 1e-9
    assert "support an FIR" in capsys.readouterr().err          # the cap is said
    rig.samples = 0
    model = model_for_target(rig, target, progress=False, excitation=excitation)
    assert model.info["auto"]["budget_s"] == identification_budget_s(4) == 4 * BUDGET_PER_INPUT_S
    assert rig.samples * 1e-3 <= model.info["auto"]["budget_s"] + 1e-9


def test_identification_measures_the_mean_a_rectifying_plant_makes(tmp_path):
    """|mean(y − ŷ)| re the response's RMS: an asymmetric damper moves its mean under the zero-mean excitation
    (measured −15 dB), which the linear model cannot predict; a linear plant does not (measured −81 dB). The
    figure is kept when the model is saved."""
    from dfid_fmi.identify import LinearModel
    from dfid_fmi.runner import identify_model
    from dfid_fmi.spec import IdentificationSpec
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    got = {}
    for name in ("asym-damper", "lightly-damped"):
        model = identify_model(IdentificationSpec(), zoo_rig(name), zoo_targets(name, duration_s=10.0)["broadband"],
                               progress=False)
        (got[name],) = model.info["unexplained_mean_db"]
        assert len(model.info["unexplained_mean"]) == 1
    assert got["asym-damper"] > -20 and got["lightly-damped"] < -60
    model.save(tmp_path / "m.npz")
    assert LinearModel.load(tmp_path / "m.npz").info["unexplained_mean_db"] == [got["lightly-damped"]]


def test_a_level_pilot_corrects_a_gain_the_linearization_at_rest_misjudges(capsys):
    """The zoo's friction carriage sticks for the probe's small pulses (heavily damped about rest), so the level
    from the linearization drives it ~4x the target's RMS; the pilot measures that and scales the level."""
    from dfid_fmi.identify.narx import identification_data
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = _Counting(zoo_rig("friction"))
    target = zoo_targets("friction", duration_s=10.0)["paper-like"]
    model = model_for_target(rig, target, progress=False, excitation="white")
    ratio = model.info["auto"]["pilot_ratio"]
    assert ratio > 2.0, ratio                         # measured: 4.3; the identification record then 0.80
    assert "level pilot's response rms is" in capsys.readouterr().err
    _, y = identification_data(rig.rig, model)
    got = np.sqrt(np.mean((y - model.operating_point) ** 2)) / model.info["auto"]["target_response_rms"]
    assert 0.5 < got < 2.0, got
    assert rig.samples * rig.step_size <= 60.0 + 1e-9


def test_the_pilot_keeps_a_level_that_is_right_and_is_the_validation_record():
    class Recording(_Counting):
        def play(self, drive):
            self.drives = getattr(self, "drives", []) + [np.array(drive)]
            return super().play(drive)

    rig = Recording(_oscillator(1.0))
    model = model_for_target(rig, _target(), duration_s=8.0, progress=False, excitation="white")
    ratio = model.info["auto"]["pilot_ratio"]
    assert 0.5 <= ratio <= 2.0, ratio
    played = [d for d in rig.drives if np.any(d)]
    assert not any(np.array_equal(a, b) for i, a in enumerate(played) for b in played[i + 1:])   # none twice
    assert np.isfinite(model.quality["fresh"])


def test_a_white_identification_with_low_coherence_brings_an_excitation_shaped_like_the_needed_drive(capsys, tmp_path):
    """The zoo's pad quarter car: white pad motion up to 35 Hz jacks the asymmetric damper, so the deflection is
    mostly not linear in it; the identification then uses noise with the spectrum of the drive the target needs
    (estimated through the pilot), and keeps the pilot's record for the laws that refit on records."""
    from dfid_fmi.identify.auto import COHERENCE_GATE
    from dfid_fmi.identify.model import LinearModel
    from dfid_fmi.iterate import make_law
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = _Counting(zoo_rig("quarter-car-pad"))
    target = zoo_targets("quarter-car-pad", duration_s=20.0)["broadband"]     # 10 s: coherence 0.77, no gate
    model = model_for_target(rig, target, progress=False, excitation="white")
    auto = model.info["auto"]
    assert auto["pilot_coherence"] < COHERENCE_GATE and auto["excitation"] == "drive-shaped", auto
    assert "shaped like the drive the target needs" in capsys.readouterr().err
    assert rig.samples * rig.step_size <= 60.0 + 1e-9
    h = rig.step_size

    def high_share(u):                      # share of the drive's energy above 20 Hz
        p = np.abs(np.fft.rfft(u[:, 0])) ** 2
        return p[np.fft.rfftfreq(u.shape[0], h) > 20.0].sum() / p.sum()

    # measured: 0.2 % of the shaped excitation's energy above 20 Hz, 45 % of the white pilot's (coherence 0.69 of the
    # linearization's)
    assert high_share(model.data[0]) < 0.1 * high_share(model.pilot_data[0])
    assert model.pilot_data[0].shape[0] == model.pilot_data[1].shape[0]
    law = make_law("lure-model", rig=rig.rig, model=model)
    assert len(law.id_data) == 2
    model.save(tmp_path / "m.npz")
    again = LinearModel.load(tmp_path / "m.npz")
    assert all(np.array_equal(a, b) for a, b in zip(again.pilot_data, model.pilot_data))


def test_a_shaped_excitation_that_makes_the_rig_fail_is_retried_at_half_the_level(capsys):
    """With white identification, as the white one is: the pad quarter car's drive-shaped excitation (the longest drive it is played, 24 450
    rows) fails on its first play; the identification plays it again at half the level, and says so."""
    from dfid_fmi.errors import StepError
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    class FailsOnTheFirstLongDrive(_Counting):
        failed = None

        def play(self, drive):
            if self.failed is None and np.shape(drive)[0] > 20_000:
                self.failed = np.array(drive)
                raise StepError("the actuator tripped", step=100, time=100 * self.step_size, status="error")
            return super().play(drive)

    rig = FailsOnTheFirstLongDrive(zoo_rig("quarter-car-pad"))
    target = zoo_targets("quarter-car-pad", duration_s=20.0)["broadband"]
    model = model_for_target(rig, target, progress=True, excitation="white")
    auto = model.info["auto"]
    assert auto["excitation"] == "drive-shaped" and auto["retries"] == 1, auto
    assert rig.failed is not None and np.array_equal(model.data[0], 0.5 * rig.failed)
    assert "retrying at half the level" in capsys.readouterr().err


# --------------------------------------------------------------------------- identification at the test's level

def test_the_test_level_excitation_has_the_spectrum_and_level_of_the_needed_drive(capsys):
    """The default identification: the excitation's spectrum follows the exact drive's (the drive that makes
    the target), its RMS is within the level match of the exact drive's, the validation record is played first
    (and not twice), and everything fits the budget."""
    from dfid_fmi.identify.auto import LEVEL_MATCH
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    class Recording(_Counting):
        def play(self, drive):
            self.drives = getattr(self, "drives", []) + [np.array(drive)]
            return super().play(drive)

    zt = zoo_targets("valve", duration_s=20.0)
    rig = Recording(zoo_rig("valve"))
    model = model_for_target(rig, zt["paper-like"], progress=True, excitation="test-level")
    assert model.info["auto"]["excitation"] == "test-level"
    err = capsys.readouterr().err
    assert "estimates the drive the target needs" in err and "predicts the fresh validation record" in err
    exact, u = zt.drives["paper-like"][:, 0], model.data[0][:, 0]
    h = rig.step_size

    def band_shares(x):                     # energy share in 0-1, 1-2, 2-4, 4-8 Hz
        p = np.abs(np.fft.rfft(x - x.mean())) ** 2
        f = np.fft.rfftfreq(x.size, h)
        return np.array([p[(f >= a) & (f < b)].sum() for a, b in ((0, 1), (1, 2), (2, 4), (4, 8))]) / p.sum()

    np.testing.assert_allclose(band_shares(u), band_shares(exact), atol=0.1)
    on = u != 0
    ratio = np.sqrt(np.mean(u[on] ** 2)) / np.sqrt(np.mean(exact ** 2))
    assert 1 / (1.5 * LEVEL_MATCH) < ratio < 1.5 * LEVEL_MATCH, ratio
    played = [d for d in rig.drives if np.any(d)]
    assert not any(np.array_equal(a, b) for i, a in enumerate(played) for b in played[i + 1:])   # none twice
    main = next(i for i, d in enumerate(played) if np.array_equal(d, model.data[0]))
    assert main == len(played) - 1 and played[main - 1].shape[0] < u.size / 2   # the validation record came first
    assert rig.samples * h <= model.info["auto"]["budget_s"] + 1e-9


def test_the_test_level_excitation_is_rescaled_when_the_pilot_misjudges_the_gain(capsys):
    """The friction carriage sticks at the low-level pilot (its gain looks small), so the pilot's inverse asks for
    too much drive; the validation record, played first, measures the response's level and the excitation is
    scaled to the target's."""
    from dfid_fmi.identify.auto import LEVEL_MATCH
    from dfid_fmi.identify.narx import identification_data
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    rig = _Counting(zoo_rig("friction"))
    target = zoo_targets("friction", duration_s=10.0)["paper-like"]
    model = model_for_target(rig, target, progress=True, excitation="test-level")
    auto = model.info["auto"]
    ratio, scale = auto["level_ratio"], auto["level_scale"]
    if scale != 1.0:
        assert not 1 / LEVEL_MATCH <= ratio <= LEVEL_MATCH and "the excitation plays at" in capsys.readouterr().err
    _, y = identification_data(rig.rig, model)
    got = np.sqrt(np.mean((y - model.operating_point) ** 2)) / auto["target_response_rms"]
    assert 1 / 1.6 < got < 1.6, (got, ratio, scale)
    assert rig.samples * rig.step_size <= auto["budget_s"] + 1e-9


@pytest.mark.parametrize("name, kind, expected", [("road-2post", "mild", "test-level"), ("valve", "paper-like", "test-level"),
                                                   ("bouc-wen", "paper-like", "band-limited white")])
def test_auto_identifies_at_the_test_level_where_white_noise_would_reach_the_tests_drive(capsys, name, kind, expected):
    """White noise matched to the response's RMS drives the two-post road simulator several times the drive its
    acceleration target needs (most of it where the target needs little), and the valve about the drive it needs
    but with another spectrum, so the default identification takes the test-level excitation there; the Bouc-Wen
    mount's white level is a fraction of the drive it needs, and stays white. The probe is played once either
    way."""
    from dfid_fmi.identify.auto import LEVEL_GATE
    from dfid_fmi.zoo import zoo_rig, zoo_targets

    class Recording(_Counting):
        def play(self, drive):
            self.lengths = getattr(self, "lengths", []) + [np.shape(drive)[0]]
            return super().play(drive)

    rig = Recording(zoo_rig(name))
    model = model_for_target(rig, zoo_targets(name, duration_s=10.0)[kind], progress=True)
    assert model.info["auto"]["excitation"] == expected
    err = capsys.readouterr().err
    said = "identifying at the test's level and spectrum instead" in err
    assert said == (expected == "test-level")
    assert not said or f"(at least {LEVEL_GATE:g} x)" in err
    probe_len = rig.lengths[0]
    assert rig.lengths.count(probe_len) == 1 + 2 * len(rig.inputs)       # rest, then + and - per input: once
    assert rig.samples * rig.step_size <= model.info["auto"]["budget_s"] + 1e-9
