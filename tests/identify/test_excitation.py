import numpy as np
import pytest

from dfid_fmi.identify import band_limited_noise, chirp, multisine, pink_noise

H = 0.001


def _band_share(x, lo, hi, fs=1000.0):
    spec = np.abs(np.fft.rfft(x[:, 0])) ** 2
    f = np.fft.rfftfreq(x.shape[0], 1 / fs)
    return spec[(f >= lo) & (f <= hi)].sum() / spec.sum()


def test_band_limited_noise_is_reproducible_and_in_band():
    a = band_limited_noise(20, H, (2.0, 30.0), rms=100.0, seed=7)
    b = band_limited_noise(20, H, (2.0, 30.0), rms=100.0, seed=7)
    c = band_limited_noise(20, H, (2.0, 30.0), rms=100.0, seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert a.shape == (20000, 1) and a.dtype == np.float64
    assert np.sqrt(np.mean(a ** 2)) == pytest.approx(100.0, rel=1e-12)
    assert a[0, 0] == 0.0 and abs(a[-1, 0]) < 1e-6 * 100  # faded in and out
    # the fades leak a little energy outside the band; nearly all of it stays inside
    assert _band_share(a, 1.5, 30.5) > 0.995


def test_tail_and_channels():
    x = band_limited_noise(5, H, (0, 40), rms=1.0, seed=0, n_channels=3, tail_s=0.5)
    assert x.shape == (5500, 3)
    assert np.all(x[5000:] == 0)
    corr = np.corrcoef(x[:5000].T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.1)  # independent channels


def test_pink_noise_slope():
    x = pink_noise(60, H, (1.0, 100.0), rms=1.0, seed=3, fade_s=0.0)
    spec = np.abs(np.fft.rfft(x[:, 0])) ** 2
    f = np.fft.rfftfreq(x.shape[0], H)
    low = spec[(f >= 2) & (f < 4)].mean()
    high = spec[(f >= 40) & (f < 80)].mean()
    assert 10 * np.log10(low / high) == pytest.approx(10 * np.log10(60 / 3), abs=1.5)


def test_multisine_lines_and_chirp():
    x = multisine(10, H, (1.0, 20.0), rms=2.0, seed=1, period_s=2.0)
    spec = np.abs(np.fft.rfft(x[:, 0]))
    f = np.fft.rfftfreq(x.shape[0], H)
    lines = f[spec > 0.01 * spec.max()]
    assert lines.min() >= 1.0 - 1e-9 and lines.max() <= 20.0 + 1e-9
    assert np.allclose(lines % 0.5, 0.0, atol=1e-9)  # the 1/period grid
    np.testing.assert_allclose(x[:2000], x[2000:4000])  # periodic
    ch = chirp(10, H, (1.0, 20.0), rms=3.0)
    assert np.sqrt(np.mean(ch ** 2)) == pytest.approx(3.0)
    assert _band_share(ch, 0.5, 30.0) > 0.98  # a sweep leaks a little past its end frequencies


@pytest.mark.parametrize("kwargs, match", [
    (dict(band_hz=(10, 5)), "low < high"),
    (dict(band_hz=(0, 600)), "Nyquist"),
    (dict(rms=-1), "rms"),
    (dict(band_hz="wide"), "pair"),
])
def test_bad_parameters(kwargs, match):
    args = dict(duration_s=1.0, step_size_s=H, band_hz=(0, 40), rms=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        band_limited_noise(**args)
