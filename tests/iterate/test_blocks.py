"""Long records in frequency blocks: overlap-add of a two-sided FIR, Welch secant sums, blocked inverse FRF."""

import numpy as np
import pytest


def test_overlap_add_is_the_linear_convolution_with_the_two_sided_filter():
    from dfid_fmi.iterate._blocks import overlap_add

    rng = np.random.default_rng(1)
    n, k = 256, 3000                                 # many blocks, a partial last one
    bank = np.fft.rfft(rng.standard_normal((n, 2, 3)), axis=0)            # (F, M=2, P=3)
    g = np.fft.irfft(bank, n=n, axis=0)                                    # lag l at row l mod n
    e = rng.standard_normal((k, 3))
    got = overlap_add(bank, e, n)
    want = np.zeros((k, 2))
    lags = np.r_[np.arange(n // 2), np.arange(-n // 2, 0)]
    for m in range(2):
        for p in range(3):
            full = np.convolve(e[:, p], np.roll(g[:, m, p], n // 2))       # lag -n/2 at index 0
            want[:, m] += full[n // 2:n // 2 + k]
    assert lags.size == n
    np.testing.assert_allclose(got, want, atol=1e-10 * np.abs(want).max())


def test_welch_sums_recover_a_known_frf():
    from dfid_fmi.iterate._blocks import welch_sums
    from scipy import signal

    rng = np.random.default_rng(2)
    du = rng.standard_normal((200_000, 1))
    b, a = signal.butter(2, 0.1)
    dy = signal.lfilter(b, a, du, axis=0)
    n = 4096
    syu, suu = welch_sums(du, dy, n)
    h_est = syu[:, 0, 0] / suu[:, 0, 0].real
    _, h_true = signal.freqz(b, a, worN=n // 2 + 1, whole=False, include_nyquist=True)
    band = slice(5, n // 8)                          # where the filter passes (the estimate's noise is relative)
    assert np.max(np.abs(h_est[band] - h_true[band]) / np.abs(h_true[band])) < 0.02


def test_inverse_frf_blocked_form_agrees_with_the_exact_one(linear_rig, model, target):
    from dfid_fmi.iterate import InverseFRF

    exact, blocked = InverseFRF(), InverseFRF(blocked=True, block_fft=4096)
    for law in (exact, blocked):
        law.setup(model, target)
    assert blocked.describe()["form"] == "blocked" and blocked.inverse.shape[0] == 4096 // 2 + 1
    z = np.zeros_like(target)
    ce, cb = exact.correction(z, target), blocked.correction(z, target)
    assert np.linalg.norm(cb - ce) / np.linalg.norm(ce) < 1e-3
    long_law = InverseFRF()
    long_law.setup(model, np.zeros((600_000, 1)) + target[:1])
    assert long_law.describe()["form"] == "blocked"


def test_pt_fxlms_long_records_correlate_block_by_block_to_the_same_gradient():
    from scipy import signal

    from dfid_fmi.iterate.pt_fxlms import pt_fxlms_batch

    rng = np.random.default_rng(4)
    taps = rng.standard_normal((300, 2, 3)) * np.exp(-np.arange(300) / 60.0)[:, None, None]
    error = rng.standard_normal((4 * 32768 + 5000, 2))            # long enough for the blocked form
    got = pt_fxlms_batch(error, taps)
    want = np.zeros((error.shape[0], 3))
    for m in range(3):
        for p in range(2):
            want[:, m] += signal.oaconvolve(error[:, p], taps[::-1, p, m])[299:299 + error.shape[0]]
    np.testing.assert_allclose(got, want, atol=1e-9 * np.abs(want).max())


@pytest.mark.slow
def test_the_blocked_kernels_give_the_same_bits_on_one_thread_and_on_two(monkeypatch, model):
    """The blocked pieces that run in threads (overlap-add, Welch sums, the Anderson step), see ``_threads``."""
    from dfid_fmi.iterate import AdaptiveInverseFRF
    from dfid_fmi.iterate._blocks import overlap_add, welch_sums

    rng = np.random.default_rng(0)
    k, n = 70_000, 4096
    e = rng.standard_normal((k, 3))
    bank = rng.standard_normal((n // 2 + 1, 2, 3)) + 1j * rng.standard_normal((n // 2 + 1, 2, 3))
    du, dy = rng.standard_normal((k, 2)), rng.standard_normal((k, 3))
    target = np.sin(2 * np.pi * 1.5 * np.arange(k) * model.step_size)[:, None] * 0.01
    results = {}
    for threads in ("1", "2"):
        monkeypatch.setenv("DFID_THREADS", threads)
        law = AdaptiveInverseFRF(blocked=True, block_fft=n)
        law.setup(model, target)
        drive, error = np.zeros_like(target), target.copy()
        corrections = []
        for _ in range(4):                                      # the Anderson step once it has past tests
            du_law = law.correction(drive, error)
            corrections.append(du_law)
            drive = drive + du_law
            error = 0.5 * error + 1e-3 * np.tanh(drive)
        results[threads] = [overlap_add(bank, e, n), *welch_sums(du, dy, n, bins=500), *corrections]
    for one, two in zip(results["1"], results["2"]):
        assert np.array_equal(one, two)
