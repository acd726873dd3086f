"""One contract for every registered update law (see dfid_fmi/iterate/base.py)."""

import json

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.iterate import LAWS, make_law


@pytest.fixture(scope="module")
def model(linear_rig):
    """An identified model: it carries its identification record and band (the laws that refit need them)."""
    from dfid_fmi.identify import identify

    return identify(linear_rig, "ls", rms=900.0, band_hz=(0, 40), duration_s=10.0, n_taps=1000, validate=False)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_unknown_option_raises_naming_it(name, linear_rig, model):
    with pytest.raises(DfidConfigError, match="'bogus' is not an option of the") as info:
        make_law(name, rig=linear_rig, model=model, bogus=1)
    assert info.value.field == "bogus"


@pytest.mark.parametrize("name", sorted(LAWS))
@pytest.mark.parametrize("step", [0.0, -1.0, float("nan"), float("inf"), "big"])
def test_step_is_range_checked(name, step):
    with pytest.raises(DfidConfigError, match="step") as info:
        LAWS[name].validate_options({"step": step})
    assert info.value.field == "step"


@pytest.mark.parametrize("name", sorted(LAWS))
def test_options_are_settings_and_validate(name):
    cls = LAWS[name]
    opts = cls.options()
    assert "step" in opts
    assert not set(cls.objects) & set(opts)
    cls.validate_options({})                      # the defaults are valid
    json.dumps(opts)                              # settings only: no arrays or models


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(LAWS))
def test_correction_shape_and_describe(name, linear_rig, model, target):
    law = make_law(name, rig=linear_rig, model=model)
    mask = np.ones((target.shape[0], 1))
    law.setup(model, target, mask)
    assert law.mask is mask
    drive = np.zeros((target.shape[0], 1))
    error = target - linear_rig.play(drive)
    delta = law.correction(drive, error)
    assert delta.shape == (target.shape[0], 1) and np.all(np.isfinite(delta)) and np.any(delta != 0)
    text = json.dumps(law.describe())
    assert json.loads(text)["law"] == name


def test_options_a_law_cannot_honour_raise(model, target):
    law = make_law("inverse-frf", regularization="svd")
    with pytest.raises(DfidConfigError, match="svd"):
        law.setup(model, target)
    with pytest.raises(DfidConfigError, match="step has 2 values"):
        make_law("inverse-frf", step=[1.0, 0.5]).setup(model, target)


def test_siso_laws_refuse_a_mimo_model(model, target):
    from dfid_fmi.identify import LinearModel

    taps = np.repeat(np.repeat(model.taps, 2, axis=1), 2, axis=2)
    mimo = LinearModel(taps=taps, step_size=model.step_size, inputs=("a", "b"), outputs=("c", "d"), method="x",
                       operating_point=np.zeros(2))
    two = np.hstack([target, target])
    for name in ("inverse-fir", "refit-inverse", "nonlinear-model"):
        with pytest.raises(DfidConfigError, match="single-input single-output"):
            LAWS[name]().setup(mimo, two)


def test_inverse_frf_takes_the_model_band_by_default(model, target):
    law = make_law("inverse-frf")
    law.setup(model, target)
    assert law.band_used_hz == tuple(model.info["band_hz"])
    none = make_law("inverse-frf", band_hz=None)
    none.setup(model, target)
    assert none.band_used_hz is None
    assert not np.allclose(law.correction(None, target), none.correction(None, target))
