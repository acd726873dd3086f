"""The regularized inverse bank shared by inverse-frf and adaptive-frf."""

import numpy as np


def test_the_tikhonov_inverse_bank():
    from dfid_fmi.iterate.inverse_frf import tikhonov_inverse

    rng = np.random.default_rng(4)
    h = rng.standard_normal((50, 1, 1)) + 1j * rng.standard_normal((50, 1, 1))
    g2 = np.abs(h[:, 0, 0]) ** 2
    assert np.allclose(tikhonov_inverse(h, 1e-3)[:, 0, 0], np.conj(h[:, 0, 0]) / (g2 + 1e-3 * g2.max()))
    for shape in ((40, 3, 3), (40, 4, 2)):                       # square, and more outputs than inputs
        h = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        eps = 1e-2 * max(np.linalg.norm(hf, 2) for hf in h) ** 2
        want = np.stack([np.linalg.inv(hf.conj().T @ hf + eps * np.eye(shape[2])) @ hf.conj().T for hf in h])
        got = tikhonov_inverse(h.copy(), 1e-2, block=7)             # several blocks
        assert got.shape == (shape[0], shape[2], shape[1]) and np.allclose(got, want, atol=1e-12)
    square = rng.standard_normal((10, 2, 2)) + 0j
    assert tikhonov_inverse(square, 1e-3, overwrite=True) is square
