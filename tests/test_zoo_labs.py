"""The zoo's lab plants (road simulators, flow-limited actuator, shaker): rest, units/docs, exact targets
within the actuators' authority, the nonlinearity's activity per target level, play time, physics checks."""

import time

import numpy as np
import pytest

from dfid_fmi.targets import band_energy_shares
from dfid_fmi.zoo import SPECTRA, ZOO, ZooTargets, zoo_rig, zoo_targets
from dfid_fmi.zoo._base import DEFAULT_KINDS, zoo_plant
from dfid_fmi.zoo.road2post import ROAD_2POST
from dfid_fmi.zoo._roadcorner import G

LABS = ("road-2post", "road-4post", "flow-actuator", "shaker")
KINDS = ("mild", "active")
#: measured share of the samples [%] on which the main nonlinearity acts (seed 0, 20 s), per target kind:
#: road simulators -- a tyre off its pad (any corner); flow-actuator -- the valve command clipped (|cmd| >= 1);
#: shaker -- the amplifier's current limit (|icmd| >= 1)
ACTIVITY_PCT = {
    "road-2post": {"mild": 0.095, "active": 1.605},
    "road-4post": {"mild": 0.075, "active": 1.515},
    "flow-actuator": {"mild": 0.085, "active": 1.345},
    "shaker": {"mild": 0.048, "active": 1.535},
}
#: bound on the play time of a 20 s record [s] (measured 0.05–0.2 s on the shared 2-core machine)
PLAY_BOUND_S = {"road-2post": 0.5, "road-4post": 1.0, "flow-actuator": 0.5, "shaker": 0.5}


def _rest(name, outputs):
    return np.array([ZOO[name].rest[o] for o in outputs])


def _rows(name, seconds=20.0):
    return int(round(seconds / ZOO[name].step_size))


def test_registered_after_the_nine_with_their_own_kinds_and_steps():
    names = list(ZOO)
    assert names[:9] == ["lightly-damped", "delay", "bump-stop", "asym-damper", "bouc-wen", "friction", "valve",
                         "quarter-car-pad", "coupled-2x2"]
    assert tuple(names[9:13]) == LABS
    for name in names[:9]:
        assert ZOO[name].kinds == DEFAULT_KINDS and ZOO[name].step_size == 0.001
    for name in LABS:
        zp = ZOO[name]
        assert tuple(zp.kinds) == KINDS and set(zp.response_rms) == set(KINDS)
        assert all(s in SPECTRA for s in zp.kinds.values())
        assert set(zp.plant.input_range) == set(zp.inputs) and zp.linear_range and not zp.linear
        assert len(zp.outputs) == len(zp.inputs) and set(zp.outputs) <= set(zp.plant.outputs)
    assert ZOO["shaker"].step_size == 0.00025 and zoo_rig("shaker").step_size == 0.00025
    assert ZOO["road-2post"].outputs == ("a_f", "a_r")
    assert ZOO["road-4post"].outputs == ("zw_fl", "zw_fr", "zw_rl", "zw_rr")


@pytest.mark.slow
@pytest.mark.parametrize("name", LABS)
def test_zero_drive_keeps_the_plant_at_rest(name):
    rig = zoo_rig(name, outputs="all")
    y = rig.play(np.zeros((3000, len(rig.inputs))))
    np.testing.assert_array_equal(y, np.tile(_rest(name, rig.outputs), (3000, 1)))
    assert not ZOO[name].activity(y).any()


@pytest.mark.parametrize("name", LABS)
def test_units_and_docs_for_every_channel_and_parameter(name):
    zp = ZOO[name]
    plant = zp.plant
    for ch in (*plant.inputs, *plant.outputs, *plant.parameters):
        unit = plant.units.get(ch)
        assert unit, f"{name}: no unit for {ch!r}"
        assert f"``{ch} [{unit}]``" in zp.doc, f"{name}: {ch} [{unit}] is not documented"
    for section in ("Physical meaning", "Channels", "Parameters"):
        assert section in zp.doc
    assert zp.description and zp.nonlinearity and {1, 2} <= set(plant.failures)


@pytest.mark.slow
@pytest.mark.parametrize("name", LABS)
def test_targets_replay_bit_for_bit_within_the_input_range(name):
    zp = ZOO[name]
    tg = zoo_targets(name)
    assert isinstance(tg, ZooTargets) and tuple(tg) == KINDS and tg.step_size == zp.step_size
    rig = zoo_rig(name)
    n = _rows(name)
    lo = np.array([zp.plant.input_range[i][0] for i in zp.inputs])
    hi = np.array([zp.plant.input_range[i][1] for i in zp.inputs])
    for kind in KINDS:
        drive, target = tg.drives[kind], tg.targets[kind]
        assert drive.shape == (n, len(zp.inputs)) and target.shape == (n, len(zp.outputs))
        assert np.all(drive[0] == 0.0) and np.all(drive[-1] == 0.0)
        np.testing.assert_array_equal(rig.play(drive), target)
        assert np.all(drive >= lo) and np.all(drive <= hi)
        assert np.all(np.max(np.abs(drive), axis=0) < 0.95 * hi), "the range clip should not be needed"
        level = np.sqrt(np.mean((target - _rest(name, zp.outputs)) ** 2, axis=0))
        np.testing.assert_allclose(level, zp.response_rms[kind], rtol=0.03)
    np.testing.assert_array_equal(zoo_targets(name)["active"], tg["active"])


@pytest.mark.parametrize("name", LABS)
def test_active_target_activates_the_nonlinearity_on_05_to_3_percent(name):
    zp = ZOO[name]
    tg = zoo_targets(name)
    rig = zoo_rig(name, outputs="all")
    share = {kind: 100.0 * zp.activity(rig.play(tg.drives[kind])).mean() for kind in KINDS}
    assert 0.5 <= share["active"] <= 3.0
    assert 0.0 < share["mild"] < share["active"] and share["mild"] < 0.5
    for kind in KINDS:
        assert share[kind] == pytest.approx(ACTIVITY_PCT[name][kind], abs=0.1), (kind, share[kind])


def test_road_simulator_valves_stay_unsaturated_and_lift_off_is_a_zero_tyre_force():
    for name in ("road-2post", "road-4post"):
        zp = ZOO[name]
        rig = zoo_rig(name, outputs="all")
        y = rig.play(zoo_targets(name).drives["active"])
        cols = [i for i, o in enumerate(zp.plant.outputs) if o.startswith("cmd")]
        assert np.mean(np.abs(y[:, cols]) >= 1.0) < 0.005          # the valves are sized for these levels
        ft = y[:, [i for i, o in enumerate(zp.plant.outputs) if o.startswith("Ft")]]
        assert ft.min() == 0.0 and np.all(ft >= 0.0)
        spool = y[:, [i for i, o in enumerate(zp.plant.outputs) if o.startswith("spool")]]
        assert np.all(np.abs(spool) <= 1.0)


@pytest.mark.parametrize("name", LABS)
def test_a_20_s_record_plays_within_its_time_bound(name):
    rig = zoo_rig(name, outputs="all")
    drive = zoo_targets(name).drives["active"]
    rig.play(drive[:100])                               # compiled (or loaded from numba's cache)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        rig.play(drive)
        best = min(best, time.perf_counter() - t0)
    assert best < PLAY_BOUND_S[name], f"{name}: {best:.3f} s"


def test_target_spectra():
    h = ZOO["road-2post"].step_size
    # 0.5–25 Hz, the wheel hop included; the body accelerations carry the dampers' harmonics above the band (the
    # force of the 3:1 damper's change-over goes straight into the acceleration): measured 2.5 % above 26 Hz
    for name, above in (("road-2post", 0.04), ("road-4post", 0.001)):
        for kind in KINDS:
            shares = band_energy_shares(zoo_targets(name)[kind], h, edges_hz=(0, 0.4, 8, 26)).to_numpy()
            assert shares[0] < 0.001 and shares[3] < above and shares[2] > 0.1, (name, kind, shares)
    h = ZOO["shaker"].step_size
    shares = band_energy_shares(zoo_targets("shaker")["mild"], h, edges_hz=(0, 4, 100, 510, 2000)).to_numpy()
    assert shares[0] < 0.01 and shares[3] < 0.01 and shares[2] > 0.5          # 5–500 Hz, flat


def test_road_2post_rests_on_its_static_loads_and_controls_accelerations():
    p = ROAD_2POST.plant.parameters
    ms, a, b = p["ms"][1], p["a"][1], p["b"][1]
    assert ROAD_2POST.rest["Ft_f"] == pytest.approx(ms * G * b / (a + b) + p["mwf"][1] * G)
    assert ROAD_2POST.rest["Ft_r"] == pytest.approx(ms * G * a / (a + b) + p["mwr"][1] * G)
    n = 8000                                  # both posts up by 20 mm, held: the car rises, its acceleration dies out
    ramp = np.ones(n)
    ramp[:1000] = 0.5 - 0.5 * np.cos(np.pi * np.arange(1000) / 1000)
    y = zoo_rig("road-2post", outputs=["a_f", "a_r", "x_f", "zw_f", "z"]).play(20.0 * np.column_stack([ramp, ramp]))
    assert np.max(np.abs(y[:1500, 0])) > 0.1 and np.all(np.abs(y[-1, :2]) < 1e-3)
    np.testing.assert_allclose(y[-1, 2:], 20.0, atol=0.05)


def test_road_4post_spindles_follow_their_posts_below_the_wheel_hop():
    n = 6000
    ramp = np.ones(n)
    ramp[:1000] = 0.5 - 0.5 * np.cos(np.pi * np.arange(1000) / 1000)
    rig = zoo_rig("road-4post", outputs=["zw_fl", "zw_fr", "zw_rl", "zw_rr", "phi", "Ft_fl", "Ft_rl"])
    y = rig.play(10.0 * np.column_stack([ramp, -ramp, ramp, -ramp]))                  # a roll input, held
    np.testing.assert_allclose(y[-1, :4], [10.0, -10.0, 10.0, -10.0], atol=0.05)
    assert y[-1, 4] == pytest.approx(0.020 / ZOO["road-4post"].plant.parameters["tw"][1], rel=0.01)   # left up
    y = rig.play(10.0 * np.column_stack([ramp, -ramp, 0 * ramp, 0 * ramp]))           # a warp: the body resists it
    assert 8.0 < y[-1, 0] < 9.9 and y[-1, 5] - ZOO["road-4post"].rest["Ft_fl"] > 100.0
    assert y[-1, 6] - ZOO["road-4post"].rest["Ft_rl"] < -100.0                     # ... the diagonal unloads


def test_shaker_current_limit_and_flow_actuator_speed_limit():
    y = zoo_rig("shaker", outputs=["i", "icmd"]).play(np.full((400, 1), 10.0))
    assert y[-1, 0] == pytest.approx(30.0) and np.max(y[:, 0]) <= 30.0 and y[-1, 1] == pytest.approx(2.0)
    y = zoo_rig("flow-actuator", outputs=["x", "v", "cmd"]).play(np.full((400, 1), 10.0))
    p = ZOO["flow-actuator"].plant.parameters
    v_max = p["Qn"][1] / np.sqrt(0.5 * p["dpn"][1]) * np.sqrt(p["pS"][1] - p["pT"][1]) / p["A"][1]
    assert 150.0 < np.max(y[:, 1]) < 1e3 * v_max and np.max(y[:, 2]) > 1.0    # mm/s: the valve's flow limit


def test_activity_and_kinds_are_checked():
    with pytest.raises(ValueError):
        ZOO["shaker"].activity(np.zeros((10, 2)))
    with pytest.raises(ValueError):
        zoo_plant("x", None, "", inputs={"u": "1"}, outputs={"y": "1"}, parameters={}, n_sub=1, controlled=("y",),
                  description="", nonlinearity="", travel=(1.0,), drive_rms=(1.0,), response_rms={"mild": (1.0,)},
                  kinds={"mild": "road", "active": "road"})
