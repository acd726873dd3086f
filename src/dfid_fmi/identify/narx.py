"""Black-box nonlinear models: polynomial NARX, fitted by equation error then output error.

    z_k = c0 + Σ_{i=1..na} a_i z_{k−i} + Σ_{j=j0..nb} b_j u_{k−j} + Σ_t c_t · Π (z_{k−l})^p

with ``z = y − y_rest`` the output deviation and the monomials ``Π (z_{k−l})^p`` of degrees 2 …
``degree`` in the ``nl`` most recent outputs. Nothing of a rig's equations is used: the structure
is generic and the coefficients come from (drive, response) records. Single input, single output.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations_with_replacement

import numba
import numpy as np

from ..metrics import nee_db

__all__ = ["NarxModel", "fit_narx", "identification_data", "narx_for_rig"]


def _monomials(nl: int, degree: int):
    terms = []
    for deg in range(2, degree + 1):
        for combo in combinations_with_replacement(range(1, nl + 1), deg):
            terms.append(combo)
    lags = np.zeros((len(terms), degree), dtype=np.int64)   # 0 = unused factor slot
    for t, combo in enumerate(terms):
        lags[t, :len(combo)] = combo
    return lags


@numba.njit(cache=True)
def _simulate(u, a, b, j0, c, lags, c0, zs, us, z0):
    """Free-run simulation; u (K,), returns z (K,) in physical units (scaled internally)."""
    n = u.shape[0]
    na = a.shape[0]
    nb = b.shape[0]
    z = np.zeros(n)
    for k in range(n):
        acc = c0
        for i in range(na):
            if k - 1 - i >= 0:
                acc += a[i] * z[k - 1 - i]
        for j in range(nb):
            kk = k - (j + j0)
            if kk >= 0:
                acc += b[j] * u[kk] / us
        for t in range(lags.shape[0]):
            term = c[t]
            for f in range(lags.shape[1]):
                lag = lags[t, f]
                if lag == 0:
                    break
                term *= z[k - lag] if k - lag >= 0 else 0.0
            acc += term
        if not np.isfinite(acc) or abs(acc) > 1e6:
            for kk in range(k, n):
                z[kk] = np.nan
            return z * zs + z0
        z[k] = acc
    return z * zs + z0


@dataclass
class NarxModel:
    """A fitted polynomial NARX model (see the module docstring)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    c0: float
    lags: np.ndarray
    j0: int
    u_scale: float
    z_scale: float
    operating_point: float
    step_size: float
    info: dict = field(default_factory=dict)

    def simulate(self, drive, *, deviation: bool = False) -> np.ndarray:
        """Response (K, 1) to a drive (K,) or (K, 1) from rest; NaN from where it blew up."""
        u = np.ascontiguousarray(np.asarray(drive, dtype=np.float64).reshape(-1))
        z = _simulate(u, self.a, self.b, self.j0, self.c, self.lags, self.c0, self.z_scale, self.u_scale, 0.0)
        return (z if deviation else z + self.operating_point)[:, None]

    def nee_db(self, drive, response) -> float:
        """NEE [dB] of the free-run simulation against a measured response (deviations)."""
        y = np.asarray(response, dtype=np.float64).reshape(-1) - self.operating_point
        sim = self.simulate(drive, deviation=True)[:, 0]
        if not np.all(np.isfinite(sim)):
            return float("inf")
        return nee_db(y - sim, y)


def _regressors(u, z, na, nb, j0, lags):
    n = u.shape[0]
    start = max(na, nb + j0 - 1, int(lags.max()) if lags.size else 0)
    cols = [np.ones(n - start)]
    for i in range(1, na + 1):
        cols.append(z[start - i:n - i])
    for j in range(j0, nb + 1):
        cols.append(u[start - j:n - j])
    for t in range(lags.shape[0]):
        term = np.ones(n - start)
        for lag in lags[t]:
            if lag == 0:
                break
            term = term * z[start - lag:n - lag]
        cols.append(term)
    return np.column_stack(cols), z[start:], start


def fit_narx(drive, response, step_size: float, *, operating_point=None, na: int = 2, nb: int = 2,
             nl: int = 2, degree: int = 3, feedthrough: bool = False, output_error: bool = True,
             max_nfev: int = 60) -> NarxModel:
    """Fit a polynomial NARX model to one or more (drive, response) records.

    Parameters
    ----------
    drive, response : array_like or list of them
        Records (K,) / (K, 1); several records are fitted together (each starts from rest).
    step_size : float
        Sample time [s] (kept with the model).
    operating_point : float, optional
        Output at rest (default: the first response sample).
    na, nb : int
        Output and input lags.
    nl, degree : int
        Lags and largest degree of the output monomials.
    feedthrough : bool
        Include ``u_k`` (only for outputs with direct feedthrough).
    output_error : bool
        Refine the equation-error fit by minimizing the free-run simulation error
        (``scipy.optimize.least_squares``), which is what matters for iterating on the model.
    """
    from scipy import optimize

    drives = drive if isinstance(drive, (list, tuple)) else [drive]
    resps = response if isinstance(response, (list, tuple)) else [response]
    drives = [np.asarray(d, dtype=np.float64).reshape(-1) for d in drives]
    resps = [np.asarray(r, dtype=np.float64).reshape(-1) for r in resps]
    y0 = float(resps[0][0]) if operating_point is None else float(operating_point)
    keep = [i for i, (d, r) in enumerate(zip(drives, resps)) if np.any(d) and np.any(r != y0)]
    if not keep:
        raise ValueError("fit_narx needs at least one record with a non-zero drive and response")
    drives = [drives[i] for i in keep]
    resps = [resps[i] for i in keep]
    zs = float(np.sqrt(np.mean(np.concatenate([r - y0 for r in resps]) ** 2))) or 1.0
    us = float(np.sqrt(np.mean(np.concatenate(drives) ** 2))) or 1.0
    lags = _monomials(nl, degree) if degree >= 2 else np.zeros((0, 1), dtype=np.int64)
    j0 = 0 if feedthrough else 1
    xs, ts = [], []
    for d, r in zip(drives, resps):
        x, t, _ = _regressors(d / us, (r - y0) / zs, na, nb, j0, lags)
        xs.append(x)
        ts.append(t)
    x = np.vstack(xs)
    t = np.concatenate(ts)
    col = np.sqrt(np.mean(x * x, axis=0))
    col[col == 0] = 1.0
    theta = np.linalg.lstsq(x / col, t, rcond=None)[0] / col
    nlin = 1 + na + (nb - j0 + 1)

    def unpack(th):
        return th[1:1 + na], th[1 + na:nlin], th[nlin:], th[0]

    def model_of(th):
        a, b, c, c0 = unpack(th)
        return NarxModel(a=np.ascontiguousarray(a), b=np.ascontiguousarray(b), c=np.ascontiguousarray(c),
                         c0=float(c0), lags=lags, j0=j0, u_scale=us, z_scale=zs, operating_point=y0,
                         step_size=float(step_size))

    info = {"na": na, "nb": nb, "nl": nl, "degree": degree, "feedthrough": feedthrough,
            "terms": int(theta.size), "samples": int(t.size)}
    model = model_of(theta)
    info["equation_error_nee_db"] = float(np.mean([model.nee_db(d, r) for d, r in zip(drives, resps)]))
    if output_error:
        def residual(th):
            m = model_of(th)
            out = []
            for d, r in zip(drives, resps):
                sim = m.simulate(d, deviation=True)[:, 0]
                res = (r - y0) - sim
                out.append(np.where(np.isfinite(res), res, 1e3 * zs) / zs)
            return np.concatenate(out)

        sol = optimize.least_squares(residual, theta, x_scale="jac", max_nfev=max_nfev, method="trf")
        cand = model_of(sol.x)
        cand_nee = float(np.mean([cand.nee_db(d, r) for d, r in zip(drives, resps)]))
        if cand_nee < info["equation_error_nee_db"]:
            model, theta = cand, sol.x
        info["output_error_nee_db"] = cand_nee
        info["nfev"] = int(sol.nfev)
    info["nee_db"] = float(np.mean([model.nee_db(d, r) for d, r in zip(drives, resps)]))
    model.info = info
    return model


def identification_data(rig, model):
    """The (drive, absolute response) record a LinearModel was identified from.

    Uses the record kept in memory, or regenerates the excitation from ``model.info`` (band,
    rms, duration, seed: the excitations are deterministic) and plays it on ``rig`` again.
    """
    from .excitation import band_limited_noise

    if getattr(model, "data", None) is not None:
        return model.data
    info = model.info
    if info.get("excitation") != "band_limited_noise":
        raise ValueError("the model carries no identification record and its excitation cannot be regenerated "
                         f"(method {model.method!r}); identify again in this session")
    rms = np.atleast_1d(np.asarray(info["rms"], dtype=np.float64))
    u = band_limited_noise(info["duration_s"], rig.step_size, tuple(info["band_hz"]), 1.0, seed=info["seed"],
                           n_channels=len(rig.inputs), tail_s=info["n_taps"] * rig.step_size) * rms
    return u, rig.play(u)


def narx_for_rig(rig, model, **fit_options) -> NarxModel:
    """Fit a NARX model on the identification record of ``model`` (see :func:`identification_data`)."""
    if len(rig.inputs) != 1 or len(rig.outputs) != 1:
        raise ValueError("NARX models here are single-input single-output; the rig has inputs "
                         f"{list(rig.inputs)} and outputs {list(rig.outputs)}")
    u, y = identification_data(rig, model)
    return fit_narx(u, y, rig.step_size, operating_point=float(model.operating_point[0]), **fit_options)
