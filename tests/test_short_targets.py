"""Short targets at a coarse step (issue 29, item 3): every law runs from every target-derived identification.

A target of a few dozen samples (a 20 s target at a 0.1 s step: 200 samples) gives short pilots and records:
every Welch estimate, every FIR and every law must cope, or refuse with a one-line :class:`DfidError`.
"""

import numpy as np
import pytest

from dfid_fmi.errors import DfidError
from dfid_fmi.identify.auto import model_for_target
from dfid_fmi.iterate import LAWS, make_law, run_dfid
from dfid_fmi.rig import PythonRig
from dfid_fmi.rig.python_plants import linear_plant

H = 0.1
LENGTHS = (64, 128, 200)


def _siso():
    w = 2 * np.pi * 0.5
    return PythonRig(linear_plant([[0, 1], [-w * w, -0.4 * w]], [[0], [w * w]], [[1, 0]], inputs=["u"],
                                  outputs=["y"], step_size=H))


def _mimo():
    w1, w2 = 2 * np.pi * 0.3, 2 * np.pi * 0.6
    a = [[0, 1, 0, 0], [-w1 ** 2, -0.4 * w1, 0, 0], [0, 0, 0, 1], [0, 0, -w2 ** 2, -0.4 * w2]]
    b = [[0, 0], [w1 ** 2, 0.3 * w1 ** 2], [0, 0], [0.2 * w2 ** 2, w2 ** 2]]
    return PythonRig(linear_plant(a, b, [[1, 0, 0, 0], [0, 0, 1, 0]], step_size=H))


def _target(n: int, p: int):
    t = np.arange(n) * H
    cols = [np.sin(2 * np.pi * 0.2 * t) + 0.5 * np.sin(2 * np.pi * 0.45 * t + 1), np.cos(2 * np.pi * 0.35 * t)]
    return 0.1 * np.stack(cols[:p], axis=1) * np.sin(np.pi * t / t[-1])[:, None] ** 2


_MODELS = {}


def _model(kind: str, n: int, excitation: str):
    key = (kind, n, excitation)
    if key not in _MODELS:
        rig = _siso() if kind == "siso" else _mimo()
        target = _target(n, len(rig.outputs))
        _MODELS[key] = rig, target, model_for_target(rig, target, excitation=excitation, progress=False)
    return _MODELS[key]


def _one_line(exc: Exception) -> bool:
    text = str(exc)
    return bool(text.strip()) and "\n" not in text.strip()


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("excitation", ["auto", "white", "test-level"])
@pytest.mark.parametrize("n", LENGTHS)
def test_identification_paths_give_a_model(n, excitation):
    _, target, model = _model("siso", n, excitation)
    assert model.quality["fresh"] < -20          # a linear plant: the model predicts it


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("kind,n,excitation", [("siso", n, "auto") for n in LENGTHS] +
                         [("siso", 64, "test-level"), ("mimo", 64, "white"), ("mimo", 200, "test-level")])
def test_every_law_runs_or_refuses_in_one_line(kind, n, excitation, law):
    rig, target, model = _model(kind, n, excitation)
    try:
        res = run_dfid(rig, target, make_law(law, rig=rig, model=model), model=model, max_iter=4,
                       threshold_db=-40, stop_rule="every", progress=False)
    except DfidError as exc:
        assert _one_line(exc), str(exc)
        return
    nee = res.log["nee_dyn_db"].to_numpy()
    assert np.all(np.isfinite(nee))
    assert nee.min() < nee[0] - 6                  # a linear plant: the law makes headway in four tests
