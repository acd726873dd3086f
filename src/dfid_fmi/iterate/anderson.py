"""Anderson acceleration across tests for the adaptive-frf law, its γ fitted per Hann window of the record.

:class:`AndersonAccelerator` keeps the last ``depth`` tests (drive and error) in ring buffers and
extrapolates the current test from them: with ΔU_j = u_k − u_j, ΔE_j = e_k − e_j, γ minimizes
‖e_k − ΔE γ‖ per window and u* = u_k − ΔU γ, e* = e_k − ΔE γ, blended in time by windows that sum to 1
at every row (Anderson 1965; Walker & Ni 2011). The per-window normal equations and the extrapolation are
compiled loops over the buffers, so no temporary of the record's size is made per past test.
"""

from __future__ import annotations

from functools import partial

import numba
import numpy as np

from ._threads import n_threads, run_all, split

__all__ = ["AndersonAccelerator", "hann_partition"]


def hann_partition(k: int, n_win: int) -> list:
    """``n_win`` Hann windows over ``k`` rows with 50 % overlap, normalized to sum to 1 at every row, each as
    ``(first row, weights over its support)``: O(k) memory (a row lies in at most two windows)."""
    if n_win <= 1:
        return [(0, np.ones(k))]
    hop = (k - 1) / (n_win - 1)
    rows = np.arange(k)
    windows, total = [], np.zeros(k)
    for w in range(n_win):
        i0, i1 = max(0, int(np.floor((w - 1) * hop))), min(k, int(np.ceil((w + 1) * hop)) + 1)
        x = (rows[i0:i1] - w * hop) / hop
        weight = np.where(np.abs(x) < 1, 0.5 + 0.5 * np.cos(np.pi * x), 0.0)
        total[i0:i1] += weight
        windows.append((i0, weight))
    return [(i0, weight / total[i0:i0 + weight.size]) for i0, weight in windows]


class AndersonAccelerator:
    """Type-II Anderson extrapolation of a test from the last ``depth`` tests, γ per window of ``window_s``.

    The attributes below exist once :meth:`setup` has sized it to a record.

    Attributes
    ----------
    past_u, past_e : ndarray (depth, K, ·) or None
        The ring buffers of past drives and errors (allocated at the first test kept).
    slots : list of int
        Their slots in use, oldest first.
    """

    def __init__(self, depth: int = 5, window_s: float | None = 4.0):
        self.depth, self.window_s = int(depth), window_s

    def setup(self, k: int, step_size: float, dtype=np.float64) -> None:
        """Windows over a record of ``k`` rows at ``step_size`` [s]; the buffers emptied, of ``dtype``."""
        n_win = 1 if self.window_s is None else max(1, int(round(2 * k * step_size / self.window_s)) - 1)
        windows = hann_partition(k, n_win)                                      # Σ_w = 1 at every row
        self._win_start = np.array([i0 for i0, _ in windows], dtype=np.int64)
        self._win_len = np.array([phi.size for _, phi in windows], dtype=np.int64)
        self._win_offset = np.concatenate([[0], np.cumsum(self._win_len)]).astype(np.int64)
        self._win_phi = np.concatenate([phi for _, phi in windows])
        self.dtype = dtype
        self.past_u = self.past_e = None                                        # ring buffers of past tests
        self.slots = []                                                         # their slots, oldest first

    def extrapolate(self, drive, error):
        """(u*, e*): the drive and error extrapolated from the kept tests, γ fitted per window; (drive, error)
        themselves while none is kept. The test itself is not kept (:meth:`remember`)."""
        order = np.asarray(self.slots, dtype=np.int64)                          # oldest first
        if not order.size:
            return drive, error
        windows = (self._win_start, self._win_len, self._win_phi, self._win_offset)
        n_w = self._win_start.size
        a, b = np.zeros((n_w, order.size, order.size)), np.zeros((n_w, order.size))
        run_all([partial(_anderson_normal, error, self.past_e, order, *windows, w0, w1, a, b)
                 for w0, w1 in split(n_w, n_threads())])                         # the windows in chunks
        reg = (1e-6 * np.trace(a, axis1=1, axis2=2) + 1e-300)[:, None, None] * np.eye(order.size)[None]
        gamma = np.linalg.solve(a + reg, b[:, :, None])[:, :, 0]                 # (W, m)
        u_star, e_star = np.empty_like(drive), np.empty_like(error)
        run_all([partial(_anderson_extrapolate, x, past, order, gamma, *windows, out)   # u* and e* at once
                 for x, past, out in ((drive, self.past_u, u_star), (error, self.past_e, e_star))])
        return u_star, e_star

    def remember(self, drive, error):
        """Keep a test in the ring buffers (the oldest of ``depth`` goes); its stored (drive, error)."""
        if self.past_u is None:
            self.past_u = np.empty((self.depth,) + drive.shape, dtype=self.dtype)
            self.past_e = np.empty((self.depth,) + error.shape, dtype=self.dtype)
        slot = len(self.slots) if len(self.slots) < self.depth else self.slots.pop(0)
        self.past_u[slot] = drive
        self.past_e[slot] = error
        self.slots.append(slot)
        return self.past_u[slot], self.past_e[slot]

    def forget(self) -> None:
        """No kept test (the buffers stay allocated)."""
        self.slots = []


@numba.njit(cache=True, nogil=True)
def _anderson_normal(err, past_e, order, start, length, phi, offset, w0, w1, a, b):
    """Windows w0 … w1 − 1 of (a, b), zero on entry: A_ij = Σ_k φ_w(k) Σ_p Δe_i Δe_j and
    b_i = Σ_k φ_w(k) Σ_p Δe_i e, Δe_i = e − e_(order[i]) (threads: chunks of the windows)."""
    m, p_n = order.size, err.shape[1]
    de = np.empty(m)
    for w in range(w0, w1):
        for r in range(length[w]):
            k = start[w] + r
            ph = phi[offset[w] + r]
            for p in range(p_n):
                e = err[k, p]
                for i in range(m):
                    de[i] = e - past_e[order[i], k, p]
                for i in range(m):
                    b[w, i] += ph * de[i] * e
                    for j in range(i + 1):
                        a[w, i, j] += ph * de[i] * de[j]
        for i in range(m):
            for j in range(i):
                a[w, j, i] = a[w, i, j]


@numba.njit(cache=True, nogil=True)
def _anderson_extrapolate(x, past, order, gamma, start, length, phi, offset, out):
    """out = x − Σ_w φ_w Σ_i γ_wi (x − x_i) (Σ_w φ_w = 1 at every row): u* from the drives, e* from the
    errors (threads: one array each); the even windows, then the odd ones (windows overlap only their
    neighbours). Compiled loops without numba's parallel ones, which run Python code
    (``_numba_unpickle``) at every call, where Ctrl-C has to wait (see ``cli._sigint``)."""
    for k in range(x.shape[0]):
        for c in range(x.shape[1]):
            out[k, c] = x[k, c]
    m = order.size
    n_half = (start.size + 1) // 2
    for parity in range(2):
        for h in range(n_half):
            w = 2 * h + parity
            if w >= start.size:
                continue
            for r in range(length[w]):
                k = start[w] + r
                ph = phi[offset[w] + r]
                for c in range(x.shape[1]):
                    acc = 0.0
                    for i in range(m):
                        acc += gamma[w, i] * (x[k, c] - past[order[i], k, c])
                    out[k, c] -= ph * acc
