"""Lur'e models: linear dynamics with a static nonlinearity of the output fed back (black box, SISO).

Many test articles are a linear structure plus a few nonlinear forces that depend on the
article's own motion: end stops and bump stops on the deflection, a damper on the deflection
rate, friction on the velocity, a cubic spring. Whatever the forces are, they are functions of the
output and its rate, and they act on the output through linear dynamics. The Lur'e form
(Lur'e 1944; identified as a "nonlinear feedback" block structure, Schoukens & Tiels 2017)

    y = G_u * u - G_f * Σ_m θ_m φ_m(y(t-1), ẏ(t-1))

states just that: ``G_u`` (FIR) from the drive, ``G_f`` (FIR) from the nonlinear force, and the
force a sum of fixed basis functions of the output deviation and its backward-difference rate, one
sample back so the model runs forward in time. The basis is generic, not polynomial only: x|x|,
x³, one-sided hinges at 0.5, 1 and 2 standard deviations, saturations tanh(x/c)·c at 0.1 and 0.3,
and |x| (a rectifier), of each of the two signals normalized by its RMS. ``structure="one-path"``
ties ``G_f = G_u`` (the force enters where the drive does: a force-driven mass, a servo whose
friction acts at its force), ``"two-path"`` fits both (a rig pad that moves the wheel while the
suspension's forces act on the body), ``"auto"`` fits both and keeps the one that simulates its
own records best.

The fit is alternating least squares in the series-parallel form (the measured output inside the
basis), all linear solves: θ given the FIRs (M unknowns), then each FIR given the rest (a
Toeplitz least-squares FIR, :func:`~dfid_fmi.identify.fir.ls_fir_records`). The model is then
judged in free run (:meth:`LureModel.simulate`), which is what an iteration on it uses; a free run
that diverges returns NaN from the sample where it left the data's range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
from scipy import signal

from ..errors import DfidConfigError
from .fir import ls_fir_records

__all__ = ["LureModel", "fit_lure", "BASIS"]

#: the basis functions of the nonlinear force, each applied to the output deviation and to its rate (both
#: normalized by their RMS): (kind, parameter)
BASIS = (("x|x|", 0.0), ("x^3", 0.0), ("hinge+", 0.5), ("hinge-", 0.5), ("hinge+", 1.0), ("hinge-", 1.0),
         ("hinge+", 2.0), ("hinge-", 2.0), ("tanh", 0.1), ("tanh", 0.3), ("|x|", 0.0))
_KIND = {"x|x|": 0, "x^3": 1, "hinge+": 2, "hinge-": 3, "tanh": 4, "|x|": 5}
_STRUCTURES = ("one-path", "two-path", "auto")


def _phi(kind: int, c: float, x: np.ndarray) -> np.ndarray:
    if kind == 0:
        return x * np.abs(x)
    if kind == 1:
        return x ** 3
    if kind == 2:
        return np.maximum(x - c, 0.0)
    if kind == 3:
        return np.minimum(x + c, 0.0)
    if kind == 4:
        return np.tanh(x / c) * c
    return np.abs(x)


@numba.njit(cache=True)
def _phi_one(kind, c, x):
    if kind == 0:
        return x * abs(x)
    if kind == 1:
        return x * x * x
    if kind == 2:
        return x - c if x > c else 0.0
    if kind == 3:
        return x + c if x < -c else 0.0
    if kind == 4:
        return np.tanh(x / c) * c
    return abs(x)


@numba.njit(cache=True)
def _free_run(lin, gf, theta, kinds, params, signals, y_scale, v_scale, h, limit):
    """y[t] = lin[t] - Σ_j gf[j] F[t-j], F[t] = Σ_m θ_m φ_m(y[t-1], ẏ[t-1]); NaN from where |y| > limit."""
    n, q = lin.shape[0], gf.shape[0]
    y = np.zeros(n)
    force = np.zeros(n)
    for t in range(n):
        p = y[t - 1] if t >= 1 else 0.0
        v = (y[t - 1] - y[t - 2]) / h if t >= 2 else 0.0
        acc = 0.0
        for m in range(theta.shape[0]):
            x = p / y_scale if signals[m] == 0 else v / v_scale
            acc += theta[m] * _phi_one(kinds[m], params[m], x)
        force[t] = acc
        out = lin[t]
        for j in range(min(q, t + 1)):
            out -= gf[j] * force[t - j]
        if not np.isfinite(out) or abs(out) > limit:
            for s in range(t, n):
                y[s] = np.nan
            return y
        y[t] = out
    return y


@dataclass
class LureModel:
    """A fitted Lur'e model (see the module docstring).

    Attributes
    ----------
    g_u, g_f : ndarray (Q,)
        FIR from the drive and from the nonlinear force [output unit per input unit, per sample].
    theta : ndarray (2·len(BASIS),)
        Coefficients of the basis functions, output deviation first, then its rate.
    y_scale, v_scale : float
        RMS of the output deviation [output unit] and of its rate [output unit / s] in the fit records.
    step_size : float
        Sample time [s].
    operating_point : float
        Output at rest under zero drive [output unit].
    structure : str
        ``"one-path"`` (``g_f`` is ``g_u``) or ``"two-path"``.
    info : dict
        Fit figures: ``fit_db`` (free-run NEE of the fit records, mean over records), ``alternations``.
    """

    g_u: np.ndarray
    g_f: np.ndarray
    theta: np.ndarray
    y_scale: float
    v_scale: float
    step_size: float
    operating_point: float = 0.0
    structure: str = "one-path"
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        self._kinds = np.array([_KIND[k] for _ in range(2) for k, _ in BASIS], dtype=np.int64)
        self._params = np.array([c for _ in range(2) for _, c in BASIS], dtype=np.float64)
        self._signals = np.repeat(np.arange(2), len(BASIS)).astype(np.int64)

    def features(self, deviation: np.ndarray) -> np.ndarray:
        """The basis functions (K, 2·len(BASIS)) of a measured output deviation (K,), one sample back."""
        y = np.asarray(deviation, dtype=np.float64).reshape(-1)
        p = np.concatenate([[0.0], y[:-1]]) / self.y_scale
        v = np.concatenate([[0.0, 0.0], np.diff(y)[:-1]]) / (self.step_size * self.v_scale)
        return np.column_stack([_phi(int(k), float(c), p if s == 0 else v)
                                for k, c, s in zip(self._kinds, self._params, self._signals)])

    def simulate(self, drive, *, deviation: bool = False) -> np.ndarray:
        """Free-run response (K, 1) to ``drive`` (K,) or (K, 1) from rest; NaN from where it diverges
        (beyond 1e3 times the fit records' RMS)."""
        u = np.ascontiguousarray(np.asarray(drive, dtype=np.float64).reshape(-1))
        lin = signal.fftconvolve(u, self.g_u)[:u.size]
        y = _free_run(lin, np.ascontiguousarray(self.g_f), np.ascontiguousarray(self.theta), self._kinds,
                      self._params, self._signals, self.y_scale, self.v_scale, self.step_size, 1e3 * self.y_scale)
        return (y if deviation else y + self.operating_point)[:, None]


def _records(records, operating_point):
    out = []
    for i, (u, y) in enumerate(records):
        u, y = np.asarray(u, dtype=np.float64), np.asarray(y, dtype=np.float64)
        one_column = all(x.ndim == 1 or (x.ndim == 2 and x.shape[1] == 1) for x in (u, y))
        if not one_column or u.size != y.size:
            raise DfidConfigError(f"record {i}: a Lur'e model is single-input single-output with one drive and one "
                                  f"response column of equal length, got {u.shape} and {y.shape}", field="records")
        out.append((u.reshape(-1), y.reshape(-1) - operating_point))
    if not out:
        raise DfidConfigError("fit_lure: no record", field="records")
    return out


def _nee_db(sim, y) -> float:
    ref = y - y.mean()
    e = sim - y
    e = e - e.mean()
    return float(10 * np.log10(np.sum(e ** 2) / max(np.sum(ref ** 2), 1e-300)))


def _fit_one(recs, n_taps, step_size, operating_point, g0, two_path, n_alt, ridge):
    y_scale = float(np.sqrt(np.mean(np.concatenate([y for _, y in recs]) ** 2))) or 1.0
    v_scale = float(np.sqrt(np.mean(np.concatenate([np.diff(y) for _, y in recs]) ** 2))) / step_size or 1.0
    g_u = np.array(g0, dtype=np.float64).reshape(-1)[:n_taps] if g0 is not None else \
        ls_fir_records([(u, y) for u, y in recs], n_taps)[:, 0, 0]
    model = LureModel(g_u, g_u.copy(), np.zeros(2 * len(BASIS)), y_scale, v_scale, step_size,
                      float(operating_point), "two-path" if two_path else "one-path")
    feats = [model.features(y) for _, y in recs]

    def conv(x, g):
        return signal.fftconvolve(x, g)[:x.size]

    g_f = g_u.copy()
    theta = model.theta
    for _ in range(n_alt):
        # θ given the FIRs: y - G_u u = -(G_f φ) θ
        a = np.vstack([signal.fftconvolve(f, g_f[:, None], axes=0)[:f.shape[0]] for f in feats])
        b = np.concatenate([y - conv(u, g_u) for u, y in recs])
        col = np.sqrt(np.mean(a ** 2, axis=0))
        col[col == 0] = 1.0
        an = a / col
        normal = an.T @ an
        normal[np.diag_indices_from(normal)] += ridge * np.trace(normal) / normal.shape[0] + 1e-300
        theta = -np.linalg.solve(normal, an.T @ b) / col
        forces = [f @ theta for f in feats]
        if two_path:
            g_u = ls_fir_records([(u, y + conv(fz, g_f)) for (u, y), fz in zip(recs, forces)], n_taps)[:, 0, 0]
            if any(np.any(fz) for fz in forces):
                g_f = -ls_fir_records([(fz, y - conv(u, g_u)) for (u, y), fz in zip(recs, forces)], n_taps)[:, 0, 0]
        else:
            g_u = ls_fir_records([(u - fz, y) for (u, y), fz in zip(recs, forces)], n_taps)[:, 0, 0]
            g_f = g_u
    model.g_u, model.g_f, model.theta = g_u, (g_u if not two_path else g_f), theta
    scores = []
    for u, y in recs:
        sim = model.simulate(u, deviation=True)[:, 0]
        scores.append(_nee_db(sim, y) if np.all(np.isfinite(sim)) else np.inf)
    model.info = {"fit_db": float(np.mean(scores)), "alternations": int(n_alt), "n_taps": int(n_taps)}
    return model


def fit_lure(records, n_taps: int, step_size: float, operating_point: float = 0.0, *, g0=None,
             structure: str = "auto", n_alt: int = 12, ridge: float = 1e-6) -> LureModel:
    """Fit a Lur'e model to (drive, response) records.

    Parameters
    ----------
    records : list of (drive, response)
        Drive (K,) or (K, 1) [input unit] and absolute response (K,) or (K, 1) [output unit], each record
        starting from rest.
    n_taps : int
        FIR length of ``G_u`` and ``G_f`` [samples] (the identified linear model's, as a rule).
    step_size : float
        Sample time [s].
    operating_point : float
        Output at rest under zero drive [output unit].
    g0 : array (Q,), optional
        Starting FIR (the identified linear model's taps); default: a least-squares FIR of the records.
    structure : {"auto", "one-path", "two-path"}
        See the module docstring; ``"auto"`` keeps the structure whose free run fits the records better.
    n_alt : int
        Alternations of the least-squares fit (default 12: on the zoo, 4 left the asym-damper's free run
        divergent).
    ridge : float
        Tikhonov regularization of θ, relative to the mean diagonal of its normal equations.

    Returns
    -------
    LureModel
        ``info["fit_db"]``: free-run NEE of the records [dB] (``inf`` when the free run diverges on one).
    """
    if structure not in _STRUCTURES:
        raise DfidConfigError(f"fit_lure: structure must be one of {_STRUCTURES}, got {structure!r}", field="structure")
    if int(n_alt) < 1:
        raise DfidConfigError(f"fit_lure: n_alt must be >= 1, got {n_alt!r}", field="n_alt")
    recs = _records(records, operating_point)
    if not any(np.any(u) for u, _ in recs):
        raise DfidConfigError("fit_lure: no record with a non-zero drive", field="records")
    kinds = ("one-path", "two-path") if structure == "auto" else (structure,)
    fits = [_fit_one(recs, int(n_taps), float(step_size), operating_point, g0, k == "two-path", int(n_alt), ridge)
            for k in kinds]
    best = min(fits, key=lambda m: m.info["fit_db"])
    if len(fits) > 1:
        best.info["structures_db"] = {m.structure: m.info["fit_db"] for m in fits}
    return best
