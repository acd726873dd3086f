"""Test-lab practicalities: drive limits, noise, pseudo-damage, RPC III files."""

import numpy as np
import pandas as pd
import pytest

from dfid_fmi import PythonRig
from dfid_fmi.cli import main
from dfid_fmi.identify import band_limited_noise, estimate_frf, linearize_suspension
from dfid_fmi.iterate import DriveLimits, InverseFRF, PTFxLMS, run_dfid
from dfid_fmi.metrics import damage_ratio, pseudo_damage, rms_error_percent
from dfid_fmi.rig import NoisyRig
from dfid_fmi.rpc import read_rpc, write_rpc
from dfid_fmi.targets import filtered_noise_target

H = 0.001


@pytest.fixture(scope="module")
def rig():
    return PythonRig("suspension", outputs=["y"], start_values={"linear": True})


@pytest.fixture(scope="module")
def model():
    return linearize_suspension(n_taps=1000)


def _keep_all(res):
    return res.drives


# ------------------------------------------------------------------ limits

@pytest.mark.slow
def test_limits_hold_on_every_played_drive(rig, model):
    target = filtered_noise_target(8, H, cutoff_hz=4, rms=0.02, seed=2)   # needs ~2.5 kN peaks
    free = run_dfid(rig, target, InverseFRF(1.0), model=model, max_iter=6, threshold_db=-300)
    assert np.abs(free.drive).max() > 1500
    lim = DriveLimits(amplitude=1000.0, rate=5e4)
    res = run_dfid(rig, target, InverseFRF(1.0), model=model, max_iter=30, limits=lim, keep_responses=True)
    for d in res.drives:
        assert np.abs(d).max() <= 1000.0 + 1e-9
        assert np.abs(np.diff(np.vstack([[0.0], d]), axis=0)).max() <= 5e4 * H * (1 + 1e-9)
    assert (res.log["clipped[F]"] > 0).any()
    assert "unreachable within the drive limits" in res.log["event"].iloc[-1]
    assert len(res.log) < 31                                   # ended instead of oscillating
    # the projected gradient (PT-Fx-LMS + projection) converges towards the best limited drive,
    # which beats simply clipping the unconstrained solution (by 0.4 dB here: measured)
    naive = lim.project(free.drive, rig.inputs, H)
    e_naive = target - rig.play(naive)
    naive_db = 10 * np.log10(np.sum(e_naive ** 2) / np.sum(target ** 2))
    pg = run_dfid(rig, target, PTFxLMS(1.0), model=model, max_iter=60, limits=lim, patience=8,
                  min_improvement_db=0.02)
    assert pg.best_nee_db < naive_db - 0.2
    assert pg.best_nee_db <= res.best_nee_db


def test_rms_limit_and_validation(rig, model):
    target = filtered_noise_target(6, H, cutoff_hz=4, rms=0.02, seed=3)
    res = run_dfid(rig, target, PTFxLMS(1.0), model=model, max_iter=8, limits=DriveLimits(rms=300.0),
                   keep_responses=True)
    assert all(np.sqrt(np.mean(d ** 2)) <= 300.0 * (1 + 1e-12) for d in res.drives)
    with pytest.raises(ValueError, match="unknown input"):
        DriveLimits(amplitude={"G": 1.0}).project(np.zeros((5, 1)), ("F",), H)
    with pytest.raises(ValueError, match="positive"):
        DriveLimits(rate=-1.0).project(np.zeros((5, 1)), ("F",), H)


# ------------------------------------------------------------------ noise

def test_noise_lowers_coherence_and_sets_a_floor_without_rollback_storms(rig, model):
    u = band_limited_noise(30, H, (0, 40), 2500.0, seed=1)
    clean = rig.play(u) - rig.play(np.zeros_like(u))
    noisy_rig = NoisyRig(rig, snr_db=20.0, reference_rms=[np.std(clean)], seed=2)
    noisy = noisy_rig.play(u) - noisy_rig.play(np.zeros_like(u))
    f, _, c_clean = estimate_frf(u, clean, 1 / H, nperseg=4096)
    _, _, c_noisy = estimate_frf(u, noisy, 1 / H, nperseg=4096)
    band = (f > 10) & (f < 40)                                 # where the response is small
    assert c_noisy[band].mean() < c_clean[band].mean() - 0.1

    target = filtered_noise_target(8, H, cutoff_hz=4, rms=0.01, seed=4)
    ref = np.sqrt(np.mean((target - target.mean()) ** 2))
    res = run_dfid(NoisyRig(rig, snr_db=30.0, reference_rms=[ref], seed=5), target, InverseFRF(1.0), model=model,
                   max_iter=40, threshold_db=-300, patience=4)
    floor = res.log["nee_dyn_db"].to_numpy()[-4:]
    assert np.all(np.abs(floor + 30.0) < 2.5)                  # the 30 dB noise floor
    assert "stalled" in res.log["event"].iloc[-1] and len(res.log) < 20
    assert res.log["event"].fillna("").str.contains("rollback").sum() <= 1


# ------------------------------------------------------------------ damage

def test_pseudo_damage_ratios():
    x = np.cumsum(np.random.default_rng(0).normal(size=20000))
    assert damage_ratio(x, x)[0] == pytest.approx(1.0)
    for m in (3.0, 5.0):
        assert damage_ratio(1.2 * x, x, exponent=m)[0] == pytest.approx(1.2 ** m, rel=1e-9)
    assert pseudo_damage(np.ones(100)) == 0.0
    two = np.column_stack([x, 0.5 * x])
    np.testing.assert_allclose(damage_ratio(two, np.column_stack([x, x])), [1.0, 0.5 ** 5])
    np.testing.assert_allclose(rms_error_percent(0.1 * (x - x.mean()), x), [10.0])


def test_damage_columns_and_acceptance_band(rig, model):
    target = filtered_noise_target(8, H, cutoff_hz=4, rms=0.01, seed=6)
    res = run_dfid(rig, target, PTFxLMS(1.0), model=model, max_iter=30, threshold_db=-300,
                   damage_band=(0.9, 1.1))
    ratios = res.log["damage_ratio[y]"].to_numpy()
    assert ratios[0] == 0.0                                     # a zero drive does no damage
    assert 0.9 <= ratios[-1] <= 1.1 and not (0.9 <= ratios[-2] <= 1.1)   # stopped on acceptance
    assert "rms_error_pct[y]" in res.log.columns


# ------------------------------------------------------------------ RPC III

def test_rpc_round_trip_float_bit_exact_and_int16_within_a_count(tmp_path):
    rng = np.random.default_rng(7)
    t = np.arange(3000) * 0.002
    data = (rng.normal(size=(3000, 3)) * [1.0, 250.0, 1e-3]).astype(np.float32).astype(np.float64)
    write_rpc(tmp_path / "x.rsp", t, data, ["a", "b", "c"], ["m", "N", "rad"])
    t2, d2, names, units = read_rpc(tmp_path / "x.rsp")
    np.testing.assert_array_equal(d2, data)
    np.testing.assert_allclose(t2, t)
    assert names == ("a", "b", "c") and units == ("m", "N", "rad")
    write_rpc(tmp_path / "x.drv", t, data, ["a", "b", "c"], datatype="int16")
    _, d3, _, _ = read_rpc(tmp_path / "x.drv")
    count = np.abs(data).max(axis=0) / (2 ** 15 - 16)          # the per-channel full scale / 32752
    assert np.all(np.abs(d3 - data).max(axis=0) <= count)       # within one count
    assert np.all(np.abs(d3).max(axis=0) >= np.abs(data).max(axis=0) - count)   # peaks not clipped


def test_rpc_errors(tmp_path):
    from dfid_fmi.io import TimeSeriesError

    with pytest.raises(TimeSeriesError, match="not found"):
        read_rpc(tmp_path / "none.rsp")
    bad = tmp_path / "bad.rsp"
    bad.write_bytes(b"garbage" * 100)
    with pytest.raises(TimeSeriesError, match="not a readable RPC III"):
        read_rpc(bad)
    write_rpc(tmp_path / "ok.rsp", np.arange(10) * 0.001, np.zeros((10, 1)), ["y"])
    with pytest.raises(TimeSeriesError, match=r"no channel\(s\) \['z'\]; its channels are \['y'\]"):
        read_rpc(tmp_path / "ok.rsp", channels=["z"])
    with pytest.raises(TimeSeriesError, match="time step"):
        read_rpc(tmp_path / "ok.rsp", step_size=0.002)


def test_convert_and_run_with_rpc_files(tmp_path, capsys):
    from dfid_fmi.io import write_timeseries_csv

    d = filtered_noise_target(6, H, cutoff_hz=4, rms=0.01, seed=8)
    csv = write_timeseries_csv(tmp_path / "t.csv", np.arange(len(d)) * H, d, ["y"])
    assert main(["convert", str(csv), str(tmp_path / "t.rsp")]) == 0
    assert main(["convert", str(tmp_path / "t.rsp"), str(tmp_path / "back.csv")]) == 0
    back = pd.read_csv(tmp_path / "back.csv")
    assert np.abs(back["y"].to_numpy() - d[:, 0]).max() < 1e-7     # float32 in the file
    out = tmp_path / "run"
    assert main(["run", "--fmu", "suspension", "--target", str(tmp_path / "t.rsp"), "--method", "inverse-frf",
                 "--limit-amplitude", "F=5000", "--drive-format", "drv", "--out", str(out)]) == 0
    t, drv, names, units = read_rpc(out / "drive.drv")
    assert names == ("F",) and units == ("N",)
    np.testing.assert_allclose(drv[:, 0], pd.read_csv(out / "drive.csv")["F"], rtol=1e-6, atol=1e-3)
    assert "Traceback" not in capsys.readouterr().err
