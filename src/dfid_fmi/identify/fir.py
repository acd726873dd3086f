"""FIR identification from (drive, response) records: normalized LMS and least squares.

All kernels fit ``y[k, p] = Σ_m Σ_{q<Q} g[q, p, m] · u[k−q, m]`` for each output column, with
``u[k] = 0`` before the record (the rig starts at rest). ``y`` is the response *deviation* from
the operating point.

Shape contract (the same for one input as for several):

* drive ``u``: (K,) or (K, M); response ``y``: (K,) or (K, P) — a 1-D array is one column;
* taps: always (Q, P, M), as :class:`~dfid_fmi.identify.LinearModel` keeps them (one input
  gives (Q, P, 1), never (Q, P) or (Q,));
* LMS learning curve: always (epochs, P).
"""

from __future__ import annotations

import sys
import time

import numba
import numpy as np
from scipy import linalg, signal

from ..errors import DfidConfigError
from ..metrics import nee_db

__all__ = ["lms_fir", "ls_fir", "ls_fir_records", "nlms_epoch", "fit_nee_db"]


def _as_columns(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return x.reshape(-1, 1) if x.ndim <= 1 else x


def _check(u, y, n_taps):
    """Validate a (drive, response) record: ``u`` (K, M), ``y`` (K, P) C-contiguous, ``n_taps``."""
    u, y = _as_columns(u), _as_columns(y)
    if u.ndim != 2 or y.ndim != 2 or y.shape[0] != u.shape[0]:
        raise DfidConfigError(f"drive u ({u.shape}) and response y ({y.shape}) must be (K,) or (K, columns) "
                              "arrays with the same number of rows", field="y")
    n_taps = _check_n_taps(n_taps, u.shape[0])
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise DfidConfigError("drive u and response y must be finite", field="u" if not np.all(np.isfinite(u)) else "y")
    silent = [j for j in range(u.shape[1]) if not np.any(u[:, j])]
    if silent:
        raise DfidConfigError("the drive u is all zeros: nothing to identify from" if u.shape[1] == 1 else
                              f"drive u channel(s) {silent} are all zeros: every input must be excited", field="u")
    return np.ascontiguousarray(u), np.ascontiguousarray(y), n_taps


def _check_n_taps(n_taps, n_samples: int) -> int:
    n_taps = int(n_taps)
    if n_taps < 1:
        raise DfidConfigError(f"n_taps must be >= 1, got {n_taps}", field="n_taps")
    if n_taps > n_samples:
        raise DfidConfigError(f"n_taps = {n_taps} is larger than the data ({n_samples} samples): "
                              "use fewer taps or a longer excitation", field="n_taps")
    return n_taps


@numba.njit(cache=True)
def _nlms_epoch_mimo(u, y, w, mu_n, eps):
    """One pass of multichannel normalized LMS for one output: w (M, Q), u (K, M), y (K,)."""
    n, m_n = u.shape
    q_len = w.shape[1]
    norm = 0.0
    err_energy = 0.0
    for k in range(n):
        for m in range(m_n):
            norm += u[k, m] * u[k, m]
            if k >= q_len:
                norm -= u[k - q_len, m] * u[k - q_len, m]
        if norm < 0.0:
            norm = 0.0
        top = min(q_len, k + 1)
        yhat = 0.0
        for m in range(m_n):
            for q in range(top):
                yhat += w[m, q] * u[k - q, m]
        e = y[k] - yhat
        err_energy += e * e
        g = mu_n * e / (norm + eps)
        for m in range(m_n):
            for q in range(top):
                w[m, q] += g * u[k - q, m]
    return err_energy


@numba.njit(cache=True)
def nlms_epoch(u, y, w, mu_n, eps):
    """One pass of single-input normalized LMS over a record; adapts ``w`` in place.

    For k = 0 .. K−1: ``e = y[k] − Σ_q w[q]·u[k−q]`` (the a-priori error, ``u`` zero before the
    record), then ``w[q] += mu_n · e · u[k−q] / (‖window‖² + eps)`` with the squared norm of the
    last Q drive samples. The building block of :func:`lms_fir` (and of adaptive inverse designs).

    Parameters
    ----------
    u : ndarray, shape (K,), float64
        Drive (the filter input).
    y : ndarray, shape (K,), float64
        Desired signal.
    w : ndarray, shape (Q,), float64
        FIR weights, updated in place.
    mu_n : float
        Normalized step (stable for 0 < mu_n < 2).
    eps : float
        Regularization added to the window norm (> 0 keeps the step bounded on silent windows).

    Returns
    -------
    float
        The a-priori error energy ``Σ e²`` over the pass.
    """
    n = u.shape[0]
    q_len = w.shape[0]
    norm = 0.0
    err_energy = 0.0
    for k in range(n):
        norm += u[k] * u[k]
        if k >= q_len:
            norm -= u[k - q_len] * u[k - q_len]
            if norm < 0.0:
                norm = 0.0
        top = min(q_len, k + 1)
        yhat = 0.0
        for q in range(top):
            yhat += w[q] * u[k - q]
        e = y[k] - yhat
        err_energy += e * e
        g = mu_n * e / (norm + eps)
        for q in range(top):
            w[q] += g * u[k - q]
    return err_energy


def _check_lms_settings(mu_n, epochs, decay_epochs) -> int:
    if not (0 < mu_n < 2):
        raise DfidConfigError(f"mu_n must be in (0, 2) for a stable normalized LMS, got {mu_n}", field="mu_n")
    epochs = int(epochs)
    if epochs < 1:
        raise DfidConfigError(f"epochs must be >= 1, got {epochs}", field="epochs")
    if decay_epochs is not None and not decay_epochs > 0:
        raise DfidConfigError(f"decay_epochs must be > 0 or None, got {decay_epochs}", field="decay_epochs")
    return epochs


def lms_fir(u, y, n_taps: int = 1000, epochs: int = 100, mu_n: float = 0.5, decay_epochs: float | None = 5.0,
            regularization: float = 0.1, progress: bool = False):
    """Normalized LMS FIR identification (Widrow & Stearns), several passes over the record.

    Parameters
    ----------
    u : array_like, shape (K,) or (K, M)
        Drive (input units); M > 1 columns: multichannel LMS of the P x M bank.
    y : array_like, shape (K,) or (K, P)
        Response deviation from the operating point (output units).
    n_taps : int
        FIR length Q.
    epochs : int
        Passes over the record.
    mu_n : float
        Initial normalized step, ``w += mu · e · x / (xᵀx + δ)``; stable for 0 < mu < 2.
    decay_epochs : float or None
        Step schedule ``mu = mu_n / (1 + epoch / decay_epochs)`` (None: constant). With a
        constant step the weights keep tracking the record (the a-priori error looks better
        than any fixed filter achieves); the decaying step makes them settle.
    regularization : float
        δ relative to ``Q · mean(u²)``: keeps the normalized step bounded where the input
        window is nearly empty (fades, silent tails).
    progress : bool
        Print one line per 10 epochs to stderr.

    Returns
    -------
    taps : ndarray, shape (Q, P, M)
        Also for one input (M = 1).
    learning_curve_db : ndarray, shape (epochs, P)
        NEE [dB] of the a-priori prediction error over each epoch.
    """
    u, y, n_taps = _check(u, y, n_taps)
    epochs = _check_lms_settings(mu_n, epochs, decay_epochs)
    m_n, p_n = u.shape[1], y.shape[1]
    # one input runs the 1-D kernel (w (Q,)), several the multichannel one (w (M, Q))
    x = np.ascontiguousarray(u[:, 0]) if m_n == 1 else u
    kernel = nlms_epoch if m_n == 1 else _nlms_epoch_mimo
    eps = regularization * float(np.sum(x * x)) / x.shape[0] * n_taps + 1e-300
    taps = np.zeros((n_taps, p_n, m_n))
    curve = np.zeros((epochs, p_n))
    t0 = time.perf_counter()
    for p in range(p_n):
        yp = np.ascontiguousarray(y[:, p])
        energy = float(np.dot(yp, yp))
        w = np.zeros(n_taps) if m_n == 1 else np.zeros((m_n, n_taps))
        for ep in range(epochs):
            mu = mu_n if decay_epochs is None else mu_n / (1.0 + ep / decay_epochs)
            curve[ep, p] = 10 * np.log10(max(kernel(x, yp, w, mu, eps) / energy, 1e-300))
            if progress and ((ep + 1) % 10 == 0 or ep + 1 == epochs):
                print(f"  LMS output {p + 1}/{p_n} epoch {ep + 1}/{epochs}: NEE {curve[ep, p]:.1f} dB "
                      f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
        taps[:, p, :] = w.reshape(m_n, n_taps).T
    return taps, curve


def ls_fir(u, y, n_taps: int = 1000, ridge: float = 1e-4):
    """Least-squares FIR fit by a Toeplitz (Levinson) solve of the normal equations.

    The normal equations use the record's auto-correlation, which is exact when the drive ends
    with at least ``n_taps − 1`` zeros (a silent tail) and a close approximation otherwise.

    Parameters
    ----------
    u, y, n_taps
        As :func:`lms_fir`.
    ridge : float
        Tikhonov regularization relative to the drive energy. It keeps the solve well posed where
        the excitation has no energy (above its band): with 1e-10 the taps of a 0–40 Hz fit of
        the bundled suspension are wrong by 18x their norm outside the band while predicting the
        in-band data to -64 dB; the default 1e-4 keeps them within ~2 % at -63.6 dB.

    Returns
    -------
    taps : ndarray, shape (Q, P, M)
        Also for one input (M = 1). M > 1: the block-Toeplitz normal equations solved by the block Levinson
        recursion (Cholesky when its residual is poor).
    """
    u, y, n_taps = _check(u, y, n_taps)
    if u.shape[1] > 1:
        return _ls_fir_mimo(u, y, n_taps, ridge)
    x = u[:, 0]
    rhs = np.column_stack([_xcorr(y[:, p], x, n_taps) for p in range(y.shape[1])])
    return _solve_siso(_xcorr(x, x, n_taps), rhs, ridge)


def ls_fir_records(records, n_taps: int, ridge: float = 1e-4) -> np.ndarray:
    """Least-squares single-input FIR fitted jointly to several (drive, response-deviation) records.

    Each record starts from rest; the normal equations are the sums of the records' own
    correlations (no record runs into the next). Records with an all-zero drive are skipped.

    Parameters
    ----------
    records : iterable of (u, y)
        Drive (K,) or (K, 1) and response deviation (K,) or (K, P) per record (K may differ).
    n_taps, ridge
        As :func:`ls_fir`.

    Returns
    -------
    taps : ndarray, shape (Q, P, 1)
    """
    n_taps = int(n_taps)
    if n_taps < 1:
        raise DfidConfigError(f"n_taps must be >= 1, got {n_taps}", field="n_taps")
    r_uu = np.zeros(n_taps)
    rhs = None
    for i, (u, y) in enumerate(records):
        u, y = _as_columns(u), _as_columns(y)
        if u.ndim != 2 or u.shape[1] != 1 or y.ndim != 2 or y.shape[0] != u.shape[0]:
            raise DfidConfigError(f"record {i}: ls_fir_records takes a one-column drive u and a response y with "
                                  f"the same number of rows, got u {u.shape} and y {y.shape}", field="records")
        u = u[:, 0]
        if not np.any(u):
            continue
        _check_n_taps(n_taps, u.shape[0])
        r_uu += _xcorr(u, u, n_taps)
        part = np.column_stack([_xcorr(y[:, p], u, n_taps) for p in range(y.shape[1])])
        rhs = part if rhs is None else rhs + part
    if rhs is None:
        raise DfidConfigError("ls_fir_records: no record with a non-zero drive", field="records")
    return _solve_siso(r_uu, rhs, ridge)


def _solve_siso(r_uu, rhs, ridge):
    """Toeplitz normal equations ``R_uu g = r_yu`` (ridge on the diagonal) per column: taps (Q, P, 1)."""
    col = r_uu.copy()
    col[0] *= 1.0 + ridge
    return np.column_stack([linalg.solve_toeplitz(col, rhs[:, p]) for p in range(rhs.shape[1])])[:, :, None]


def _xcorr(a, b, n_lags):
    """r[l] = Σ_k a[k + l] · b[k] for l = 0 .. n_lags-1 (by FFT)."""
    n = a.shape[0]
    return signal.correlate(a, b, mode="full", method="fft")[n - 1:n - 1 + n_lags]


def _ls_fir_mimo(u, y, n_taps, ridge):
    """Block-Toeplitz normal equations of the P x M FIR bank (M·Q unknowns), solved by the block Levinson
    recursion (:func:`_solve_block_toeplitz`), densely by Cholesky when the recursion breaks down."""
    n, m_n = u.shape
    q = n_taps
    # c[d][a, b] = Σ_k u_a[k + d] u_b[k]: the normal matrix's block (i, j) is c[j - i] (c[i - j].T below)
    c = np.empty((q, m_n, m_n))
    for a in range(m_n):
        for b in range(a, m_n):
            c[:, a, b] = _xcorr(u[:, a], u[:, b], q)
            if a != b:
                c[:, b, a] = _xcorr(u[:, b], u[:, a], q)
    c[0][np.diag_indices(m_n)] += ridge * np.mean(np.diag(c[0]))
    rhs = np.empty((q, m_n, y.shape[1]))
    for a in range(m_n):
        for p in range(y.shape[1]):
            rhs[:, a, p] = _xcorr(y[:, p], u[:, a], q)   # Σ y[k] u_a[k - i]
    sol = _solve_block_toeplitz(c, rhs)
    if sol is None or _residual(c, sol, rhs) > _LEVINSON_RESIDUAL:
        sol = _solve_block_toeplitz_dense(c, rhs)
    return np.transpose(sol, (0, 2, 1))                   # (Q, P, M)


#: relative residual of the block Levinson solution above which the normal equations are solved by Cholesky
#: instead: the recursion's error grows faster with the condition number than Cholesky's (measured on a
#: 3-input, 400-tap system: 1e-11 against 1e-12 at condition 3e4, 1e-6 against 2e-8 at 3e8, useless at 2e12)
_LEVINSON_RESIDUAL = 1e-8


def _block_toeplitz_times(c, x):
    """``T x`` for the block-Toeplitz ``T[i, j] = c[j − i]`` (``c[−d] = c[d].T``) by FFT: c (Q, M, M),
    x (Q, M, P)."""
    q = c.shape[0]
    ahead = signal.fftconvolve(x[::-1, None, :, :], c[:, :, :, None], axes=0)[:q][::-1]   # Σ_{d≥0} c[d] x[i+d]
    lower = np.transpose(c, (0, 2, 1)).copy()
    lower[0] = 0.0
    behind = signal.fftconvolve(x[:, None, :, :], lower[:, :, :, None], axes=0)[:q]        # Σ_{d≥1} c[d].T x[i-d]
    return (ahead + behind).sum(axis=2)


def _residual(c, x, rhs) -> float:
    """Relative residual ``|T x − rhs| / |rhs|`` of a block-Toeplitz solve."""
    scale = np.linalg.norm(rhs)
    return float(np.linalg.norm(_block_toeplitz_times(c, x) - rhs) / scale) if scale > 0 else 0.0


def _solve_block_toeplitz(c, rhs):
    """Solve ``Σ_j T[i, j] x[j] = rhs[i]`` (i, j < Q) for the block-Toeplitz ``T[i, j] = c[j − i]``,
    ``c[−d] = c[d].T`` (symmetric positive definite), by the block Levinson recursion in O(Q² M³).

    Parameters
    ----------
    c : ndarray (Q, M, M)
        Blocks at lags 0 .. Q−1.
    rhs : ndarray (Q, M, P)

    Returns
    -------
    ndarray (Q, M, P), or None when the recursion meets a singular step or leaves the finite numbers
    (the caller then solves densely).

    Notes
    -----
    The multichannel recursion of Whittle (1963) and Wiggins & Robinson (1965): with ``f`` and ``b`` the
    solutions of ``T_n f = [I, 0, ..., 0]`` and ``T_n b = [0, ..., 0, I]`` (``T_n`` the leading n x n
    blocks), each order n → n+1 combines ``[f; 0]`` and ``[0; b]`` so that the new row (for ``f``) and the
    new column (for ``b``) vanish, and the solution gains ``b_{n+1} (rhs[n] − ε)``.
    """
    q, m, _ = c.shape
    n_rhs = rhs.shape[2]
    # the blocks as rows (M, Q·M): c[j - n] for j = 0 .. n-1 is back[:, (q-1-n)·M : (q-1)·M] (c[-d] = c[d].T),
    # c[i + 1] for i = 0 .. n-1 is ahead[:, M : (n+1)·M]
    back = np.ascontiguousarray(np.transpose(c, (0, 2, 1))[::-1].transpose(1, 0, 2).reshape(m, q * m))
    ahead = np.ascontiguousarray(c.transpose(1, 0, 2).reshape(m, q * m))
    eye = np.eye(m)
    f, b = np.zeros((q * m, m)), np.zeros((q * m, m))          # (Q·M, M): block j in rows j·M .. (j+1)·M
    f_new, b_new = np.zeros_like(f), np.zeros_like(b)
    x = np.zeros((q * m, n_rhs))
    rhs = rhs.reshape(q * m, n_rhs)
    try:
        c0_inv = np.linalg.solve(c[0], eye)
        f[:m] = b[:m] = c0_inv
        x[:m] = c0_inv @ rhs[:m]
        for n in range(1, q):
            nm, row = n * m, back[:, (q - 1 - n) * m:(q - 1) * m]
            eps_f = row @ f[:nm]                                    # the new row of T [f; 0]
            eps_b = ahead[:, m:nm + m] @ b[:nm]                     # the first row of T [0; b]
            eps_x = row @ x[:nm]
            alpha = np.linalg.solve(eye - eps_b @ eps_f, eye)
            delta = np.linalg.solve(eye - eps_f @ eps_b, eye)
            np.matmul(f[:nm], alpha, out=f_new[:nm])
            f_new[nm:nm + m] = 0.0
            f_new[m:nm + m] -= b[:nm] @ (eps_f @ alpha)
            np.matmul(f[:nm], -eps_b @ delta, out=b_new[:nm])
            b_new[nm:nm + m] = 0.0
            b_new[m:nm + m] += b[:nm] @ delta
            f, f_new, b, b_new = f_new, f, b_new, b
            x[:nm + m] += b[:nm + m] @ (rhs[nm:nm + m] - eps_x)
    except np.linalg.LinAlgError:
        return None
    return x.reshape(q, m, n_rhs) if np.all(np.isfinite(x)) else None


def _solve_block_toeplitz_dense(c, rhs):
    """:func:`_solve_block_toeplitz` by building T (QM x QM) and a Cholesky solve."""
    q, m, _ = c.shape
    lags = np.arange(q)
    diff = lags[None, :] - lags[:, None]                   # j - i
    blocks = np.where((diff >= 0)[:, :, None, None], c[np.abs(diff)],
                      np.transpose(c, (0, 2, 1))[np.abs(diff)])    # (Q, Q, M, M): T[i, j]
    big = np.transpose(blocks, (0, 2, 1, 3)).reshape(q * m, q * m)
    sol = linalg.solve(big, rhs.reshape(q * m, -1), assume_a="pos")
    return sol.reshape(q, m, -1)


def fit_nee_db(taps, u, y) -> float:
    """NEE [dB] of the FIR prediction against ``y`` (deviations) over the record.

    ``taps`` (Q, P, M) as the kernels return them ((Q,) and (Q, P) are read as one input).
    """
    from .model import fir_filter

    taps = np.asarray(taps)
    if taps.ndim == 1:
        taps = taps[:, None]
    if taps.ndim == 2:
        taps = taps[:, :, None]
    y = np.asarray(y, dtype=np.float64)
    y = y[:, None] if y.ndim == 1 else y
    pred = fir_filter(taps, np.asarray(u, dtype=np.float64).reshape(len(y), -1))
    return nee_db(y - pred, y)
