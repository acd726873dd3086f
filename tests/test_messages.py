"""What the command says: long messages wrapped, slow steps said, project warnings as one clean line,
the target's time origin, the --model hint, an implicit campaign grid."""

from __future__ import annotations

import time
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from dfid_fmi.progress import LINE_CHARS, say, slow_step

LONG = ("identify: under the excitation the response's mean is off the linear model's prediction on y by -19.8 dB "
        "re its RMS: the plant likely rectifies (an asymmetric damper, jacking) and makes part of its mean from the "
        "motion; lure-model's Lur'e model makes such a mean from the motion, and it is used when it predicts the "
        "identification record 10 dB better than the linear model; otherwise a first step that corrects the "
        "target's mean through the model's static gain may overshoot it")


def test_a_long_message_is_wrapped_after_its_clauses(capsys):
    say(LONG)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) > 2 and all(len(ln) <= LINE_CHARS for ln in lines)
    assert all(ln.startswith("  ") for ln in lines[1:])
    assert " ".join(ln.strip() for ln in lines) == LONG          # nothing lost, nothing added
    assert any("lure-model's Lur'e model makes such a mean from the motion" in ln for ln in lines)
    say("short")
    assert capsys.readouterr().err == "short\n"


def test_a_slow_step_is_said_and_a_quick_one_is_not(capsys):
    with slow_step("fitting", first_s=0.5):
        pass
    assert capsys.readouterr().err == ""
    with slow_step("fitting", first_s=0.05, every_s=10):
        time.sleep(0.3)
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("fitting ... (") and err[-1].startswith("fitting: done in ")
    with slow_step("off", enabled=False, first_s=0.0):
        time.sleep(0.05)
    assert capsys.readouterr().err == ""


def test_a_project_warning_is_one_line_without_its_source(capsys):
    from dfid_fmi import cli
    from dfid_fmi.errors import StepSizeWarning

    cli._show_warning(StepSizeWarning("FMU x.fmu: the step 0.01 s is coarse"), StepSizeWarning, "/src/spec.py", 208)
    assert capsys.readouterr().err == "dfid: warning: FMU x.fmu: the step 0.01 s is coarse\n"
    cli._show_warning(UserWarning("other"), UserWarning, "/src/elsewhere.py", 7)
    assert "elsewhere.py:7" in capsys.readouterr().err            # not ours: the default format


def test_a_target_starting_after_zero_is_said(tmp_path):
    from dfid_fmi.errors import TargetTimeWarning
    from dfid_fmi.io import write_timeseries_csv
    from dfid_fmi.targets import load_target_csv

    t = 2.0 + 0.001 * np.arange(100)
    write_timeseries_csv(tmp_path / "t2.csv", t, np.sin(t), ["y"])
    write_timeseries_csv(tmp_path / "t0.csv", t - 2.0, np.sin(t), ["y"])
    with pytest.warns(TargetTimeWarning, match="starts at 2 s"):
        load_target_csv(tmp_path / "t2.csv", ["y"], 0.001)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_target_csv(tmp_path / "t0.csv", ["y"], 0.001)


@pytest.mark.parametrize("text, said", [
    ("time;y\n0;1,5\n0,001;2\n", "separated by semicolons and ',' decimals"),
    ("time;y\n0;1\n1;2\n", "separated by semicolons;"),
    ("time\ty\n0\t1\n0.001\t2\n", "separated by tabs"),
    ("time,y\n0,0,1\n0,001,0,2\n", "a ',' decimal point?"),
    ("time,y\n\x00\x01,\x02\n", "binary data"),
])
def test_a_csv_in_another_dialect_is_named(tmp_path, text, said):
    from dfid_fmi.errors import TimeSeriesError
    from dfid_fmi.io import read_timeseries_csv

    (tmp_path / "x.csv").write_text(text)
    with pytest.raises(TimeSeriesError, match=r"x\.csv: .*" + __import__("re").escape(said)):
        read_timeseries_csv(tmp_path / "x.csv")


def test_run_names_a_model_identify_wrote_for_the_same_fmu(tmp_path, monkeypatch, capsys, fmu2_path):
    from dfid_fmi import cli
    from dfid_fmi.identify import LinearModel

    monkeypatch.chdir(tmp_path)
    taps = np.zeros((10, 1, 1))
    for name, fmu in (("other.npz", "/elsewhere/Other.fmu"), ("mine.npz", str(fmu2_path.resolve()))):
        LinearModel(taps=taps, step_size=0.001, inputs=("F",), outputs=("y",), method="ls",
                    info={"fmu": fmu}).save(tmp_path / name)
    spec = SimpleNamespace(model=None, plant=SimpleNamespace(path=fmu2_path, inputs=None, outputs=("y",),
                                                             step_size=None))
    cli._model_hint(spec)
    err = capsys.readouterr().err
    assert "mine.npz" in err and "--model mine.npz" in err and "other.npz" not in err
    cli._model_hint(SimpleNamespace(model=None, plant=SimpleNamespace(path=fmu2_path, inputs=None,
                                                                      outputs=("v",), step_size=None)))
    assert capsys.readouterr().err == ""                        # another output: not this run's model
    cli._model_hint(SimpleNamespace(model="mine.npz", plant=spec.plant))
    assert capsys.readouterr().err == ""                        # --model given


def test_a_campaign_without_grid_or_cases_runs_the_whole_grid_and_says_so(tmp_path):
    from dfid_fmi.campaign import load_campaign
    from dfid_fmi.errors import CampaignError

    body = ('[plants.s]\nfmu = "suspension"\n[targets.p]\npreset = "paper-like"\nduration_s = 5.0\n'
            '[methods.a]\nlaw = "pt-fxlms"\n[methods.b]\nlaw = "inverse-frf"\n')
    (tmp_path / "c.toml").write_text(body)
    c = load_campaign(tmp_path / "c.toml")
    assert c.implicit_grid and len(c.cases) == 2
    (tmp_path / "e.toml").write_text("cases = []\n" + body)
    with pytest.raises(CampaignError, match=r"e\.toml:1: cases: is an empty list"):
        load_campaign(tmp_path / "e.toml")
    (tmp_path / "g.toml").write_text(body + '[grid]\nmethods = ["a"]\n')
    c = load_campaign(tmp_path / "g.toml")
    assert not c.implicit_grid and len(c.cases) == 1
