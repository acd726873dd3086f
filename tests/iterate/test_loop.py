import numpy as np
import pandas as pd
import pytest

from dfid_fmi import PythonRig, StepError
from dfid_fmi.iterate import (DfidAborted, InverseFIR, InverseFRF, PTFxLMS, design_inverse_fir, run_dfid,
                              slice_mask)

LAWS = [lambda: PTFxLMS(1.0), lambda: InverseFIR(0.5), lambda: InverseFRF(0.5)]
IDS = ["pt-fxlms", "inverse-fir", "inverse-frf"]


@pytest.mark.parametrize("make", LAWS, ids=IDS)
def test_each_law_decreases_nee_monotonically_on_linear_plant(make, linear_rig, model, target):
    res = run_dfid(linear_rig, target, make(), model=model, max_iter=5, threshold_db=-np.inf)
    nee = res.log["nee_db"].to_numpy()
    assert len(nee) == 6
    assert np.all(np.diff(nee) < 0), nee
    assert nee[-1] < nee[0] - 20   # PT-Fx-LMS: -24 dB in 5 tests; the inverses go further
    assert res.best_iteration == 5
    np.testing.assert_array_equal(res.drive, res.last_drive)


@pytest.mark.parametrize("make", LAWS, ids=IDS)
def test_slices_leave_drive_outside_bit_identical(make, linear_rig, model, target):
    start = run_dfid(linear_rig, target, PTFxLMS(1.0), model=model, max_iter=3, threshold_db=-np.inf).drive
    slices = [(2.0, 3.0), (5.0, 6.5)]
    res = run_dfid(linear_rig, target, make(), model=model, drive0=start, max_iter=3, threshold_db=-np.inf,
                   slices=slices, keep_responses=True)
    t = np.arange(target.shape[0]) * 0.001
    outside = ~(((t >= 2.0) & (t <= 3.0)) | ((t >= 5.0) & (t <= 6.5)))
    for drive in res.drives:
        assert np.array_equal(drive[outside], start[outside])
    assert not np.array_equal(res.drives[-1][~outside], start[~outside])


def test_slice_mask_shape():
    m = slice_mask(1001, 0.01, [(2.0, 4.0)], taper_s=0.5)
    t = np.arange(1001) * 0.01
    assert np.all(m[t < 2.0] == 0) and np.all(m[t > 4.0] == 0)
    assert np.all(m[(t >= 2.5) & (t <= 3.5)] == 1.0)
    assert 0 < m[np.argmin(np.abs(t - 2.25))] < 1
    with pytest.raises(ValueError, match="outside the record"):
        slice_mask(1001, 0.01, [(9.0, 12.0)])
    with pytest.raises(ValueError, match="empty or reversed"):
        slice_mask(1001, 0.01, [(3.0, 2.0)])


def test_rollback_on_too_large_step(linear_rig, model, target, tmp_path):
    res = run_dfid(linear_rig, target, PTFxLMS(5.0), model=model, max_iter=12, threshold_db=-np.inf,
                   log_path=tmp_path / "log.csv")
    assert any("rollback" in e for e in res.events)
    halved = [i for i, e in enumerate(res.events) if "step halved" in e]
    assert halved
    assert res.best_nee_db == res.log["nee_db"].min()
    # every halving plays the best drive's correction at half the previous step
    steps = res.log["step"].to_numpy()
    for n, i in enumerate(halved, start=1):
        assert steps[i] == pytest.approx(5.0 * 0.5 ** n)
    assert steps[-1] <= 2.5
    on_disk = pd.read_csv(tmp_path / "log.csv")
    assert len(on_disk) == len(res.log)
    np.testing.assert_allclose(on_disk["nee_db"], res.log["nee_db"])


def test_log_columns_and_threshold_stop(linear_rig, model, target):
    res = run_dfid(linear_rig, target, InverseFRF(1.0), model=model, threshold_db=-40, max_iter=20)
    assert res.converged and res.iterations_to_threshold == len(res.log) - 1
    for col in ("iteration", "nee_db", "nee_dyn_db", "max_abs_error[y]", "rms_error[y]", "drive_rms[F]",
                "drive_peak[F]", "step", "wall_s", "event"):
        assert col in res.log.columns
    # a ride-height offset makes the plain NEE look better than the dynamic one
    assert (res.log["nee_dyn_db"] > res.log["nee_db"]).all()


def test_rig_failure_keeps_what_was_computed(model, target, tmp_path):
    class FailingRig(PythonRig):
        calls = 0

        def _play(self, drive):
            FailingRig.calls += 1
            if FailingRig.calls == 3:
                raise StepError("boom", step=5, time=0.005, status="error")
            return super()._play(drive)

    rig = FailingRig(outputs=["y"], start_values={"linear": True})
    with pytest.raises(DfidAborted, match="iteration 2") as info:
        run_dfid(rig, target, PTFxLMS(1.0), model=model, max_iter=10, log_path=tmp_path / "log.csv")
    res = info.value.result
    assert len(res.log) == 2 and res.best_iteration == 1
    assert len(pd.read_csv(tmp_path / "log.csv")) == 2


def test_bad_targets(linear_rig, model, target):
    bad = target.copy()
    bad[10] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        run_dfid(linear_rig, bad, PTFxLMS(), model=model)
    with pytest.raises(ValueError, match="column"):
        run_dfid(linear_rig, np.zeros((100, 2)) + 1, PTFxLMS(), model=model)
    with pytest.raises(ValueError, match="needs a LinearModel"):
        run_dfid(linear_rig, target, PTFxLMS())
    with pytest.raises(ValueError, match="drive0"):
        run_dfid(linear_rig, target, PTFxLMS(), model=model, drive0=np.zeros(5))


def _composite_error(g, h, delay, f_max):
    from scipy import signal
    f = np.fft.rfftfreq(8192, 1e-3)
    c = np.fft.rfft(signal.oaconvolve(g, h), 8192)
    ideal = np.exp(-2j * np.pi * f * delay * 1e-3)
    sel = f <= f_max
    return float(np.max(np.abs(c[sel] - ideal[sel])))


@pytest.mark.slow
def test_inverse_fir_designs(model):
    g = model.siso_taps
    ls = design_inverse_fir(g, 3000, 500, "ls")
    assert _composite_error(g, ls, 500, 20.0) < 1e-3   # Ĥ⁻¹ * Ĝ = delayed unit pulse in band
    # the paper's white-noise LMS design learns, but slowly: this plant's gain spans decades
    rough = design_inverse_fir(g, 3000, 500, "lms", n_noise=20000, epochs=3)
    better = design_inverse_fir(g, 3000, 500, "lms", n_noise=20000, epochs=20)
    assert _composite_error(g, better, 500, 1.0) < _composite_error(g, rough, 500, 1.0)
    assert _composite_error(g, better, 500, 1.0) < 0.5
    with pytest.raises(ValueError, match="delay"):
        design_inverse_fir(g, 100, 200)
