"""Acceptance metrics against hand-computed cases, and the acceptance rule as a stop rule."""

import json

import numpy as np
import pytest

from dfid_fmi.errors import DfidConfigError
from dfid_fmi.iterate.acceptance import AcceptRule
from dfid_fmi.metrics import peak_error_percent, psd_error_db, third_octave_bands, trac

FS = 1000.0
T = np.arange(20000) / FS


def _signal():
    return 0.01 * np.sin(2 * np.pi * 1.0 * T) + 0.004 * np.sin(2 * np.pi * 5.0 * T + 0.3)


def test_trac_of_a_scaled_signal_is_one_and_of_an_orthogonal_one_zero():
    d = _signal()
    assert trac(d, 3.0 * d + 0.2)[0] == pytest.approx(1.0, abs=1e-12)       # scale and offset do not count
    assert trac(np.sin(2 * np.pi * T), np.cos(2 * np.pi * T))[0] == pytest.approx(0.0, abs=1e-12)
    # equal-energy mix of the target and an orthogonal signal: (dᵀy)² / (dᵀd yᵀy) = 1/2
    assert trac(np.sin(2 * np.pi * T), np.sin(2 * np.pi * T) + np.cos(2 * np.pi * T))[0] == pytest.approx(0.5, abs=1e-9)


def test_psd_error_of_twice_the_target_is_plus_6_db():
    d = _signal()
    db, hz = psd_error_db(2.0 * d, d, FS)
    assert db[0] == pytest.approx(20 * np.log10(2.0), abs=1e-9)
    db, hz = psd_error_db(d + 0.004 * np.sin(2 * np.pi * 5.0 * T + 0.3), d, FS)   # 5 Hz component doubled
    assert db[0] == pytest.approx(20 * np.log10(2.0), abs=1e-6) and hz[0] == pytest.approx(5.0119, abs=1e-3)


def test_third_octave_centres_are_the_preferred_ones():
    np.testing.assert_allclose(third_octave_bands(0.9, 11.0)[:, 1], 10 ** (np.arange(0, 11) / 10), rtol=1e-12)


def test_peak_error_is_a_percentage_of_the_dynamic_peak():
    d = -0.05 + _signal()                                   # a ride-height offset does not count
    e = np.zeros_like(d)
    e[100] = 0.1 * np.max(np.abs(d - d.mean()))
    assert peak_error_percent(e, d)[0] == pytest.approx(10.0)


def test_an_acceptance_rule_judges_every_channel_and_names_what_binds():
    rule = AcceptRule("rms_pct<=5, psd_db<=1.5, damage=0.9:1.1, trac>=0.98")
    row = {"rms_error_pct[a]": 4.0, "rms_error_pct[b]": 6.0, "psd_error_db[a]": -1.0, "psd_error_db[b]": -2.0,
           "damage_ratio[a]": 1.0, "damage_ratio[b]": 1.0, "trac[a]": 0.99, "trac[b]": 0.99}
    assert not rule.passed(row, ["a", "b"])
    assert rule.binding(row, ["a", "b"]) == "rms_pct<=5 on b (6); psd_db<=1.5 on b (2)"
    assert rule.passed(row, ["a"])
    for bad in ("rms_pct<5", "speed<=3", "damage<=2", "damage=1.1:0.9", "trac>=x", ""):
        with pytest.raises(DfidConfigError):
            AcceptRule(bad)


@pytest.mark.slow
def test_run_stops_on_acceptance_and_the_summary_says_which_criterion(tmp_path, capsys):
    from dfid_fmi.cli import main
    from dfid_fmi.io import write_timeseries_csv
    from dfid_fmi.targets import preset_target

    d = preset_target("paper-like", 5.0, 0.001, seed=1)
    target = write_timeseries_csv(tmp_path / "t.csv", np.arange(len(d)) * 0.001, d, ["y"])
    out = tmp_path / "o"
    assert main(["run", "--fmu", "suspension", "--target", str(target), "--out", str(out),
                 "--accept", "rms_pct<=2,peak_pct<=5,psd_db<=1.5,damage=0.9:1.1,trac>=0.99"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    acc = summary["acceptance"]
    assert acc["accepted"] and summary["iterations_to_threshold"] is not None
    assert set(acc["criteria"]) == {"rms_pct<=2", "peak_pct<=5", "psd_db<=1.5", "damage=0.9:1.1", "trac>=0.99"}
    assert "acceptance rule reached at iteration" in capsys.readouterr().out
    out2 = tmp_path / "o2"
    assert main(["run", "--fmu", "suspension", "--target", str(target), "--out", str(out2), "--max-iter", "2",
                 "--accept", "rms_pct<=0.001"]) == 0
    acc = json.loads((out2 / "summary.json").read_text())["acceptance"]
    assert not acc["accepted"] and acc["binding"].startswith("rms_pct<=0.001 on y")


@pytest.mark.slow
# the default law on the suspension; on the half car adaptive-frf, which plays as many tests there without the
# default law's offline Lur'e fits of two channels before every test (the ramp and the rule are the point here)
@pytest.mark.parametrize("fmu, channels, law", [("suspension", ["y"], []),
                                               ("halfcar", ["y_front", "y_rear"], ["--method", "adaptive-frf"])])
def test_ramped_runs_with_an_acceptance_rule_converge(tmp_path, fmu, channels, law, capsys):
    from dfid_fmi.cli import main
    from dfid_fmi.io import write_timeseries_csv
    from dfid_fmi.targets import preset_target
    import pandas as pd

    d = np.hstack([preset_target("paper-like", 6.0, 0.001, seed=j) for j in range(len(channels))])
    target = write_timeseries_csv(tmp_path / "t.csv", np.arange(len(d)) * 0.001, d, channels)
    out = tmp_path / fmu
    assert main(["run", "--fmu", fmu, "--target", str(target), "--out", str(out), "--ramp", "-12:3", "--max-iter", "40",
                 "--accept", "rms_pct<=5,peak_pct<=10,psd_db<=1.5,damage=0.9:1.1"] + law) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "converged" and summary["acceptance"]["accepted"]
    assert summary["ramp"] == [-12.0, 3.0] and summary["best_level_db"] == 0.0
    levels = pd.read_csv(out / "log.csv")["level_db"]
    assert list(dict.fromkeys(levels)) == [-12.0, -9.0, -6.0, -3.0, 0.0]
    assert main(["report", str(out)]) == 0


def test_shock_response_spectrum_peaks_at_q_on_resonance():
    from dfid_fmi.metrics import shock_response_spectrum, srs_error_db

    x = np.sin(2 * np.pi * 5.0 * T)                     # 100 cycles: the oscillator reaches steady state
    srs = shock_response_spectrum(x, FS, [5.0, 50.0], damping=0.05)[:, 0]
    assert srs[0] == pytest.approx(1 / (2 * 0.05), rel=0.02)       # Q = 1/(2ζ) on resonance
    assert srs[1] == pytest.approx(1.0, rel=0.05)                  # far above: the base motion itself
    db, hz = srs_error_db(2 * x, x, FS, bands=np.array([[4.47, 5.0, 5.62]]))
    assert db[0] == pytest.approx(20 * np.log10(2.0), abs=1e-9) and hz[0] == 5.0


def test_the_srs_measure_needs_the_srs_option():
    from dfid_fmi.spec import PlantSpec, RunSpec, StopRule, TargetSpec

    kw = dict(plant=PlantSpec(fmu="suspension", outputs=("y",)), target=TargetSpec(preset="paper-like"),
              stop=StopRule(accept="srs_db<=1"))
    with pytest.raises(DfidConfigError, match="srs_db criterion needs srs_damping"):
        RunSpec(**kw)
    assert RunSpec(**kw, srs_damping=0.05).srs_damping == 0.05
