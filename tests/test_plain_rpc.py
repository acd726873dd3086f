"""The plain-RPC reference loop (dfid_fmi.experiments.plain_rpc): identification, update law, loop."""

import json

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.experiments.plain_rpc import (PlainRPC, RecordingRig, default_budget_s, identify_plain_rpc,
                                            plain_rpc)
from dfid_fmi.iterate import LAWS, DriveLimits
from dfid_fmi.zoo import zoo_rig, zoo_targets

PLANT, KIND = "delay", "broadband"


@pytest.fixture(scope="module")
def rig():
    return zoo_rig(PLANT)


@pytest.fixture(scope="module")
def targets():
    return zoo_targets(PLANT, duration_s=10.0)


@pytest.fixture(scope="module")
def ident(rig, targets):
    return identify_plain_rpc(rig, targets[KIND])


def _db(a, b):
    return 10 * np.log10(np.sum(a * a) / np.sum(b * b))


def test_converges_in_few_tests_towards_the_exact_drive(rig, targets, ident):
    target, exact = targets[KIND], targets.drives[KIND]
    out = plain_rpc(rig, target, beta=1.0, identification=ident, max_iter=5, keep_responses=True)
    res = out.result
    assert res.converged and res.iterations_to_threshold <= 2
    k = exact.shape[0] - 100          # the last 20 ms of drive act after the record's end (the delay)
    assert _db(res.drive[:k] - exact[:k], exact[:k]) < -35.0
    assert res.law["law"] == "plain-rpc" and res.law["band_used_hz"] == ident.model.info["band_hz"]


def test_half_step_halves_the_first_correction(rig, targets, ident):
    target = targets[KIND]
    drives = {}
    for beta in (0.5, 1.0):
        out = plain_rpc(rig, target, beta=beta, identification=ident, max_iter=1, keep_responses=True,
                        threshold_db=-200.0)
        assert not np.any(out.result.drives[0])                    # the first test is the rest
        drives[beta] = out.result.drives[1]
    np.testing.assert_allclose(drives[0.5], 0.5 * drives[1.0], rtol=0, atol=1e-12 * np.max(np.abs(drives[1.0])))
    # the first drive is β H⁺ (target − the response at rest)
    law = PlainRPC(step=1.0)
    law.setup(ident.model, target)
    rest = rig.play(np.zeros((target.shape[0], 1)))
    np.testing.assert_allclose(drives[1.0], law.correction(None, target - rest), rtol=0, atol=1e-12)


def test_identification_budget_and_drive_limits(rig, targets):
    target, exact = targets[KIND], targets.drives[KIND]
    amp = 0.5 * float(np.max(np.abs(exact)))                       # tighter than the drive the target needs
    limits = DriveLimits(amplitude=amp)
    played = []

    class Checking(RecordingRig):
        def play(self, drive, *args, **kwargs):
            played.append(np.array(drive))
            return super().play(drive, *args, **kwargs)

    checking = Checking(rig)
    ident = identify_plain_rpc(checking, target, limits=limits)
    assert default_budget_s(rig) == pytest.approx(60.0)
    assert ident.rig_time_s <= default_budget_s(rig) + 1e-9
    assert ident.rig_time_s == pytest.approx(checking.rig_time_s) and ident.plays == checking.plays == len(played)
    assert all(np.max(np.abs(u)) <= amp * (1 + 1e-12) for u in played)
    assert ident.peak_ratio is not None and 0.5 < ident.peak_ratio <= 1.0 + 1e-12   # the excitation reaches them
    n_ident = len(played)
    out = plain_rpc(checking, target, beta=1.0, identification=ident, limits=limits, max_iter=3)
    assert len(played) > n_ident
    assert all(np.max(np.abs(u)) <= amp * (1 + 1e-12) for u in played[n_ident:])
    assert out.test_peak_ratio is not None and out.test_peak_ratio <= 1.0 + 1e-12
    assert out.peak_ratio == max(ident.peak_ratio, out.test_peak_ratio)
    short = identify_plain_rpc(rig, target, budget_s=30.0)
    assert short.rig_time_s <= 30.0 + 1e-9
    with pytest.raises(DfidConfigError, match="budget"):
        identify_plain_rpc(rig, target, budget_s=15.0)


# --------------------------------------------------------------------------- the update-law contract

def test_not_a_registered_law():
    assert PlainRPC.name not in LAWS and PlainRPC not in LAWS.values()


def test_options_are_settings_and_validate():
    opts = PlainRPC.options()
    assert "step" in opts and "epsilon" in opts
    assert not set(PlainRPC.objects) & set(opts)
    PlainRPC.validate_options({})
    json.dumps(opts)


def test_unknown_option_raises_naming_it(ident, rig):
    with pytest.raises(DfidConfigError, match="'bogus' is not an option of the plain-rpc law") as info:
        PlainRPC.from_options({"bogus": 1}, rig=rig, model=ident.model)
    assert info.value.field == "bogus"


@pytest.mark.parametrize("step", [0.0, -1.0, float("nan"), float("inf"), "big", 2.5])
def test_step_is_range_checked(step):
    with pytest.raises(DfidConfigError, match="step") as info:
        PlainRPC.validate_options({"step": step})
    assert info.value.field == "step"


@pytest.mark.parametrize("bad", [{"epsilon": 0.0}, {"epsilon": -1e-3}, {"band_hz": (5.0, 1.0)}])
def test_bad_settings_raise(bad):
    with pytest.raises(DfidConfigError):
        PlainRPC.validate_options(bad)


def test_correction_shape_and_describe(ident, rig, targets):
    target = targets[KIND]
    law = PlainRPC.from_options({"step": 0.7, "epsilon": 1e-4}, rig=rig, model=ident.model)
    mask = np.ones((target.shape[0], 1))
    law.setup(ident.model, target, mask)
    assert law.mask is mask
    error = target - rig.play(np.zeros((target.shape[0], 1)))
    delta = law.correction(np.zeros((target.shape[0], 1)), error)
    assert delta.shape == (target.shape[0], 1) and np.all(np.isfinite(delta)) and np.any(delta != 0)
    described = json.loads(json.dumps(law.describe()))
    assert described["law"] == "plain-rpc" and described["step"] == 0.7 and described["epsilon"] == 1e-4
    with pytest.raises(DfidConfigError, match="band"):                 # a band the model's grid does not reach
        PlainRPC(band_hz=(600.0, 700.0)).setup(ident.model, target)


def test_several_channels_and_a_model_of_taps():
    """A 2x2 plant's identification and correction, and a LinearModel without a measured H1 (its taps' FRF)."""
    from dfid_fmi.identify import LinearModel

    rig = zoo_rig("coupled-2x2")
    target = zoo_targets("coupled-2x2", duration_s=10.0)["paper-like"]
    ident = identify_plain_rpc(rig, target)
    assert ident.model.frf.shape[1:] == (2, 2) and ident.rig_time_s <= default_budget_s(rig) + 1e-9
    law = PlainRPC()
    law.setup(ident.model, target)
    error = target - rig.play(np.zeros((target.shape[0], 2)))
    delta = law.correction(None, error)
    assert delta.shape == (target.shape[0], 2) and np.all(np.isfinite(delta))
    # a linear model on its own FIR: the correction inverts it (one step on the model itself)
    taps = LinearModel(taps=ident.model.taps, step_size=rig.step_size, inputs=rig.inputs, outputs=rig.outputs,
                       info={"band_hz": ident.model.info["band_hz"]})
    law = PlainRPC(epsilon=1e-8)
    law.setup(taps, target)
    assert law.frame >= taps.n_taps
    dev = target - target.mean(axis=0)
    step = law.correction(None, dev)
    assert _db(dev - taps.predict(step, deviation=True), dev) < -20.0
