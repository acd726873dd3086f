"""Long records in frequency blocks: Welch cross-spectral sums and a two-sided FIR applied by overlap-add.

The inverse-FRF laws work on the whole padded record while it is short (exact). On rig-sized
records (tens of minutes × many channels) a (record × outputs × inputs) frequency array does not
fit, so they keep their FRFs and inverses on a grid of ``n`` points (a frequency resolution finer
than the identified FIR's) and apply an inverse as a two-sided FIR of ``n`` taps, lags −n/2 … n/2 − 1,
by overlap-add over time blocks (:func:`overlap_add`); a secant update's sums of drive and response
changes are Welch averages over Hann segments of ``n`` rows (:func:`welch_sums`).
"""

from __future__ import annotations

from functools import partial

import numpy as np
from scipy import fft as sfft

from ._threads import n_threads, run_all, split

__all__ = ["welch_sums", "overlap_add", "block_grid"]


def block_grid(n_taps: int, block_fft: int | None = None) -> int:
    """Points of the block grid: ``block_fft``, or ``max(2**15, 4 · n_taps)`` rounded up to a fast (even) FFT length."""
    n = block_fft or sfft.next_fast_len(max(2 ** 15, 4 * int(n_taps)), real=True)
    return n + n % 2


def welch_sums(du, dy, n, bins: int | None = None):
    """Σ_s Y_s U_sᴴ (F, P, M) and Σ_s U_s U_sᴴ (F, M, M) over Hann segments of ``n`` rows, 50 % overlap
    (the last segment ends at the record's end; a record shorter than ``n`` is one zero-padded segment).
    With ``bins``, only the first ``bins`` frequencies are summed (the others are left zero)."""
    k = du.shape[0]
    hop = n // 2
    starts = list(range(0, max(k - n, 0) + 1, hop))
    if k > n and starts[-1] != k - n:
        starts.append(k - n)
    win = np.hanning(n + 1)[:-1][:, None]                                       # periodic Hann
    f = n // 2 + 1
    fb = f if bins is None else max(1, min(int(bins), f))
    chunk_n = 8                                                                 # ≤ 8 segments in memory a thread

    def sums(chunks):
        syu = np.zeros((f, dy.shape[1], du.shape[1]), dtype=complex)
        suu = np.zeros((f, du.shape[1], du.shape[1]), dtype=complex)
        for chunk in chunks:
            u = np.zeros((len(chunk), n, du.shape[1]))                          # one contiguous block per segment
            y = np.zeros((len(chunk), n, dy.shape[1]))
            for i, s0 in enumerate(chunk):
                w = window_for(win, k - s0)
                rows = w.shape[0]
                np.multiply(w, du[s0:s0 + rows], out=u[i, :rows])
                np.multiply(w, dy[s0:s0 + rows], out=y[i, :rows])
            u = np.ascontiguousarray(np.transpose(sfft.rfft(u, axis=1)[:, :fb], (1, 2, 0)))  # (fb, M, S)
            y = np.ascontiguousarray(np.transpose(sfft.rfft(y, axis=1)[:, :fb], (1, 2, 0)))  # (fb, P, S)
            uh = np.conj(np.swapaxes(u, 1, 2))                                  # (fb, S, M)
            syu[:fb] += y @ uh
            suu[:fb] += u @ uh
        return syu, suu

    # two partial sums (the first and the second half of the segments) in threads, then added: the
    # same bits whatever the number of threads
    chunks = [starts[c:c + chunk_n] for c in range(0, len(starts), chunk_n)]
    parts = run_all([partial(sums, chunks[lo:hi]) for lo, hi in split(len(chunks), 2)])
    syu, suu = parts[0]
    for more_yu, more_uu in parts[1:]:
        syu += more_yu
        suu += more_uu
    return syu, suu


def window_for(win, rows):
    """The segment's Hann window: ``win`` for a whole segment, a Hann of the record for a shorter one."""
    return win if rows >= win.shape[0] else np.hanning(rows + 1)[:-1][:, None]


def overlap_add(bank, e, n):
    """Σ_l g[l] e[t − l] for the two-sided FIR g of the bank (F = n/2 + 1, M, P) on an ``n``-point grid,
    lags −n/2 … n/2 − 1, over a record e (K, P): overlap-add with FFTs of about 4n points, block by block."""
    k, p_n = e.shape
    m_n = bank.shape[1]
    half = n // 2
    g = np.roll(sfft.irfft(bank, n=n, axis=0, workers=-1), half, axis=0)                   # causal: lag l at row l + n/2
    n_s = sfft.next_fast_len(4 * n, real=True)                                # blocks of n_s − n + 1 rows
    bank_s = sfft.rfft(g, n=n_s, axis=0, workers=-1)                                        # (F_s, M, P)
    del g
    block = n_s - n + 1
    out = np.zeros((k, m_n))

    def blocks(starts):
        for b0 in starts:
            seg = e[b0:b0 + block]
            e_f = sfft.rfft(seg, n=n_s, axis=0)                                   # (F_s, P)
            if m_n == p_n == 1:
                y = sfft.irfft(bank_s[:, 0, 0] * e_f[:, 0], n=n_s)[:, None]
            else:
                y = sfft.irfft(np.einsum("fmp,fp->fm", bank_s, e_f), n=n_s, axis=0)  # (n_s, M)
            length = seg.shape[0] + n - 1                                       # the linear convolution's support
            t0 = b0 - half                                                      # output row of y[0]
            a, b = max(t0, 0), min(t0 + length, k)
            if b > a:
                out[a:b] += y[a - t0:b - t0]

    # a block's output overlaps its neighbours' only (n − 1 < block rows): the even blocks at once, then
    # the odd ones, in threads (chunks of consecutive blocks); each output row is the same sum as in a serial loop
    starts = list(range(0, k, block))
    for parity in (0, 1):
        mine = starts[parity::2]
        run_all([partial(blocks, mine[lo:hi]) for lo, hi in split(len(mine), n_threads())])
    return out
