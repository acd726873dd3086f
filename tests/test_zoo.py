"""The zoo of held-out plants: rest, units/docs, exact targets, band shares, and physics checks."""

import pickle

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError, StepError, VariableError
from dfid_fmi.targets import band_energy_shares
from dfid_fmi.zoo import TARGET_KINDS, ZOO, ZooTargets, zoo_rig, zoo_targets

NAMES = sorted(ZOO)
#: the plants with the default target kinds (paper-like, broadband); the lab plants: tests/test_zoo_labs.py
CLASSIC = sorted(n for n, zp in ZOO.items() if set(zp.kinds) == set(TARGET_KINDS))
NONLINEAR = [n for n in NAMES if not ZOO[n].linear]
H = 0.001


def _rest(name, outputs=None):
    zp = ZOO[name]
    return np.array([zp.rest[o] for o in (outputs or zp.outputs)])


def _dynamic(name, y):
    return np.asarray(y) - _rest(name)


def test_registry_holds_the_nine_families():
    expected = {"lightly-damped", "delay", "bump-stop", "asym-damper", "bouc-wen", "friction", "valve",
                "quarter-car-pad", "coupled-2x2"}
    assert expected <= set(ZOO) and len(ZOO) >= 9
    for name, zp in ZOO.items():
        assert zp.name == name
        assert len(zp.outputs) == len(zp.inputs) and set(zp.outputs) <= set(zp.plant.outputs)
        assert set(zp.rest) == set(zp.plant.outputs)
        assert set(zp.response_rms) == set(zp.kinds) and zp.plant.default_step_size == zp.step_size
    assert len(CLASSIC) == 9 and all(ZOO[n].step_size == H for n in CLASSIC)
    assert ZOO["coupled-2x2"].inputs == ("F1", "F2")


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_zero_drive_keeps_the_plant_at_rest(name):
    rig = zoo_rig(name, outputs="all")
    y = rig.play(np.zeros((3000, len(rig.inputs))))
    np.testing.assert_array_equal(y, np.tile(_rest(name, rig.outputs), (3000, 1)))


@pytest.mark.parametrize("name", NAMES)
def test_units_and_docs_for_every_channel_and_parameter(name):
    zp = ZOO[name]
    plant = zp.plant
    for ch in (*plant.inputs, *plant.outputs, *plant.parameters):
        unit = plant.units.get(ch)
        assert unit, f"{name}: no unit for {ch!r}"
        assert f"``{ch} [{unit}]``" in zp.doc, f"{name}: {ch} [{unit}] is not documented"
    assert "Physical meaning" in zp.doc and zp.description and zp.nonlinearity
    assert {1, 2} <= set(plant.failures)


@pytest.mark.slow
@pytest.mark.parametrize("name", CLASSIC)
def test_targets_are_reproduced_bit_exactly_by_their_drives(name):
    zp = ZOO[name]
    tg = zoo_targets(name)
    assert isinstance(tg, ZooTargets) and set(tg) == set(TARGET_KINDS) and tg.outputs == zp.outputs
    rig = zoo_rig(name)
    everything = zoo_rig(name, outputs="all")
    for kind in TARGET_KINDS:
        drive, target = tg.drives[kind], tg.targets[kind]
        assert drive.shape == (20000, len(zp.inputs)) and target.shape == (20000, len(zp.outputs))
        assert np.all(drive[0] == 0.0) and np.all(drive[-1] == 0.0)
        np.testing.assert_array_equal(target[0], _rest(name))
        np.testing.assert_array_equal(rig.play(drive), target)
        assert np.all(np.isfinite(everything.play(drive)))
        level = np.sqrt(np.mean(_dynamic(name, target) ** 2, axis=0))
        np.testing.assert_allclose(level, zp.response_rms[kind], rtol=0.03)
    np.testing.assert_array_equal(zoo_targets(name)["broadband"], tg["broadband"])


@pytest.mark.parametrize("name", NAMES)
def test_rigs_pickle_and_invalid_sub_steps_fail(name):
    rig = zoo_rig(name, outputs="all")
    drive = np.zeros((50, len(rig.inputs)))
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(rig)).play(drive), rig.play(drive))
    for n_sub in (0, -1):
        with pytest.raises(StepError):
            zoo_rig(name, nSubSteps=n_sub).play(drive)


def test_targets_depend_on_the_seed_and_check_the_name():
    a, b = zoo_targets("delay", seed=0), zoo_targets("delay", seed=1)
    assert not np.allclose(a["paper-like"], b["paper-like"])
    with pytest.raises(DfidConfigError):
        zoo_targets("no-such-plant")


@pytest.mark.parametrize("name", CLASSIC)
def test_band_shares(name):
    tg = zoo_targets(name)
    paper = band_energy_shares(tg["paper-like"], H, edges_hz=(0, 4, 8, 32)).to_numpy()
    broad = band_energy_shares(tg["broadband"], H, edges_hz=(0, 4, 8, 32)).to_numpy()
    assert paper[0] >= 0.99                         # ≈ 99 % of the dynamic energy below 4 Hz
    assert broad[1:].sum() >= 0.25 and broad[2] >= 0.08 and broad[3] < 0.005   # content to 15–20 Hz


@pytest.mark.parametrize("name", CLASSIC)
def test_nonlinear_at_the_target_level(name):
    tg = zoo_targets(name)
    rig = zoo_rig(name)
    for kind in TARGET_KINDS:
        once = _dynamic(name, tg[kind])
        twice = _dynamic(name, rig.play(2.0 * tg.drives[kind]))
        rel = np.linalg.norm(twice - 2.0 * once) / np.linalg.norm(2.0 * once)
        if ZOO[name].linear:
            assert rel < 1e-9
        else:
            assert rel > 0.01, f"{name} {kind}: only {rel:.4f} from linear"


def test_delay_pulse_response_starts_20_ms_late():
    pulse = np.zeros((300, 1))
    pulse[50] = 1.0
    first = np.flatnonzero(zoo_rig("delay").play(pulse)[:, 0])[0]
    assert first - 50 == 21                       # 1 step (displacement) + 20 steps of delay
    no_delay = np.flatnonzero(zoo_rig("delay", tau=0.0).play(pulse)[:, 0])[0]
    assert (first - no_delay) * H == pytest.approx(0.020)


def test_lightly_damped_first_mode_damping_is_002():
    drive = np.zeros((6000, 1))
    drive[10] = 1000.0
    x = zoo_rig("lightly-damped").play(drive)[20:, 0]
    order = 4                                      # Prony: the free decay is an AR(4) sequence
    rows = np.column_stack([x[order - i - 1:len(x) - i - 1] for i in range(order)])
    coef = np.linalg.lstsq(rows, x[order:], rcond=None)[0]
    s = np.log(np.roots(np.r_[1.0, -coef]).astype(complex)) / H
    s = s[s.imag > 0]
    first = s[np.argmin(np.abs(s))]
    assert np.abs(first) / (2 * np.pi) == pytest.approx(5.78, abs=0.05)
    assert -first.real / np.abs(first) == pytest.approx(0.02, abs=0.001)


def test_valve_saturates_on_some_broadband_samples():
    tg = zoo_targets("valve")
    rig = zoo_rig("valve", outputs=["x", "cmd", "spool"])
    broad = rig.play(tg.drives["broadband"])
    saturated = np.mean(np.abs(broad[:, 1]) > 1.0)
    assert 0.0 < saturated < 0.10
    assert np.max(np.abs(broad[:, 2])) <= 1.0
    assert np.mean(np.abs(rig.play(tg.drives["paper-like"])[:, 1]) > 1.0) < 0.01


def test_pad_quarter_car_has_no_static_gain():
    n = 12000
    ramp = np.ones(n)
    ramp[:1000] = 0.5 - 0.5 * np.cos(np.pi * np.arange(1000) / 1000)
    y = zoo_rig("quarter-car-pad", outputs=["defl", "zs", "zu"]).play(0.05 * ramp[:, None])
    assert abs(y[-1, 0]) < 1e-6 and np.max(np.abs(y[:, 0])) > 1e-3
    np.testing.assert_allclose(y[-1, 1:], 0.05, atol=1e-6)


def test_rectifying_dampers_jack_down_and_stops_are_hit():
    for name in ("asym-damper", "quarter-car-pad"):
        assert np.mean(zoo_targets(name)["paper-like"][:, 0]) < -1e-3
    y = zoo_targets("bump-stop")["paper-like"][:, 0]
    assert 0.0 < np.mean(y < -ZOO["bump-stop"].plant.parameters["gc"][1]) < 0.05


def test_zoo_rig_options_and_failures():
    assert zoo_rig("valve", outputs="all").outputs == ZOO["valve"].plant.outputs
    assert zoo_rig("coupled-2x2").outputs == ("y1", "y2")
    with pytest.raises(DfidConfigError):
        zoo_rig("no-such-plant")
    with pytest.raises(VariableError):
        zoo_rig("delay", no_such_parameter=1.0)
    with pytest.raises(StepError):
        zoo_rig("delay", tau=0.0105).play(np.zeros((10, 1)))       # not a whole number of steps
    with pytest.raises(StepError) as err:
        zoo_rig("bump-stop").play(np.full((200, 1), 1e9))
    assert err.value.partial_response.shape[1] == 1
