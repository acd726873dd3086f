"""The run specification: validation on build (errors name the field) and one execute for all."""

import json

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.iterate.stopping import Rollback, StopRule
from dfid_fmi.runner import execute
from dfid_fmi.spec import IdentificationSpec, LawSpec, PlantSpec, RunSpec, TargetSpec, resolve_fmu


@pytest.fixture(scope="module")
def target_csv(tmp_path_factory):
    from dfid_fmi.io import write_timeseries_csv
    from dfid_fmi.targets import filtered_noise_target

    d = filtered_noise_target(4.0, 0.001, cutoff_hz=4.0, rms=0.01, seed=5)
    return write_timeseries_csv(tmp_path_factory.mktemp("t") / "t.csv", np.arange(len(d)) * 0.001, d, ["y"])


@pytest.mark.parametrize("make, field", [
    (lambda: PlantSpec("nowhere.fmu"), "fmu"),
    (lambda: PlantSpec("suspension", outputs=["z"]), "outputs"),
    (lambda: PlantSpec("suspension", inputs=["y"]), "inputs"),
    (lambda: PlantSpec("suspension", start={"m": "heavy"}), "start.m"),
    (lambda: PlantSpec("suspension", start={"mass": 1.0}), "start.mass"),
    (lambda: PlantSpec("suspension", step_size=-1e-3), "step_size"),
    (lambda: PlantSpec("suspension", limits={"amplitude": -3}), "limits.amplitude"),
    (lambda: PlantSpec("suspension", inputs=["F"], limits={"rate": {"G": 1.0}}), "limits.rate.G"),
    (lambda: TargetSpec(), "file"),
    (lambda: TargetSpec(preset="gravel"), "preset"),
    (lambda: TargetSpec(file="missing.csv"), "file"),
    (lambda: IdentificationSpec(method="magic"), "method"),
    (lambda: IdentificationSpec(rms=-100.0), "rms"),
    (lambda: IdentificationSpec(rms=float("nan")), "rms"),
    (lambda: IdentificationSpec(band_hz=(40, 0)), "band_hz"),
    (lambda: IdentificationSpec(n_taps=0), "n_taps"),
    (lambda: LawSpec("magic"), "law"),
    (lambda: LawSpec("pt-fxlms", {"step": "big"}), "step"),
    (lambda: LawSpec("inverse-frf", {"epsilon": 0}), "epsilon"),
    (lambda: LawSpec("pt-fxlms", {"mu": 1}), "mu"),
    (lambda: StopRule(max_iter=-1), "max_iter"),
    (lambda: StopRule(threshold_on="mean"), "threshold_on"),
    (lambda: StopRule(damage_band=(1.2, 2.0)), "damage_band"),
    (lambda: Rollback(min_scale=2.0), "min_scale"),
])
def test_every_field_is_validated_with_its_name(make, field):
    with pytest.raises(DfidConfigError) as info:
        make()
    assert info.value.field == field
    assert field.split(".")[0] in str(info.value)


def test_run_spec_checks_its_own_fields(target_csv):
    plant, target = PlantSpec("suspension"), TargetSpec(file=str(target_csv))
    for kwargs, field in (({"drive_format": "xls"}, "drive_format"), ({"slices": [(3, 2)]}, "slices"),
                          ({"model": "nope.npz"}, "model"), ({"noise_db": "loud"}, "noise_db"),
                          ({"stop": StopRule(damage_band=(0.9, 1.1)), "damage_exponent": None}, "damage_band")):
        with pytest.raises(DfidConfigError) as info:
            RunSpec(plant=plant, target=target, **kwargs)
        assert info.value.field == field
    spec = RunSpec(plant=plant, target=target)
    assert spec.plant.outputs == ("y",)            # from the target file's columns
    json.dumps(spec.to_dict())


def test_resolve_fmu_finds_bundled_names_and_files(tmp_path):
    p = resolve_fmu("suspension")
    assert p.is_file() and p.suffix == ".fmu"
    assert resolve_fmu(p.name, base_dir=p.parent) == p


def test_execute_writes_every_output(target_csv, tmp_path):
    spec = RunSpec(plant=PlantSpec("suspension", inputs=["F"]), target=TargetSpec(file=str(target_csv)),
                   law=LawSpec("inverse-frf"), identification=IdentificationSpec(duration_s=10.0),
                   stop=StopRule(max_iter=6, threshold_on="nee_dyn", threshold_db=-30), drive_format="drv")
    outcome = execute(spec, tmp_path / "run", progress=False)
    for name in ("log.csv", "drive.csv", "response.csv", "target.csv", "model.npz", "summary.json", "drive.drv"):
        assert (tmp_path / "run" / name).is_file(), name
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary == json.loads(json.dumps(outcome.summary, default=float))
    assert summary["status"] == "converged" and summary["threshold_on"] == "nee_dyn"
    assert summary["best_nee_dyn_db"] <= -30
    from dfid_fmi.rpc import read_rpc

    *_, units = read_rpc(tmp_path / "run" / "drive.drv")
    assert list(units) == ["N"]                     # the FMU's unit of F


def test_array_start_values_as_lists_like_toml_arrays():
    from dfid_fmi import bundled_fmu

    fmu = str(bundled_fmu("statespace3", 3))
    spec = PlantSpec(fmu, inputs=["u[1]", "u[2]"], outputs=["y[2]"], start={"D": [0.0, 0.0, 0.0, 0.0]})
    assert spec.inputs == ("u[1]", "u[2]")
    with pytest.raises(DfidConfigError, match="must hold 4 values") as info:
        PlantSpec(fmu, start={"D": [0.0, 0.0]})
    assert info.value.field == "start.D"
    with pytest.raises(DfidConfigError) as info:
        PlantSpec(fmu, outputs=["y[3]"])
    assert info.value.field == "outputs"


def test_a_rectifying_output_is_named_when_the_model_is_identified(capsys):
    """The run says which outputs' mean the linear model does not explain, and what the law does about it."""
    from types import SimpleNamespace

    from dfid_fmi.runner import _say_rectifying
    from dfid_fmi.spec import LawSpec

    model = SimpleNamespace(outputs=("y1", "y2"), info={"unexplained_mean_db": [-15.1, -80.0]})
    _say_rectifying(SimpleNamespace(law=LawSpec()), model)
    err = capsys.readouterr().err
    assert "y1 by -15.1 dB" in err and "y2" not in err and "may overshoot it" in err
    assert "lure-model's Lur'e model makes such a mean from the motion" in err          # the default law
    _say_rectifying(SimpleNamespace(law=LawSpec("adaptive-frf", options={"mean_gate_db": -26.0})), model)
    assert "first step leaves the target's mean there to the tests" in capsys.readouterr().err
    _say_rectifying(SimpleNamespace(law=LawSpec("adaptive-frf")), model)
    err = capsys.readouterr().err
    assert "may overshoot it" in err and "Lur'e" not in err
    _say_rectifying(SimpleNamespace(law=LawSpec()), SimpleNamespace(outputs=("y",), info={}))   # an older model
    assert capsys.readouterr().err == ""
