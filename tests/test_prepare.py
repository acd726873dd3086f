"""`dfid target prepare` and dfid_fmi.prepare: each step on a synthetic signal, fatigue editing on a
10-minute road recording, the cut list, the FMU checks and the command's files and errors."""

import zipfile

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.daq import Channel
from dfid_fmi.errors import DfidConfigError, TimeSeriesError, VariableError
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.metrics import pseudo_damage_columns
from dfid_fmi.prepare import cuts_path, html_path, map_to_original, prepare_target, read_cuts

STEP = 0.001


def _frame(t, **cols):
    df = pd.DataFrame(cols)
    df.insert(0, "time", t)
    return df


def _amplitude(y, fs, f0):
    """Amplitude of the f0 component (a whole number of periods in the record)."""
    t = np.arange(y.size) / fs
    return 2 * abs(np.mean((y - y.mean()) * np.exp(-2j * np.pi * f0 * t)))


def road_recording(duration_s=600.0, step=STEP, seed=0, names=("x_fl", "x_fr", "x_rl", "x_rr")):
    """A road recording: the zoo's road spectrum (0.5-25 Hz) on four corners, in a repeated drive of idle
    (60 s), cruise (90 s) and rough road (30 s), a pothole on the rear left corner only in the first cruise,
    around a ride height of 5."""
    from scipy.ndimage import uniform_filter1d

    from dfid_fmi.zoo.targets import response_shape

    rng = np.random.default_rng(seed)
    n = int(round(duration_s / step))
    f = np.fft.rfftfreq(n, step)
    x = np.fft.irfft(np.fft.rfft(rng.standard_normal((n, len(names))), axis=0)
                     * response_shape(f, "road", 0.5)[:, None], n=n, axis=0)
    x /= x.std(axis=0)
    env = np.concatenate([np.full(int(d / step), lvl) for _ in range(int(np.ceil(duration_s / 180)))
                          for d, lvl in ((60, 0.03), (90, 0.3), (30, 1.0))])[:n]
    y = x * uniform_filter1d(env, int(1.0 / step))[:, None]
    k = np.arange(int(2.0 / step))
    i = int(100.0 / step)
    y[i:i + k.size, 2] += 4.0 * np.sin(np.pi * k * step / 2.0) * np.sin(2 * np.pi * 3.0 * k * step)
    return np.arange(n) * step, 5.0 + y, list(names)


# --------------------------------------------------------------------------- each step


def test_channels_selected_renamed_and_scaled():
    t = np.arange(1000) * STEP
    df = _frame(t, a=np.sin(t), b=np.cos(t), c=t)
    p = prepare_target(df, channels=["c=y", "a"], scale={"y": 2.0, "a": -1.0})
    assert list(p.frame.columns) == ["y", "a"]
    np.testing.assert_allclose(p.frame["y"], 2 * t)
    np.testing.assert_allclose(p.frame["a"], -np.sin(t))
    p = prepare_target(df, channels={"b": "v"}, scale={"b": 3.0})       # by the recorded name too
    np.testing.assert_allclose(p.frame["v"], 3 * np.cos(t))


def test_detrend_mean_and_linear():
    t = np.arange(20000) * STEP
    y = 3.0 + 0.5 * t + np.sin(2 * np.pi * 2 * t)
    df = _frame(t, y=y)
    m = prepare_target(df, detrend="mean").frame["y"].to_numpy()
    assert abs(m.mean()) < 1e-9 and abs(np.polyfit(t, m, 1)[0] - 0.5) < 0.02      # the drift stays
    lin = prepare_target(df, detrend="linear").frame["y"].to_numpy()
    assert abs(lin.mean()) < 1e-9 and abs(np.polyfit(t, lin, 1)[0]) < 1e-3 * 0.5
    assert _amplitude(lin, 1 / STEP, 2.0) == pytest.approx(1.0, rel=0.02)


def test_band_pass_is_zero_phase_and_removes_what_is_outside():
    fs = 1 / STEP
    t = np.arange(40000) * STEP
    inside = np.sin(2 * np.pi * 5 * t)
    y = inside + np.sin(2 * np.pi * 0.1 * t) + np.sin(2 * np.pi * 150 * t)
    out = prepare_target(_frame(t, y=y), band="1:20").frame["y"].to_numpy()
    core = slice(5000, 35000)                  # away from the ends (a filter's start-up transient lives there)
    f = np.fft.rfftfreq(30000, STEP)
    p = np.abs(np.fft.rfft(out[core])) ** 2
    outside = p[(f < 1) | (f > 20)].sum()
    assert outside <= 1e-6 * p.sum()
    assert _amplitude(out[core], fs, 5.0) == pytest.approx(1.0, rel=0.01)
    from scipy.signal import correlate, correlation_lags

    xc = correlate(out[core], inside[core], method="fft")
    lag = correlation_lags(core.stop - core.start, core.stop - core.start)[np.argmax(xc)]
    assert lag == 0                                                 # no phase lag
    low = prepare_target(_frame(t, y=y), band="0:20").frame["y"].to_numpy()    # 0: a low-pass
    assert _amplitude(low[core], fs, 0.1) > 0.9 and _amplitude(low[core], fs, 150) < 1e-3


def test_resampling_rate_and_anti_alias():
    rate = 2048.0
    n = 2048 * 10
    t = np.arange(n) / rate
    y = np.sin(2 * np.pi * 50 * t) + np.sin(2 * np.pi * 700 * t)     # 700 Hz: above the new Nyquist (500 Hz)
    p = prepare_target(_frame(t, y=y), step_size=STEP)
    tt = p.frame.index.to_numpy()
    np.testing.assert_allclose(np.diff(tt), STEP, rtol=1e-9)
    assert len(tt) == pytest.approx(10 / STEP, abs=2)
    out = p.frame["y"].to_numpy()[1000:9000]
    assert _amplitude(out, 1 / STEP, 50) == pytest.approx(1.0, rel=0.01)
    assert _amplitude(out, 1 / STEP, 300) < 1e-3                    # 700 Hz would alias to 300 Hz
    naive = np.interp(tt, t, y)[1000:9000]                          # interpolation without a filter does alias
    assert _amplitude(naive, 1 / STEP, 300) > 0.1


def test_multi_rate_channels_are_each_resampled_to_the_step():
    chans = [Channel("fast", np.sin(2 * np.pi * 3 * np.arange(20000) / 2000), 2000.0, "m", "g"),
             Channel("slow", np.sin(2 * np.pi * 3 * np.arange(5000) / 500), 500.0, "N", "g")]
    p = prepare_target(chans, step_size=STEP)
    assert list(p.frame.columns) == ["fast", "slow"] and len(p.frame) == 10000
    np.testing.assert_allclose(p.frame["fast"].to_numpy()[500:9500], p.frame["slow"].to_numpy()[500:9500], atol=1e-3)
    assert p.units == {"fast": "m", "slow": "N"}
    with pytest.raises(TimeSeriesError, match="different sample rates.*2000 Hz: fast.*500 Hz: slow"):
        prepare_target(chans)


def test_crop_times():
    t = 2.0 + np.arange(10000) * STEP
    p = prepare_target(_frame(t, y=np.sin(t)), crop="3:5.5")
    assert p.before.index[0] == pytest.approx(3.0) and len(p.frame) == 2500
    assert p.frame.index[0] == 0.0
    np.testing.assert_allclose(p.frame["y"], np.sin(p.before.index.to_numpy()))
    with pytest.raises(DfidConfigError, match="crop 1:5 s is outside the record, 2 to"):
        prepare_target(_frame(t, y=np.sin(t)), crop="1:5")


def test_fade_shape():
    t = np.arange(5000) * STEP
    y = 2.0 + np.sin(2 * np.pi * 7 * t)
    p = prepare_target(_frame(t, y=y), fade=0.5)
    out, before = p.frame["y"].to_numpy(), p.before["y"].to_numpy()
    n = 500
    w = 0.5 - 0.5 * np.cos(np.pi * np.arange(n) / n)
    rest = out.mean()
    np.testing.assert_allclose(out[:n] - rest, w * (before[:n] - rest), atol=1e-12)
    np.testing.assert_allclose(out[-n:] - rest, w[::-1] * (before[-n:] - rest), atol=1e-12)
    np.testing.assert_allclose(out[n:-n], before[n:-n])
    assert out[0] == pytest.approx(rest)
    out = prepare_target(_frame(t, y=y), fade=0.5, rest={"y": 1.5}).frame["y"].to_numpy()
    np.testing.assert_allclose(out[:n] - 1.5, w * (before[:n] - 1.5), atol=1e-12)
    assert out[0] == out[-1] == 1.5


# --------------------------------------------------------------------------- fatigue editing


@pytest.fixture(scope="module")
def road():
    t, y, names = road_recording()
    return _frame(t, **dict(zip(names, y.T)))


@pytest.fixture(scope="module")
def edited(road):
    return prepare_target(road, detrend="mean", band=(0.5, 30.0), keep_damage=0.95)


@pytest.mark.slow
def test_fatigue_editing_keeps_the_damage_in_half_the_time_without_steps(road, edited):
    before = edited.before.to_numpy()
    after = edited.frame.to_numpy()
    kept = pseudo_damage_columns(after) / pseudo_damage_columns(before)          # recounted here
    assert np.all(kept >= 0.95), kept
    assert len(after) <= 0.5 * len(before)
    assert len(edited.cuts) >= 2                                    # something was cut
    # every step of the target is a step of the signal before editing, or one made at a join
    assert np.all(np.max(np.abs(np.diff(after, axis=0)), axis=0) <= np.max(np.abs(np.diff(before, axis=0)), axis=0))
    r = edited.report
    np.testing.assert_allclose(r["damage_kept_pct"], 100 * kept)
    assert np.all(r["max_step_at_joins"] <= r["max_step_before"])
    # the pothole (rear left only, in a quiet cruise) is kept: a window is kept when any channel needs it
    assert any(s <= 101.0 < e for s, e in zip(edited.cuts["start_s"], edited.cuts["end_s"]))


@pytest.mark.slow
def test_cut_list_round_trip(edited, tmp_path):
    edited.write(tmp_path / "t.csv", html=False)
    cuts = read_cuts(tmp_path / "t.csv")
    pd.testing.assert_frame_equal(cuts, edited.cuts, check_exact=False, rtol=1e-12)
    tau = edited.frame.index.to_numpy()
    orig = map_to_original(tau, cuts)
    # away from the crossfades the target is the signal before editing at the mapped time
    fade = np.zeros(tau.size, dtype=bool)
    for s, x in zip(cuts["target_start_s"][1:], cuts["crossfade_s"][1:]):
        fade |= np.abs(tau - s) <= x / 2 + 2 * STEP
    idx = np.rint((orig[~fade] - edited.before.index[0]) / STEP).astype(int)
    np.testing.assert_array_equal(edited.frame.to_numpy()[~fade], edited.before.to_numpy()[idx])
    assert map_to_original(0.0, cuts) == pytest.approx(cuts["start_s"][0])
    with pytest.raises(DfidConfigError, match="outside the edited record"):
        map_to_original(tau[-1] + 1.0, cuts)


# --------------------------------------------------------------------------- FMU checks


def test_fmu_names_and_step(fmu2_path, tmp_path):
    t = np.arange(3000) * 0.0005
    df = _frame(t, disp=0.01 * np.sin(2 * np.pi * 2 * t), acc=np.cos(t))
    p = prepare_target(df, channels=["disp=y", "acc=a"], fmu=fmu2_path)          # its default step 1 ms
    assert p.step_size == 0.001 and len(p.frame) == 1500
    with pytest.raises(VariableError, match=r"channel 'acc' is not an output of FMU Suspension.fmu; its outputs are "
                                            r"\['y', 'v', 'a'\]"):
        prepare_target(df, channels=["disp=y", "acc"], fmu=fmu2_path)
    fixed = tmp_path / "Fixed.fmu"                                   # the same FMU, fixed to its 1 ms step
    with zipfile.ZipFile(fmu2_path) as src, zipfile.ZipFile(fixed, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'canHandleVariableCommunicationStepSize="true"',
                                    b'canHandleVariableCommunicationStepSize="false"')
            dst.writestr(item, data)
    assert prepare_target(df, channels=["disp=y"], fmu=fixed, step_size=0.001).step_size == 0.001
    with pytest.raises(DfidConfigError, match="step_size 0.002 s does not suit FMU Fixed.fmu.*default step of 0.001"):
        prepare_target(df, channels=["disp=y"], fmu=fixed, step_size=0.002)


# --------------------------------------------------------------------------- the command


@pytest.fixture(scope="module")
def quiet_recording(tmp_path_factory):
    """10 s of a suspension displacement around its ride height, quiet from 3.5 to 6.5 s (0.5 s ramps)."""
    from dfid_fmi.targets import filtered_noise_target

    d = filtered_noise_target(10.0, STEP, cutoff_hz=4.0, rms=0.01, seed=5)[:, 0]
    t = np.arange(d.size) * STEP
    env = 1.0 - 0.97 * np.clip(np.minimum(t - 3.0, 7.0 - t) / 0.5, 0.0, 1.0)
    rec = -0.05 + (d + 0.05) * env
    path = tmp_path_factory.mktemp("rec") / "logger.csv"
    write_timeseries_csv(path, t, np.column_stack([rec, np.zeros_like(rec)]), ["disp", "other"])
    return path


def test_cli_writes_target_cuts_and_page(quiet_recording, tmp_path, capsys):
    from dfid_fmi.cli import main

    out = tmp_path / "target.csv"
    rc = main(["target", "prepare", str(quiet_recording), "--out", str(out), "--channel", "disp=y", "--fmu",
               "suspension", "--keep-damage", "0.95", "--window", "1", "--crossfade", "0.25"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "| y |" in text and f"wrote {out}" in text
    target = pd.read_csv(out)
    assert list(target.columns) == ["time", "y"] and target["time"].iloc[0] == 0.0
    assert len(target) <= 8000                                       # the quiet stretch is gone
    cuts = pd.read_csv(cuts_path(out))
    assert len(cuts) >= 2 and not any(s < 5.5 and e > 4.0 for s, e in zip(cuts["start_s"], cuts["end_s"]))
    page = html_path(out).read_text()
    for kind in ("time", "psd", "damage"):
        assert f"data-kind='{kind}'" in page
    assert "fatigue edit" in page and "Cut list" in page
    rc = main(["target", "prepare", str(quiet_recording), "--out", str(tmp_path / "b.csv"), "--no-html"])
    assert rc == 0 and not html_path(tmp_path / "b.csv").exists() and cuts_path(tmp_path / "b.csv").is_file()


@pytest.mark.parametrize("args, match", [
    (["--keep-damage", "1.5"], "--keep-damage is the share of pseudo-damage to keep, in (0, 1], got 1.5"),
    (["--band", "20:5"], "--band takes LOW:HIGH in Hz with the second larger"),
    (["--band", "1:600"], "--band upper edge 600 Hz is at or above the Nyquist frequency 500 Hz"),
    (["--channel", "nope"], "has no channel 'nope'"),
    (["--channel", "disp=q", "--fmu", "suspension"], "channel 'q' is not an output of FMU Suspension.fmu"),
    (["--scale", "disp=big"], "--scale disp=big: 'big' is not a number"),
    (["--scale", "zz=2"], "--scale zz=...: no channel 'zz'"),
    (["--crop", "-3:2"], "--crop -3:2 s is outside the record"),
    (["--fade", "10"], "--fade 10 s at both ends is longer than the record"),
    (["--step-size", "0"], "--step-size must be a positive number"),
    (["--keep-damage", "0.9", "--window", "20"], "--window 20 s gives windows of 20000 samples"),
    (["--keep-damage", "0.9", "--window", "1", "--crossfade", "0.8"], "--crossfade 0.8 s is longer than half"),
])
def test_cli_errors_are_one_line_and_write_nothing(quiet_recording, tmp_path, capsys, args, match):
    from dfid_fmi.cli import main

    out = tmp_path / "t.csv"
    rc = main(["target", "prepare", str(quiet_recording), "--out", str(out)] + args)
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("dfid: error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert match in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_run_on_an_edited_target_converges(quiet_recording, tmp_path, capsys):
    from dfid_fmi.cli import main

    out = tmp_path / "edited.csv"
    assert main(["target", "prepare", str(quiet_recording), "--out", str(out), "--channel", "disp=y",
                 "--keep-damage", "0.95", "--window", "1", "--crossfade", "0.25", "--fade", "0.5", "--rest", "y=-0.05",
                 "--no-html"]) == 0
    capsys.readouterr()
    assert len(pd.read_csv(out)) <= 8000
    rc = main(["run", "--fmu", "suspension", "--input", "F", "--output", "y", "--target", str(out),
               "--max-iter", "30", "--out", str(tmp_path / "run")])
    text = capsys.readouterr().out
    assert rc == 0 and ": converged;" in text, text


@pytest.mark.slow
def test_campaign_target_from_a_recording(quiet_recording, tmp_path):
    from dfid_fmi.campaign import load_campaign
    from dfid_fmi.errors import CampaignError

    rec = tmp_path / "rec.csv"
    rec.write_bytes(quiet_recording.read_bytes())
    toml = tmp_path / "c.toml"
    toml.write_text('[plants.s]\nfmu = "suspension"\ninputs = ["F"]\noutputs = ["y"]\n'
                    '[targets.road]\nfile = "rec.csv"\nprepare = {channels = ["disp=y"], keep_damage = 0.95, '
                    'window_s = 1.0, crossfade_s = 0.25}\n'
                    '[methods.m]\nlaw = "inverse-fir"\n')
    camp = load_campaign(toml)
    path = tmp_path / "prepared" / "road.csv"
    assert camp.targets["road"].file == str(path.resolve()) and cuts_path(path).is_file()
    assert list(pd.read_csv(path).columns) == ["time", "y"] and len(pd.read_csv(path)) <= 8000
    toml.write_text(toml.read_text().replace("keep_damage = 0.95", "keep_damage = 2"))
    with pytest.raises(CampaignError, match=r"c.toml:\d+: targets.road.prepare.keep_damage: is the share"):
        load_campaign(toml)
