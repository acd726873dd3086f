"""Drive limits from the plant: an input's declared min/max bounds every drive the run plays
(identification and tests) unless the user bounds that input."""

import dataclasses

import numpy as np
import pytest

from dfid_fmi import FmuRig, PythonRig
from dfid_fmi.identify.auto import model_for_target
from dfid_fmi.iterate import DriveLimits, make_law, run_dfid
from dfid_fmi.zoo import ZOO, zoo_targets


class _Recording:
    """A rig proxy that keeps the smallest and largest sample of every drive played."""

    def __init__(self, rig):
        self.rig, self.low, self.high, self.plays = rig, np.inf, -np.inf, 0

    def __getattr__(self, name):
        return getattr(self.rig, name)

    def play(self, drive, *args, **kwargs):
        d = np.asarray(drive, dtype=np.float64)
        self.low, self.high, self.plays = min(self.low, d.min()), max(self.high, d.max()), self.plays + 1
        return self.rig.play(drive, *args, **kwargs)


def test_fmu_min_max_of_an_input_is_its_input_range(rewrite_fmu, tmp_path, fmu2_path):
    path = rewrite_fmu(fmu2_path, tmp_path / "ranged.fmu",
                       edit_md=lambda md: md.replace('<Real unit="N" start="0"/>',
                                                     '<Real unit="N" start="0" min="-800" max="1200"/>', 1))
    with FmuRig(path, inputs=["F"], outputs=["y"]) as rig:
        assert rig.input_range == {"F": (-800.0, 1200.0)}
        limits = DriveLimits.with_declared(None, rig)
        assert limits.bounds == {"F": (-800.0, 1200.0)}
        clipped = limits.project(np.array([[-2000.0], [0.0], [3000.0]]), rig.inputs, rig.step_size)
        np.testing.assert_array_equal(clipped[:, 0], [-800.0, 0.0, 1200.0])
    with FmuRig(fmu2_path, inputs=["F"], outputs=["y"]) as rig:
        assert rig.input_range == {}
        assert DriveLimits.with_declared(None, rig) is None


def test_a_given_limit_overrides_the_declared_range():
    class Rig:
        inputs = ("a", "b")
        input_range = {"a": (-1.0, 2.0), "b": (-5.0, 5.0)}

    limits = DriveLimits.with_declared(DriveLimits(amplitude={"a": 10.0}), Rig())
    assert limits.amplitude == {"a": 10.0} and limits.bounds == {"b": (-5.0, 5.0)}
    u = limits.project(np.array([[8.0, 8.0]]), Rig.inputs, 0.001)
    np.testing.assert_array_equal(u, [[8.0, 5.0]])
    np.testing.assert_allclose(limits.peak_ratio(np.array([[8.0, -8.0]]), Rig.inputs), [0.8, 1.6])


@pytest.mark.slow
def test_identification_and_tests_stay_inside_a_declared_range():
    """The valve's paper-like target needs a setpoint of about ±15 mm; with its actuator declared to ±12 mm,
    nothing played (probe, pilot, excitation, validation, tests) leaves that range, and the run still gets
    as close as the range allows."""
    zp = ZOO["valve"]
    plant = dataclasses.replace(zp.plant, input_range={"u": (-12.0, 12.0)})
    target = zoo_targets("valve", duration_s=10.0)["paper-like"]
    exact = zoo_targets("valve", duration_s=10.0).drives["paper-like"]
    assert np.abs(exact).max() > 12.0                      # the range binds: the exact drive is outside it
    rig = _Recording(PythonRig(plant, outputs=zp.outputs))
    model = model_for_target(rig, target, progress=False, excitation="test-level")
    assert rig.plays >= 4 and -12.0 <= rig.low and rig.high <= 12.0
    assert model.info["auto"]["limits"]["bounds"] == {"u": [-12.0, 12.0]}
    res = run_dfid(rig, target, make_law("adaptive-frf", rig=rig, model=model), model=model, max_iter=4,
                   progress=False)
    assert -12.0 <= rig.low and rig.high <= 12.0
    assert res.log["clipped[u]"].max() > 0                 # the range was applied, not merely respected
    assert res.log["nee_dyn_db"].min() < -10.0


@pytest.mark.parametrize("excitation", ["test-level", "white"])
def test_probe_pulses_respect_a_small_range(excitation):
    """A range smaller than the probe's unit pulse: the pulse is capped at a tenth of it, and no excitation
    goes beyond it."""
    zp = ZOO["delay"]
    plant = dataclasses.replace(zp.plant, input_range={"u": (-0.5, 0.5)})
    target = zoo_targets("delay", duration_s=10.0)["paper-like"] * 0.02
    rig = _Recording(PythonRig(plant, outputs=zp.outputs))
    # the white excitation at the target's level is beyond the range: refused unplayed, then halved until inside
    model = model_for_target(rig, target * (50 if excitation == "white" else 1), progress=False,
                             excitation=excitation)
    assert -0.5 <= rig.low and rig.high <= 0.5
    if excitation == "white":
        assert model.info["auto"]["retries"] >= 1
