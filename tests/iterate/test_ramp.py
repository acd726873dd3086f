"""Level ramp-up: start below the target's level, raise it each time a level passes."""

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.iterate import InverseFRF, run_dfid
from dfid_fmi.iterate.loop import ramp_levels


def test_levels_rise_to_full_level():
    assert ramp_levels((-12, 3)) == [-12, -9, -6, -3, 0]
    assert ramp_levels((-10, 3)) == [-10, -7, -4, -1, 0]
    for bad in ((0, 3), (-12, 0), (-12, -3), ("x", 3), (-12,)):
        with pytest.raises(DfidConfigError):
            ramp_levels(bad)


def test_each_level_is_judged_on_its_own_target_and_the_drive_is_scaled_between(linear_rig, model, target):
    res = run_dfid(linear_rig, target, InverseFRF(1.0), model=model, ramp=(-12, 6), max_iter=20, keep_responses=True,
                   threshold_db=-30)
    log = res.log
    levels = log["level_db"].to_numpy()
    assert list(dict.fromkeys(levels)) == [-12.0, -6.0, 0.0]
    assert np.all(np.diff(levels) >= 0)
    first = int(np.argmax(levels == -6.0))
    # the level passed just before the step, and the first drive of the new level is the last one scaled by 6 dB
    assert log["nee_dyn_db"].iloc[first - 1] <= -30
    np.testing.assert_allclose(res.drives[first], res.drives[first - 1] * 10 ** (6 / 20), rtol=0, atol=1e-12)
    assert "level -6 dB" in res.events[first]
    # the result is the full level's: converged there, best drive from a full-level test
    assert res.converged and levels[res.iterations_to_threshold] == 0.0 and levels[res.best_iteration] == 0.0
    # a linear plant: the scaled drive already meets the next level almost as well
    assert log["nee_dyn_db"].iloc[first] < -25


def test_a_ramp_that_runs_out_of_tests_is_not_converged(linear_rig, model, target):
    res = run_dfid(linear_rig, target, InverseFRF(0.3), model=model, ramp=(-12, 3), max_iter=3, threshold_db=-30)
    assert not res.converged and res.iterations_to_threshold is None
    assert res.log["level_db"].max() < 0


def test_a_ramp_with_time_slices_corrects_only_inside_them(linear_rig, model, target):
    # a target that moves only inside the slice (at rest elsewhere), as a drive zeroed there needs
    t = np.arange(target.shape[0]) * 0.001
    window = np.clip(np.minimum(t - 2.2, 3.8 - t) / 0.3, 0, 1)[:, None]
    rest = model.operating_point
    local = rest + window * (target - rest)
    res = run_dfid(linear_rig, local, InverseFRF(1.0), model=model, ramp=(-6, 3), slices=[(2.0, 4.0)],
                   max_iter=15, threshold_db=-30, keep_responses=True)
    outside = (t < 1.7) | (t > 4.3)                      # beyond the slice and its 0.2 s taper
    assert all(np.all(d[outside] == 0.0) for d in res.drives)    # a zero drive scales to zero
    assert list(dict.fromkeys(res.log["level_db"])) == [-6.0, -3.0, 0.0]
    assert res.converged
