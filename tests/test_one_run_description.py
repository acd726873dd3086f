"""The run described once: the defaults are the fields of StopRule and Rollback (the CLI reads them),
run_dfid takes those objects (the fields as keywords still work for one release, with a warning), one
default law, and a summary's law read the same from old and new run folders.
(`dfid iterate` and `dfid run` writing the same summary keys: tests/test_external.py.)"""

import warnings

import numpy as np
import pytest

from dfid_fmi import PythonRig
from dfid_fmi.iterate import DEFAULT_LAW, InverseFRF, run_dfid
from dfid_fmi.iterate.loop import Best
from dfid_fmi.iterate.stopping import Rollback, StopRule
from dfid_fmi.identify import linearize_suspension
from dfid_fmi.runner import summary_law
from dfid_fmi.targets import filtered_noise_target


@pytest.fixture(scope="module")
def plant():
    rig = PythonRig("suspension", outputs=["y"], start_values={"linear": True})
    return rig, linearize_suspension(step_size=0.001, n_taps=1000), filtered_noise_target(3.0, 0.001, cutoff_hz=4.0,
                                                                                           rms=0.01, seed=3)


def test_the_cli_defaults_are_the_stop_rules_and_the_default_law():
    from dfid_fmi.cli import build_parser

    parser = build_parser()
    stop = StopRule()
    run = parser.parse_args(["run", "--out", "x"])
    init = parser.parse_args(["iterate", "init", "--target", "t", "--model", "m", "--out", "x"])
    for args in (run, init):
        assert (args.threshold_db, args.threshold_on, args.max_iter) == (stop.threshold_db, stop.threshold_on,
                                                                         stop.max_iter)
        assert args.method == DEFAULT_LAW
    assert run.stop_rule == stop.rule


def test_the_spec_and_dfid_iterate_default_to_the_same_law():
    import inspect

    from dfid_fmi.external import iterate_init
    from dfid_fmi.spec import LawSpec

    assert LawSpec().name == DEFAULT_LAW
    assert inspect.signature(iterate_init).parameters["law"].default == DEFAULT_LAW


def test_run_dfid_takes_a_stop_rule_and_the_old_keywords_warn_and_mean_the_same(plant):
    rig, model, target = plant
    new = run_dfid(rig, target, InverseFRF(0.5), model=model, stop=StopRule(threshold_db=-np.inf, max_iter=2),
                   rollback=Rollback(margin_db=2.0))
    with pytest.warns(DeprecationWarning, match="stop=StopRule"):
        old = run_dfid(rig, target, InverseFRF(0.5), model=model, threshold_db=-np.inf, max_iter=2,
                       rollback_margin_db=2.0)
    np.testing.assert_array_equal(new.drive, old.drive)
    assert len(new.log) == len(old.log) == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # the new form warns of nothing
        run_dfid(rig, target, InverseFRF(0.5), model=model, stop=StopRule(max_iter=0))
    with pytest.raises(TypeError, match="max_iters"):
        run_dfid(rig, target, InverseFRF(0.5), model=model, max_iters=2)


def test_on_test_gets_the_best_test_by_name(plant):
    rig, model, target = plant
    seen = []
    run_dfid(rig, target, InverseFRF(0.5), model=model, stop=StopRule(threshold_db=-np.inf, max_iter=2),
             on_test=lambda it, drive, response, best: seen.append(best))
    assert all(isinstance(b, Best) for b in seen)
    assert [b.iteration for b in seen] == [0, 1, 2]          # a linear plant: every test is the best so far
    assert seen[-1].nee_db < seen[0].nee_db and seen[-1].drive.shape == (target.shape[0], 1)


def test_a_summary_names_its_law_also_in_a_folder_of_the_previous_release():
    assert summary_law({"law": "inverse-frf", "law_settings": {"law": "inverse-frf", "step": 1.0}}) == "inverse-frf"
    assert summary_law({"method": "lure-model", "law": {"law": "lure-model", "stages": "MS"}}) == "lure-model"
    assert summary_law({"status": "failed"}) is None
