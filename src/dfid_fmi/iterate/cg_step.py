"""The adaptive-frf law's step solved over the record by preconditioned conjugate gradients.

The regularized frequency-domain inverse is the least-squares step for an infinitely long record; near the
record's start its correction would need drive before t = 0, which is cut off. :class:`CGStep` refines it
on ``min ‖e − Ĥ B x‖² + λ ‖x‖²`` with the drive change ``B x`` confined to the record, the band and the
fades, started from and preconditioned by the frequency-domain inverse: the norm-optimal step of ILC
(Amann, Owens & Rogers 1996) on the secant-updated model of :class:`~.secant_frf.SecantFRF`.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as sfft

__all__ = ["CGStep"]


class CGStep:
    """``iterations`` preconditioned CG iterations on the record for the step on a :class:`~.secant_frf.SecantFRF`.

    :meth:`setup` binds it to the FRF model (read at every call: Ĥ changes between tests) and the record's
    fade (K, 1).
    """

    def __init__(self, iterations: int = 10):
        self.iterations = int(iterations)

    def setup(self, frf, fade) -> None:
        self.frf, self.fade = frf, fade

    def fft(self, x):
        return sfft.rfft(x, n=self.frf.n_fft, axis=0, workers=-1)

    def ifft(self, x, k):
        return sfft.irfft(x, n=self.frf.n_fft, axis=0, workers=-1)[:k]

    def confine(self, x, adjoint=False):
        """B x: ``x`` (K, M) filtered by the band weight (zero phase) and faded at the record's ends; or Bᵀ x
        (faded, then filtered: the filter is symmetric on the record, the fade diagonal, but they do not commute)."""
        k = x.shape[0]
        if adjoint:
            x = x * self.fade
        out = self.ifft(self.fft(x) * self.frf.weight[:, None], k)
        return out if adjoint else out * self.fade

    def through_model(self, du, adjoint=False):
        """Ĥ du on the record (K, M) → (K, P), or the adjoint Ĥᴴ applied to (K, P) → (K, M), truncated to K rows."""
        h = self.frf.h
        spec = self.fft(du)[:, :, None]
        out = (np.conj(np.swapaxes(h, 1, 2)) @ spec) if adjoint else (h @ spec)
        return self.ifft(out[:, :, 0], du.shape[0])

    def solve(self, error, lam):
        """The drive change x (before B) from ``iterations`` preconditioned conjugate-gradient iterations on
        (Aᵀ A + λ) x = Aᵀ e, A = Ĥ B on the record, started from the frequency-domain inverse; ``lam`` is the
        frequency-domain inverse's regularization, a scalar, or per frequency (F,) a zero-phase filter on the
        record.

        The preconditioner is the normal operator's circulant approximation, per frequency
        (W² ĤᴴĤ + λ I)⁻¹ (band weight W; the fades and the record's ends left out): with W = 1 it is the
        frequency-domain inverse, so only what the record's ends change is left to iterate on (circulant
        preconditioning of Toeplitz least squares, Strang 1986, T. Chan 1988)."""
        h, weight = self.frf.h, self.frf.weight
        k = error.shape[0]
        per_bin = np.ndim(lam) > 0
        lam_b = lam[:, None, None] if per_bin else lam
        hh = np.conj(np.swapaxes(h, 1, 2))                                      # (F, M, P)
        gram = hh @ h                                                           # (F, M, M)
        eye = np.eye(h.shape[2])[None]
        start = np.linalg.solve(gram + lam_b * eye, hh @ self.fft(error)[:, :, None])[:, :, 0]
        x = self.ifft(start, k)                                                 # the frequency-domain inverse
        circulant_inv = np.linalg.inv(weight[:, None, None] ** 2 * gram + lam_b * eye)
        del gram, hh, start

        def precondition(v):
            return self.ifft((circulant_inv @ self.fft(v)[:, :, None])[:, :, 0], k)

        def normal(v):
            if not per_bin:
                return self.confine(self.through_model(self.through_model(self.confine(v)), adjoint=True),
                                    adjoint=True) + lam * v
            # λ(f) as a zero-phase filter on the record, summed with Bᵀ's band filter before one inverse FFT
            v_f = self.fft(v)
            z = self.through_model(self.through_model(self.ifft(v_f * weight[:, None], k) * self.fade),
                                   adjoint=True)
            return self.ifft(self.fft(z * self.fade) * weight[:, None] + lam[:, None] * v_f, k)

        return self._iterate(normal, precondition, self.confine(self.through_model(error, adjoint=True),
                                                                  adjoint=True), x)

    def _iterate(self, normal, precondition, rhs, x):
        """Preconditioned CG on ``normal(x) = rhs`` from ``x``, ``iterations`` steps (fewer once r·z ≤ 0)."""
        r = rhs - normal(x)
        z = precondition(r)
        p = z.copy()
        rz = float(np.vdot(r, z))
        for _ in range(self.iterations):
            if rz <= 0:
                break
            q = normal(p)
            alpha = rz / float(np.vdot(p, q))
            x = x + alpha * p
            r = r - alpha * q
            z = precondition(r)
            rz, rz_old = float(np.vdot(r, z)), rz
            p = z + (rz / rz_old) * p
        return x
