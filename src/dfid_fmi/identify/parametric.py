"""A parametric linear model for plants whose pulse response outlasts the identification record.

An FIR needs the whole pulse response: a lightly damped mode that rings for minutes cannot be fitted
with taps from a record of tens of seconds (least squares needs several samples per tap), and an FIR cut
short misses the tail of every test's response. A rational model ``A(q) y = B(q) u`` has a handful of
coefficients whatever the memory: its poles carry the decay. Fitted here by least squares (ARX, then
Steiglitz–McBride passes that refilter the record by ``1/A`` so the fit approaches the output error's, not
the equation error's, which at a fine step weights the high frequencies), per output with one denominator
for all its inputs, the order chosen on a fresh record. The result is expressed as the FIR the laws use,
as long as the records it has to predict (every test starts from rest and lasts the target's length, so
taps beyond that are never used).
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from ..metrics import nee_db

__all__ = ["fit_rational", "simulate_rational", "rational_taps", "ORDERS"]

#: denominator orders tried (the numerator has as many coefficients plus the feedthrough)
ORDERS = (2, 4, 6, 8, 12, 16)
#: Steiglitz–McBride refiltering passes after the ARX start
SM_PASSES = 8


def _stable(a: np.ndarray) -> np.ndarray:
    """``a`` with its roots outside the unit circle reflected inside (same magnitude response shape)."""
    r = np.roots(a)
    out = np.abs(r) >= 1.0
    if not np.any(out):
        return a
    r[out] = 1.0 / np.conj(r[out])
    return np.real(np.poly(r)) * a[0]


def _lagged(x: np.ndarray, lags) -> np.ndarray:
    """Columns ``x[k - lag]`` (zero before the record: it starts from rest)."""
    n = x.shape[0]
    cols = np.zeros((n, len(lags)))
    for j, lag in enumerate(lags):
        if lag < n:
            cols[lag:, j] = x[:n - lag]
    return cols


def _ls_one(records, p: int, na: int, nb: int, delay: int, a_pre=None):
    """One least-squares fit of output ``p``: ``(a (na+1,), b (M, delay+nb+1))``; the records prefiltered by
    ``1/a_pre`` when given (a Steiglitz–McBride pass)."""
    rows, rhs = [], []
    for u, y in records:
        yp = y[:, p]
        if a_pre is not None:
            u = signal.lfilter([1.0], a_pre, u, axis=0)
            yp = signal.lfilter([1.0], a_pre, yp)
        blocks = [-_lagged(yp, range(1, na + 1))]
        blocks += [_lagged(u[:, m], range(delay, delay + nb + 1)) for m in range(u.shape[1])]
        rows.append(np.hstack(blocks))
        rhs.append(yp)
    phi, target = np.vstack(rows), np.concatenate(rhs)
    scale = np.maximum(np.sqrt(np.mean(phi ** 2, axis=0)), 1e-300)
    theta = np.linalg.lstsq(phi / scale, target, rcond=None)[0] / scale
    a = np.concatenate([[1.0], theta[:na]])
    m_n = records[0][0].shape[1]
    b = np.zeros((m_n, delay + nb + 1))
    b[:, delay:] = theta[na:].reshape(m_n, nb + 1)
    return a, b


def simulate_rational(a_list, b_list, u: np.ndarray) -> np.ndarray:
    """The rational model's response (K, P) to ``u`` (K, M) from rest."""
    u = np.asarray(u, dtype=np.float64).reshape(np.shape(u)[0], -1)
    out = np.zeros((u.shape[0], len(a_list)))
    for p, (a, b) in enumerate(zip(a_list, b_list)):
        for m in range(u.shape[1]):
            out[:, p] += signal.lfilter(b[m], a, u[:, m])
    return out


def rational_taps(a_list, b_list, n_taps: int) -> np.ndarray:
    """The rational model's pulse response as FIR taps (n_taps, P, M)."""
    pulse = np.zeros(int(n_taps))
    pulse[0] = 1.0
    m_n = b_list[0].shape[0]
    taps = np.zeros((int(n_taps), len(a_list), m_n))
    for p, (a, b) in enumerate(zip(a_list, b_list)):
        for m in range(m_n):
            taps[:, p, m] = signal.lfilter(b[m], a, pulse)
    return taps


def fit_rational(records, fresh, *, delays=None, orders=ORDERS):
    """The rational model (one denominator per output) that predicts the ``fresh`` record best.

    Parameters
    ----------
    records : list of (u (K, M), y (K, P))
        Identification records, response deviations from rest, each starting from rest.
    fresh : (u, y)
        A record not fitted on, where the order is chosen (free-run NEE per output).
    delays : sequence of int, optional
        Per output, the samples before the drive shows in it (default 0).
    orders : sequence of int
        Denominator orders tried.

    Returns
    -------
    dict
        ``a`` and ``b`` (per output), ``orders`` (per output), ``fresh_db`` (per output, the free-run NEE on
        the fresh record) and ``poles`` (per output).
    """
    records = [(np.asarray(u, dtype=np.float64).reshape(len(u), -1), np.asarray(y, dtype=np.float64).reshape(len(y), -1))
               for u, y in records]
    fu, fy = (np.asarray(x, dtype=np.float64).reshape(len(x), -1) for x in fresh)
    p_n = records[0][1].shape[1]
    delays = [0] * p_n if delays is None else [int(max(0, d)) for d in delays]
    n_min = min(u.shape[0] for u, _ in records)
    out = {"a": [], "b": [], "orders": [], "fresh_db": [], "poles": []}
    for p in range(p_n):
        best = None
        for na in orders:
            if (na + records[0][0].shape[1] * (na + 1)) * 4 > sum(u.shape[0] for u, _ in records) or na >= n_min:
                break
            try:
                a, b = _ls_one(records, p, na, na, delays[p])
                a = _stable(a)
                for _ in range(SM_PASSES):
                    a, b = _ls_one(records, p, na, na, delays[p], a_pre=a)
                    a = _stable(a)
            except (np.linalg.LinAlgError, ValueError):
                continue
            sim = simulate_rational([a], [b], fu)[:, 0]
            if not np.all(np.isfinite(sim)):
                continue
            db = float(nee_db(fy[:, p] - sim, fy[:, p]))
            if best is None or db < best[0]:
                best = (db, na, a, b)
        if best is None:
            return None
        db, na, a, b = best
        out["a"].append(a)
        out["b"].append(b)
        out["orders"].append(int(na))
        out["fresh_db"].append(db)
        out["poles"].append(np.roots(a))
    return out


def slowest_time_constant_s(poles, h: float) -> float:
    """The longest decay time constant [s] among discrete ``poles`` at step ``h`` (inf for |z| >= 1)."""
    r = float(np.max(np.abs(np.concatenate([np.atleast_1d(p) for p in poles])))) if len(poles) else 0.0
    if r >= 1.0:
        return float("inf")
    return float(-h / np.log(r)) if r > 0 else 0.0
