"""PT-Fx-LMS on the model `dfid run` identifies from the target: as fast as in the paper study.

`dfid run --method pt-fxlms` identifies its model from the target; the paper study identifies its own
(LMS FIR, 20-60 s of 0-40 Hz noise). With white noise in the target's band (``--identify-excitation
white``: an LS FIR of 1605 taps on 0-9 Hz noise here), the FIR has an unmeasured, spurious gain outside
the band; the law used to normalize its step by the largest gain at any frequency, so that peak (2.3
times the in-band maximum, at 11.8 Hz) made every step 2.3 times too small: 18 tests to -40 dB on the
8 s paper-like target against the study's 8, since 11f5f69 shortened the excitation from 60 s to fit
60 s of rig time. The law now takes the maximum over the band the identification excited.
"""

import json

import numpy as np
import pytest

import dfid_fmi
from dfid_fmi.cli import main
from dfid_fmi.identify import LinearModel, identify, linearize_suspension
from dfid_fmi.identify.excitation import band_limited_noise
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.iterate import PTFxLMS, max_gain_squared
from dfid_fmi.iterate.pt_fxlms import excited_band_hz
from dfid_fmi.targets import preset_target

DURATION_S = 8.0      # the paper study's quick target (dfid paper --quick), so its count is measured, not guessed


def _paper_study_count(tmp_path, target) -> int:
    """Tests to -40 dB (the paper's NEE) of the paper study's PT-Fx-LMS on ``target``: its plant, its
    identification (the quick settings: LMS FIR of 1000 taps, 20 s of 0-40 Hz noise at 2500 N rms, 10 epochs),
    its law and its stop rule, through the study's own run function."""
    from dfid_fmi.experiments import paper
    from dfid_fmi.runner import open_rig
    from dfid_fmi.spec import PlantSpec

    st = paper._Settings(**paper.QUICK)
    assert st.duration_s == DURATION_S
    spec = PlantSpec(str(dfid_fmi.bundled_fmu("suspension")), inputs=("F",), outputs=("y",),
                     start={"linear": False})
    with open_rig(spec) as rig:
        model = identify(rig, "lms", rms=st.id_rms, duration_s=st.id_duration_s, band_hz=st.id_band_hz,
                         n_taps=st.id_taps, epochs=st.id_epochs)
        plant = paper._Plant(model=model, inv_ls=None, inv_lms=None, narx=None, spec=spec, runs_dir=tmp_path)
        res = paper._execute(rig, ("1", "nonlinear", "paper-like", "pt-fxlms"), plant, st, target, PTFxLMS(1.0))
    assert res.converged
    return res.iterations_to_threshold


@pytest.mark.slow
def test_dfid_run_pt_fxlms_is_as_fast_as_the_paper_study(tmp_path):
    target = preset_target("paper-like", DURATION_S, 0.001, seed=0)
    paper_count = _paper_study_count(tmp_path / "paper", target)
    assert paper_count == 8          # dfid paper --quick, results.csv: case 1, nonlinear, paper-like, pt-fxlms

    # 18 before the fix (the step normalized by the model's spurious gain at 11.8 Hz), 7 after
    summary = _dfid_run(tmp_path, target, "white", max_iter=20)
    assert summary["status"] == "converged" and summary["iterations_to_threshold"] <= paper_count


def test_dfid_run_pt_fxlms_on_the_default_identification_is_as_fast_as_the_paper_study(tmp_path):
    """The test-level identification floors its drive spectrum in the target's band, so the model is
    measured where the spring's harmonics of the 2-3 Hz motion lie (4.7-6 Hz), and PT-Fx-LMS converges on it."""
    target = preset_target("paper-like", DURATION_S, 0.001, seed=0)
    summary = _dfid_run(tmp_path, target, "test-level", max_iter=8)   # the paper study's count, measured above
    assert summary["status"] == "converged"


def _dfid_run(tmp_path, target, excitation: str, max_iter: int) -> dict:
    """``dfid run --method pt-fxlms`` on ``target`` with the paper's NEE threshold: its summary.json."""
    csv = write_timeseries_csv(tmp_path / "t.csv", np.arange(len(target)) * 0.001, target, ["y"])
    out = tmp_path / f"cli-{excitation}"
    assert main(["run", "--fmu", "suspension", "--target", str(csv), "--method", "pt-fxlms",
                 "--identify-excitation", excitation, "--threshold-on", "nee", "--max-iter", str(max_iter),
                 "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())


def _band_limited_model(band_hz=(0.0, 9.0), bump=1.5, bump_hz=11.8, n_taps=2048):
    """The linear suspension's FIR plus a gain bump of about ``bump`` times its peak gain at ``bump_hz`` (outside
    ``band_hz``, where a fit to noise in that band has no data), keeping the band-limited record it was
    'identified' from."""
    lin = linearize_suspension(step_size=0.001, n_taps=n_taps)
    n, decay = np.arange(n_taps), 300.0
    amplitude = 2.0 * bump * np.sqrt(max_gain_squared(lin.taps)) / decay
    taps = lin.siso_taps + amplitude * np.sin(2 * np.pi * bump_hz * n * 0.001) * np.exp(-n / decay)
    model = LinearModel(taps=taps, step_size=0.001, inputs=("F",), outputs=("y",), method="ls")
    u = band_limited_noise(30.0, 0.001, band_hz, 1000.0, seed=0, tail_s=n_taps * 0.001)
    model.data = (u, np.zeros_like(u))
    return model


def test_the_step_comes_from_the_excited_band_and_stays_stable_outside_it():
    model = _band_limited_model()
    lo, hi = excited_band_hz(model)
    assert lo == 0.0 and 9.0 < hi < 9.5
    in_band = max_gain_squared(model.taps, band_hz=(lo, hi), step_size=0.001)
    assert max_gain_squared(model.taps) > 1.5 * in_band          # the bump outside the band dominates
    law = PTFxLMS(1.0)
    law.setup(model, np.zeros((20_000, 1)))
    assert law.mu == 1.0 / in_band and law.describe()["out_of_band_weight"] is True
    # the step's gain on the model, mu(f)|G(f)|^2, is the full normalized one in the band and at most mu_n = 1
    # at every frequency (the gradient iteration on the model stays stable everywhere, as before), to within the
    # weight's ripple between the frequencies of its grid (1 % here)
    k = 2 ** 15
    impulse = np.zeros((k, 1))
    impulse[k // 2] = 1.0
    c = law.correction(np.zeros((k, 1)), impulse)[:, 0]            # mu(f) conj(G(f)), centred on the impulse
    loop = np.abs(np.fft.rfft(np.roll(c, -(k // 2))) * np.fft.rfft(model.siso_taps, k))
    gain2 = np.abs(np.fft.rfft(model.siso_taps, k)) ** 2
    f = np.fft.rfftfreq(k, 0.001)
    assert loop.max() <= 1.02
    inside = f < 8.5
    np.testing.assert_allclose(loop[inside], law.mu * gain2[inside], rtol=1e-3, atol=1e-6)


def test_a_model_without_a_record_or_with_its_peak_in_band_keeps_the_former_step():
    lin = linearize_suspension(step_size=0.001, n_taps=1000)
    assert lin.data is None                                        # no record: every frequency, as before
    bare = PTFxLMS(1.0)
    bare.setup(lin, np.zeros((4000, 1)))
    assert bare.mu == 1.0 / max_gain_squared(lin.taps) and bare.describe()["out_of_band_weight"] is False
    # the paper study's kind of model: noise over 0-40 Hz, the largest gain (2.3 Hz) inside: the same step, bit
    # for bit, and no weight
    recorded = LinearModel(taps=lin.taps, step_size=0.001, inputs=("F",), outputs=("y",))
    recorded.data = _band_limited_model(band_hz=(0.0, 40.0), n_taps=1000).data
    law = PTFxLMS(1.0)
    law.setup(recorded, np.zeros((4000, 1)))
    assert law.describe()["gain_band_hz"][1] > 40.0
    assert law.mu == bare.mu and law.describe()["out_of_band_weight"] is False
    e = np.random.default_rng(0).standard_normal((4000, 1))
    assert np.array_equal(law.correction(np.zeros((4000, 1)), e), bare.correction(np.zeros((4000, 1)), e))
