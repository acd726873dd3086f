"""A linear plant whose pulse response outlasts the identification record (issue 29, item 2).

A 0.9 Hz mass-spring with ζ = 0.01 rings with a time constant of about 18 s: its pulse response needs minutes
to decay, far longer than the probe, the record and the 15 s target. The default identification must say
that the probe cuts the pulse response, must not call the plant nonlinear, and must give a model the
default law converges on in a few tests.
"""

import types

import numpy as np
import pytest

from dfid_fmi.identify.auto import model_for_target
from dfid_fmi.identify.auto_base import _pulse_decay
from dfid_fmi.iterate import DEFAULT_LAW, make_law, run_dfid
from dfid_fmi.rig import PythonRig
from dfid_fmi.rig.python_plants import linear_plant
from dfid_fmi.runner import _model_for
from dfid_fmi.spec import IdentificationSpec

F0, ZETA = 0.9, 0.01


def _mass_spring(h: float):
    """Force input (per unit static deflection), displacement output."""
    w = 2 * np.pi * F0
    return PythonRig(linear_plant([[0, 1], [-w * w, -2 * ZETA * w]], [[0], [w * w]], [[1, 0]], inputs=["F"],
                                  outputs=["x"], step_size=h))


def _target(h: float, seconds: float = 15.0):
    t = np.arange(int(round(seconds / h))) * h
    y = sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in ((1, 0.5, 0), (0.6, 0.9, 1), (0.4, 1.7, 2), (0.3, 2.6, .5)))
    return (0.01 * y * np.sin(np.pi * t / t[-1]) ** 2)[:, None]


def test_the_decay_of_a_cut_pulse_response_is_extrapolated():
    h = 0.01
    tau = 1 / (ZETA * 2 * np.pi * F0)
    k = np.arange(int(20 / h))
    pulse = np.exp(-k * h / tau) * np.sin(2 * np.pi * F0 * k * h)
    cut, memory = _pulse_decay(pulse)
    assert cut
    true = tau * np.log(1e4)                           # seconds to 1e-4 of the envelope
    assert 0.5 * true < memory * h / 1.25 < 2 * true
    short = np.exp(-k * h / 0.2) * np.sin(2 * np.pi * F0 * k * h)
    assert _pulse_decay(short) == (False, None)


@pytest.mark.slow
@pytest.mark.parametrize("h", [0.005])
def test_long_decay_plant_converges_from_the_default_identification(h, capsys):
    rig, target = _mass_spring(h), _target(h)
    spec = types.SimpleNamespace(model=None, identification=IdentificationSpec(),
                                 plant=types.SimpleNamespace(drive_limits=lambda: None),
                                 law=types.SimpleNamespace(name=DEFAULT_LAW, options={}))
    model = _model_for(spec, rig, target, True)
    said = capsys.readouterr().err
    assert "the probe cuts it" in said
    assert "not linear" not in said and "far from linear" not in said
    assert model.quality["fresh"] < -40
    assert model.info["auto"]["rational"]["used"]
    law = make_law(DEFAULT_LAW, rig=rig, model=model)
    res = run_dfid(rig, target, law, model=model, max_iter=4, threshold_db=-40, stop_rule="every", progress=False)
    assert res.log["nee_dyn_db"].min() <= -40
    assert int(np.argmax(res.log["nee_dyn_db"].to_numpy() <= -40)) <= 4
