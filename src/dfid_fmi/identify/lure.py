"""Lur'e models: linear dynamics with a static nonlinearity of the output fed back (black box).

It stays one module because the single- and multi-channel models, their compiled free runs and their
alternating fits share one feature basis and one fitting scheme, and change together.

Many test articles are a linear structure plus a few nonlinear forces that depend on the
article's own motion: end stops and bump stops on the deflection, a damper on the deflection
rate, friction on the velocity, a cubic spring. Whatever the forces are, they are functions of the
output and its rate, and they act on the output through linear dynamics. The Lur'e form
(Lur'e 1944; identified as a "nonlinear feedback" block structure, Schoukens & Tiels 2017)

    y = G_u * u - G_f * Σ_m θ_m φ_m(y(t-1), ẏ(t-1))

states just that: ``G_u`` (FIR) from the drive, ``G_f`` (FIR) from the nonlinear force, and the
force a sum of fixed basis functions of the output deviation and its backward-difference rate, one
sample back so the model runs forward in time. The basis is generic, not polynomial only: x|x|,
x³, one-sided hinges at 0.5, 1 and 2 standard deviations, saturations tanh(x/c)·c at 0.01, 0.03, 0.1
and 0.3 (the narrow ones: Coulomb friction, a sign function smoothed well below the RMS rate), and |x|
(a rectifier), of each of the two signals normalized by its RMS. ``structure="one-path"``
ties ``G_f = G_u`` (the force enters where the drive does: a force-driven mass, a servo whose
friction acts at its force), ``"two-path"`` fits both (a rig pad that moves the wheel while the
suspension's forces act on the body), ``"auto"`` fits both and keeps the one that simulates its
own records best.

A steep function of the rate (Coulomb friction, whose force changes by its full height within a
fraction of the RMS velocity) fed back one sample late acts like an explicit Euler step of a stiff damper:
the free run chatters around zero velocity instead of sticking. With one channel the rate is therefore
implicit by default (``rate="implicit"``): the force over a sample depends on the mean rate over that
sample, ``(y(t) - y(t-1))/h``, and every step solves its scalar equation for ``y(t)`` (Newton, safeguarded
by bisection: a backward-Euler treatment of the rate terms, the position terms staying one sample back).
On the zoo's friction carriage the implicit free run follows the stick-slip the explicit one chatters
through (``benchmarks/bench_zoo.py`` writes the fits to ``benchmarks/results/``).
``rate="auto"`` fits both and keeps the better free run.

A filled-rubber mount or any article with rate-independent loss has forces that depend on the
motion's history, not on the current state: hysteresis, which no static function describes. With
one channel the basis therefore also holds five hysteresis operators of the output deviation,
Bouc-Wen operators with n = 1 (Bouc 1967, Wen 1976; a smooth version of the play operators of a
Prandtl-Ishlinskii model): ``dz = dx (1 - (β sgn(dx z) + γ)|z|)`` with ``β = γ = 1/(2c)``, which
follows the deviation ``x`` after a reversal and saturates at ±c, at widths c = 0.03, 0.1, 0.3, 1 and
3 RMS (:data:`HYSTERESIS_WIDTHS`), fed back through the same FIR as the static functions.
``hysteresis="auto"`` (the default) fits the model with and without them and keeps the better
free run, so a plant without hysteresis keeps the model without them (the zoo's Bouc-Wen mount is
the plant that needs them).

The fit is alternating least squares in the series-parallel form (the measured output inside the
basis), all linear solves: θ given the FIRs (M unknowns), then each FIR given the rest (a
Toeplitz least-squares FIR, :func:`~dfid_fmi.identify.fir.ls_fir_records`). The model is then
judged in free run (:meth:`LureModel.simulate`), which is what an iteration on it uses; a free run
that diverges returns NaN from the sample where it left the data's range.

With several channels (:class:`MimoLureModel`, fitted when the records have several columns) the
structure is one-path, ``y = G_u * (u - F)``: ``G_u`` the P x M FIR bank, and each of the M forces
``F_i = Σ_n θ_in φ_n`` a sum of the basis functions of *every* output's deviation and rate (forces
that act where the actuators push, and depend on the article's motion anywhere: corner springs
and dampers of a body on several actuators). Its FIR step is the block-Toeplitz least squares of
:func:`~dfid_fmi.identify.fir.ls_fir` on the records joined by silent gaps (M·Q unknowns, solved by
the block Levinson recursion). It takes ``n_alt=8`` alternations: on the zoo's coupled 2x2 plant the
free run still improves from 4 to 8 and little after, and each alternation is one FIR solve.

It stays one module because the one-channel and several-channel models share the basis functions,
the free-run kernels and the alternating fit, and this description is a tenth of its length.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
from scipy import fft as sp_fft, signal

from ..errors import DfidConfigError
from .fir import _ls_fir_mimo, ls_fir_records
from .model import fir_filter

__all__ = ["LureModel", "MimoLureModel", "fit_lure", "BASIS", "HYSTERESIS_WIDTHS"]

#: the basis functions of the nonlinear force, each applied to the output deviation and to its rate (both
#: normalized by their RMS): (kind, parameter)
BASIS = (("x|x|", 0.0), ("x^3", 0.0), ("hinge+", 0.5), ("hinge-", 0.5), ("hinge+", 1.0), ("hinge-", 1.0),
         ("hinge+", 2.0), ("hinge-", 2.0), ("tanh", 0.01), ("tanh", 0.03), ("tanh", 0.1), ("tanh", 0.3),
         ("|x|", 0.0))
#: with several channels the basis adds x itself: the FIR bank starts as the equivalent linearization G_eq of the
#: records, and y = G_eq (u - F) holds exactly with F = (the forces) - (their linear part), which needs x
MIMO_BASIS = tuple(b for b in BASIS if b not in (("tanh", 0.01), ("tanh", 0.03))) + (("x", 0.0),)
#: widths (in RMS of the output deviation) of the hysteresis operators of the single-channel basis
HYSTERESIS_WIDTHS = (0.03, 0.1, 0.3, 1.0, 3.0)
_KIND = {"x|x|": 0, "x^3": 1, "hinge+": 2, "hinge-": 3, "tanh": 4, "|x|": 5, "x": 6}
_STRUCTURES = ("one-path", "two-path", "auto")
_RATES = ("explicit", "implicit")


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
    if kind == 6:
        return x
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
    if kind == 6:
        return x
    return abs(x)


@numba.njit(cache=True)
def _dphi_one(kind, c, x):
    """d φ / d x of :func:`_phi_one`."""
    if kind == 0:
        return 2.0 * abs(x)
    if kind == 1:
        return 3.0 * x * x
    if kind == 2:
        return 1.0 if x > c else 0.0
    if kind == 3:
        return 1.0 if x < -c else 0.0
    if kind == 4:
        th = np.tanh(x / c)
        return 1.0 - th * th
    if kind == 6:
        return 1.0
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@numba.njit(cache=True)
def _rate_residual(y, b, y_prev, g0, theta, kinds, params, signals, scale):
    """r(y) = y - b + g0 Σ_rate θ_m φ_m((y - y_prev)/scale) and dr/dy (the implicit step's equation)."""
    w = (y - y_prev) / scale
    s = 0.0
    ds = 0.0
    for m in range(kinds.shape[0]):
        if signals[m] == 1:
            s += theta[m] * _phi_one(kinds[m], params[m], w)
            ds += theta[m] * _dphi_one(kinds[m], params[m], w)
    return y - b + g0 * s, 1.0 + g0 * ds / scale, s


@numba.njit(cache=True)
def _implicit_step(b, y_prev, guess, g0, theta, kinds, params, signals, scale, tol):
    """The root of :func:`_rate_residual` nearest ``guess`` (Newton, safeguarded by bisection on a bracket found
    by stepping out from the guess); returns (y, the rate part of the force)."""
    r, d, s = _rate_residual(guess, b, y_prev, g0, theta, kinds, params, signals, scale)
    if abs(r) <= tol:
        return guess, s
    step = max(abs(r), tol)
    lo = hi = guess
    r_lo = r
    found = False
    for _ in range(80):                       # bracket: step out on both sides, doubling
        lo -= step
        hi += step
        r_lo = _rate_residual(lo, b, y_prev, g0, theta, kinds, params, signals, scale)[0]
        if r_lo * r < 0:
            hi, found = guess, True
            break
        if _rate_residual(hi, b, y_prev, g0, theta, kinds, params, signals, scale)[0] * r < 0:
            lo, r_lo, found = guess, r, True
            break
        step *= 2.0
    if not found:
        return np.nan, np.nan
    x = guess
    for _ in range(100):
        r, d, s = _rate_residual(x, b, y_prev, g0, theta, kinds, params, signals, scale)
        if abs(r) <= tol or hi - lo <= tol:
            return x, s
        if (r < 0) == (r_lo < 0):
            lo, r_lo = x, r
        else:
            hi = x
        x_new = x - r / d if d != 0.0 else 0.5 * (lo + hi)
        x = x_new if lo < x_new < hi else 0.5 * (lo + hi)
    return x, _rate_residual(x, b, y_prev, g0, theta, kinds, params, signals, scale)[2]


@numba.njit(cache=True)
def _free_run(lin, gf, theta, kinds, params, signals, y_scale, v_scale, h, limit, widths, implicit):
    """y[t] = lin[t] - Σ_j gf[j] F[t-j], F[t] = Σ_m θ_m φ_m(y[t-1], ẏ) + Σ_k θ_k z_k[t]/c_k (the hysteresis
    operators, :func:`_hysteresis_step`), ẏ = (y[t-1] - y[t-2])/h (explicit) or (y[t] - y[t-1])/h (implicit:
    y[t] solved for, :func:`_implicit_step`); NaN from where |y| > limit."""
    n, q = lin.shape[0], gf.shape[0]
    n_static = kinds.shape[0]
    y = np.zeros(n)
    force = np.zeros(n)
    z = np.zeros(widths.shape[0])
    tol = 1e-12 * y_scale
    for t in range(n):
        p = y[t - 1] if t >= 1 else 0.0
        v = (y[t - 1] - y[t - 2]) / h if t >= 2 else 0.0
        acc = 0.0
        for m in range(n_static):
            if signals[m] == 0:
                acc += theta[m] * _phi_one(kinds[m], params[m], p / y_scale)
            elif not implicit:
                acc += theta[m] * _phi_one(kinds[m], params[m], v / v_scale)
        for k in range(widths.shape[0]):
            if t >= 2:
                z[k] = _hysteresis_step(z[k], (y[t - 1] - y[t - 2]) / y_scale, widths[k])
            acc += theta[n_static + k] * z[k] / widths[k]
        out = lin[t]
        for j in range(1, min(q, t + 1)):
            out -= gf[j] * force[t - j]
        if implicit:
            b = out - gf[0] * acc
            guess = b - gf[0] * _rate_residual(p + v * h, 0.0, p, 0.0, theta, kinds, params, signals,
                                               h * v_scale)[2]
            out, rate_force = _implicit_step(b, p, guess, gf[0], theta, kinds, params, signals, h * v_scale, tol)
            acc += rate_force
        else:
            out -= gf[0] * acc
        force[t] = acc
        if not np.isfinite(out) or abs(out) > limit:
            for s in range(t, n):
                y[s] = np.nan
            return y
        y[t] = out
    return y


@numba.njit(cache=True)
def _hysteresis_step(z, dx, c):
    """One step of a Bouc-Wen operator with n = 1, A = 1, β = γ = 1/(2c): dz = dx (1 - (β sgn(dx z) + γ)|z|).
    It follows x with slope 1 after a reversal and saturates at ±c (held within ±c)."""
    b = 0.5 / c
    sign = 1.0 if dx * z > 0 else -1.0
    z = z + dx * (1.0 - (b * sign + b) * abs(z))
    return min(max(z, -c), c)


@numba.njit(cache=True)
def _hysteresis_column(x, c, out):
    """z[t]/c of the operator of width c driven by x[t-1] - x[t-2] (x normalized by its RMS)."""
    z = 0.0
    for t in range(x.shape[0]):
        if t >= 2:
            z = _hysteresis_step(z, x[t - 1] - x[t - 2], c)
        out[t] = z / c


@dataclass
class LureModel:
    """A fitted Lur'e model (see the module docstring).

    Attributes
    ----------
    g_u, g_f : ndarray (Q,)
        FIR from the drive and from the nonlinear force [output unit per input unit, per sample].
    theta : ndarray (2·len(BASIS) + len(widths),)
        Coefficients of the basis functions: of the output deviation, of its rate, then of the hysteresis
        operators.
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
    widths : tuple of float
        Widths of the hysteresis operators [RMS of the output deviation] (default :data:`HYSTERESIS_WIDTHS`;
        ``()``: none).
    rate : {"explicit", "implicit"}
        The rate the static functions see: one sample back, ``(y(t-1) - y(t-2))/h`` (default, for models made
        by hand), or over the current sample, ``(y(t) - y(t-1))/h``, each step of the free run solved for
        ``y(t)`` (what :func:`fit_lure` fits by default; see the module docstring).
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
    widths: tuple = HYSTERESIS_WIDTHS
    rate: str = "explicit"

    def __post_init__(self):
        if self.rate not in _RATES:
            raise DfidConfigError(f"LureModel: rate must be one of {_RATES}, got {self.rate!r}", field="rate")
        self._kinds = np.array([_KIND[k] for _ in range(2) for k, _ in BASIS], dtype=np.int64)
        self._params = np.array([c for _ in range(2) for _, c in BASIS], dtype=np.float64)
        self._signals = np.repeat(np.arange(2), len(BASIS)).astype(np.int64)
        self._widths = np.array(self.widths, dtype=np.float64).reshape(-1)
        n_theta = 2 * len(BASIS) + self._widths.size
        if np.size(self.theta) != n_theta:
            raise DfidConfigError(f"LureModel: theta has {np.size(self.theta)} coefficients, the basis {n_theta} "
                                  f"(2 x {len(BASIS)} static functions + {self._widths.size} hysteresis operators)",
                                  field="theta")

    def features(self, deviation: np.ndarray) -> np.ndarray:
        """The basis functions (K, 2·len(BASIS) + len(widths)) of a measured output deviation (K,), one sample
        back: the static functions of the deviation and its rate, then the hysteresis operators."""
        y = np.asarray(deviation, dtype=np.float64).reshape(-1)
        p = np.concatenate([[0.0], y[:-1]]) / self.y_scale
        v = (np.diff(y, prepend=0.0) if self.rate == "implicit" else
             np.concatenate([[0.0, 0.0], np.diff(y)[:-1]])) / (self.step_size * self.v_scale)
        cols = [_phi(int(k), float(c), p if s == 0 else v) for k, c, s in zip(self._kinds, self._params, self._signals)]
        for c in self._widths:
            out = np.empty(y.size)
            _hysteresis_column(y / self.y_scale, float(c), out)
            cols.append(out)
        return np.column_stack(cols)

    def simulate(self, drive, *, deviation: bool = False) -> np.ndarray:
        """Free-run response (K, 1) to ``drive`` (K,) or (K, 1) from rest; NaN from where it diverges
        (beyond 1e3 times the fit records' RMS)."""
        u = np.ascontiguousarray(np.asarray(drive, dtype=np.float64).reshape(-1))
        lin = signal.fftconvolve(u, self.g_u)[:u.size]
        y = _free_run(lin, np.ascontiguousarray(self.g_f), np.ascontiguousarray(self.theta), self._kinds,
                      self._params, self._signals, self.y_scale, self.v_scale, self.step_size, 1e3 * self.y_scale,
                      self._widths, self.rate == "implicit")
        return (y if deviation else y + self.operating_point)[:, None]


@numba.njit(cache=True)
def _free_run_mimo(lin, g, theta, kinds, params, chans, signals, scales, h, limit):
    """y[t] = lin[t] - Σ_j g[j] F[t-j], F[t] = θ φ(y[t-1], ẏ[t-1]) (M forces, P outputs); NaN from where a
    |y_p| > limit[p]."""
    n, n_out = lin.shape
    q, _, n_in = g.shape
    n_feat = kinds.shape[0]
    y = np.zeros((n, n_out))
    force = np.zeros((n, n_in))
    feat = np.zeros(n_feat)
    for t in range(n):
        for k in range(n_feat):
            c = chans[k]
            if signals[k] == 0:
                x = y[t - 1, c] if t >= 1 else 0.0
            else:
                x = (y[t - 1, c] - y[t - 2, c]) / h if t >= 2 else 0.0
            feat[k] = _phi_one(kinds[k], params[k], x / scales[k])
        for i in range(n_in):
            acc = 0.0
            for k in range(n_feat):
                acc += theta[i, k] * feat[k]
            force[t, i] = acc
        bad = False
        for p in range(n_out):
            out = lin[t, p]
            for j in range(min(q, t + 1)):
                for i in range(n_in):
                    out -= g[j, p, i] * force[t - j, i]
            if not np.isfinite(out) or abs(out) > limit[p]:
                bad = True
            y[t, p] = out
        if bad:
            y[t:, :] = np.nan
            return y
    return y


@dataclass
class MimoLureModel:
    """A fitted Lur'e model with several channels, one-path (see the module docstring).

    Attributes
    ----------
    g_u : ndarray (Q, P, M)
        FIR bank from the drives (and the forces, which enter where the drives do).
    theta : ndarray (M, 2·P·len(MIMO_BASIS))
        Coefficients of the basis functions per force; columns: per output, its deviation then its rate.
    y_scale, v_scale : ndarray (P,)
        RMS of each output deviation [output unit] and of its rate [output unit / s] in the fit records.
    step_size : float
        Sample time [s].
    operating_point : ndarray (P,)
        Outputs at rest under zero drive [output units].
    info : dict
        Fit figures: ``fit_db`` (free-run NEE of the fit records, all channels, mean over records),
        ``alternations``.
    """

    g_u: np.ndarray
    theta: np.ndarray
    y_scale: np.ndarray
    v_scale: np.ndarray
    step_size: float
    operating_point: np.ndarray
    info: dict = field(default_factory=dict)
    structure: str = "one-path"

    def __post_init__(self):
        self.y_scale = np.asarray(self.y_scale, dtype=np.float64).reshape(-1)
        self.v_scale = np.asarray(self.v_scale, dtype=np.float64).reshape(-1)
        self.operating_point = np.asarray(self.operating_point, dtype=np.float64).reshape(-1)
        n_out = self.y_scale.size
        rows = [(_KIND[k], c, ch, sig) for ch in range(n_out) for sig in range(2) for k, c in MIMO_BASIS]
        self._kinds = np.array([r[0] for r in rows], dtype=np.int64)
        self._params = np.array([r[1] for r in rows], dtype=np.float64)
        self._chans = np.array([r[2] for r in rows], dtype=np.int64)
        self._signals = np.array([r[3] for r in rows], dtype=np.int64)
        self._scales = np.array([self.y_scale[r[2]] if r[3] == 0 else self.v_scale[r[2]] for r in rows])

    @property
    def g_f(self) -> np.ndarray:
        """The FIR bank from the forces (one-path: ``g_u``)."""
        return self.g_u

    def features(self, deviation: np.ndarray) -> np.ndarray:
        """The basis functions (K, 2·P·len(MIMO_BASIS)) of measured output deviations (K, P), one sample back."""
        y = np.asarray(deviation, dtype=np.float64)
        cols = []
        for kind, c, ch, sig, scale in zip(self._kinds, self._params, self._chans, self._signals, self._scales):
            x = np.concatenate([[0.0], y[:-1, ch]]) if sig == 0 else \
                np.concatenate([[0.0, 0.0], np.diff(y[:, ch])[:-1]]) / self.step_size
            cols.append(_phi(int(kind), float(c), x / scale))
        return np.column_stack(cols)

    def simulate(self, drive, *, deviation: bool = False) -> np.ndarray:
        """Free-run response (K, P) to ``drive`` (K, M) from rest; NaN from where it diverges (beyond 1e3 times
        the fit records' RMS on a channel)."""
        u = np.asarray(drive, dtype=np.float64)
        lin = np.ascontiguousarray(fir_filter(self.g_u, u))
        y = _free_run_mimo(lin, np.ascontiguousarray(self.g_u), np.ascontiguousarray(self.theta), self._kinds,
                           self._params, self._chans, self._signals, self._scales, self.step_size, 1e3 * self.y_scale)
        return y if deviation else y + self.operating_point


def _feature_spectra(feats, n_taps):
    """FFT lengths and spectra of each record's features (K, n) for their convolutions with FIRs of ``n_taps``
    (taken once per fit: the features do not change between alternations)."""
    nffts = [sp_fft.next_fast_len(f.shape[0] + n_taps - 1, True) for f in feats]
    return nffts, [sp_fft.rfft(f, n, axis=0) for f, n in zip(feats, nffts)]


def _fit_mimo(records, n_taps, step_size, operating_point, g0, n_alt, ridge):
    recs = []
    for i, (u, y) in enumerate(records):
        u, y = np.atleast_2d(np.asarray(u, dtype=np.float64).T).T, np.atleast_2d(np.asarray(y, dtype=np.float64).T).T
        if u.shape[0] != y.shape[0]:
            raise DfidConfigError(f"record {i}: drive and response have {u.shape[0]} and {y.shape[0]} rows",
                                  field="records")
        recs.append((u, y - np.asarray(operating_point, dtype=np.float64).reshape(1, -1)))
    n_in, n_out = recs[0][0].shape[1], recs[0][1].shape[1]
    if any(u.shape[1] != n_in or y.shape[1] != n_out for u, y in recs):
        raise DfidConfigError("fit_lure: records with different numbers of channels", field="records")
    y_all = np.vstack([y for _, y in recs])
    y_scale = np.sqrt(np.mean(y_all ** 2, axis=0))
    v_scale = np.sqrt(np.mean(np.vstack([np.diff(y, axis=0) for _, y in recs]) ** 2, axis=0)) / step_size
    y_scale[y_scale == 0] = 1.0
    v_scale[v_scale == 0] = 1.0
    if g0 is not None:
        g_u = np.array(g0, dtype=np.float64)[:n_taps]
    else:
        g_u = None
    model = MimoLureModel(np.zeros((1, n_out, n_in)) if g_u is None else g_u, np.zeros((n_in, 1)), y_scale,
                          v_scale, step_size, operating_point)
    feats = [model.features(y) for _, y in recs]
    n_feat = feats[0].shape[1]

    def fir_fit(forces):
        # the records joined by n_taps silent rows (each starts from rest; the gap lets the last one's tail decay)
        gap_u, gap_y = np.zeros((n_taps, n_in)), np.zeros((n_taps, n_out))
        us, ys = [], []
        for (u, y), fz in zip(recs, forces):
            us += [u - fz, gap_u]
            ys += [y, gap_y]
        return _ls_fir_mimo(np.vstack(us), np.vstack(ys), n_taps, 1e-4)

    if g_u is None:
        g_u = fir_fit([np.zeros_like(u) for u, _ in recs])
    theta = np.zeros((n_in, n_feat))
    nffts, spectra = _feature_spectra(feats, n_taps)
    n_rows = n_out * sum(y.shape[0] for _, y in recs)
    for a in range(n_alt + 1):
        # θ given the FIRs: y - G u = -Σ_i G[:, :, i] * (F_i), F_i = φ θ_i; the normal equations are summed over
        # the records and outputs (one output's rows at a time: the whole regression would be K·P x M·n_feat)
        normal, rhs = np.zeros((n_in * n_feat, n_in * n_feat)), np.zeros(n_in * n_feat)
        for (u, y), spec, n_fft in zip(recs, spectra, nffts):
            k = y.shape[0]
            g_spec = sp_fft.rfft(g_u, n_fft, axis=0)                       # (n_fft/2+1, P, M)
            residual = y - fir_filter(g_u, u)
            rows = np.empty((k, n_in * n_feat))
            for p in range(n_out):
                for i in range(n_in):
                    rows[:, i * n_feat:(i + 1) * n_feat] = sp_fft.irfft(spec * g_spec[:, p, i, None], n_fft,
                                                                        axis=0)[:k]
                normal += rows.T @ rows
                rhs += rows.T @ residual[:, p]
        col = np.sqrt(np.diag(normal) / n_rows)
        col[col == 0] = 1.0
        normal /= np.outer(col, col)
        normal[np.diag_indices_from(normal)] += ridge * np.trace(normal) / normal.shape[0] + 1e-300
        theta = (-np.linalg.solve(normal, rhs / col) / col).reshape(n_in, n_feat)
        if a < n_alt:
            g_u = fir_fit([f @ theta.T for f in feats])
    model.g_u, model.theta = g_u, theta
    scores = []
    for u, y in recs:
        sim = model.simulate(u, deviation=True)
        scores.append(_nee_db(sim, y) if np.all(np.isfinite(sim)) else np.inf)
    model.info = {"fit_db": float(np.mean(scores)), "alternations": int(n_alt), "n_taps": int(n_taps)}
    return model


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
    ref = y - y.mean(axis=0)
    e = sim - y
    e = e - e.mean(axis=0)
    return float(10 * np.log10(np.sum(e ** 2) / max(np.sum(ref ** 2), 1e-300)))


def _fit_one(recs, n_taps, step_size, operating_point, g0, two_path, n_alt, ridge, widths, rate="explicit"):
    y_scale = float(np.sqrt(np.mean(np.concatenate([y for _, y in recs]) ** 2))) or 1.0
    v_scale = float(np.sqrt(np.mean(np.concatenate([np.diff(y) for _, y in recs]) ** 2))) / step_size or 1.0
    g_u = np.array(g0, dtype=np.float64).reshape(-1)[:n_taps] if g0 is not None else \
        ls_fir_records([(u, y) for u, y in recs], n_taps)[:, 0, 0]
    model = LureModel(g_u, g_u.copy(), np.zeros(2 * len(BASIS) + len(widths)), y_scale, v_scale, step_size,
                      float(operating_point), "two-path" if two_path else "one-path", widths=tuple(widths), rate=rate)
    feats = [model.features(y) for _, y in recs]

    def conv(x, g):
        return signal.fftconvolve(x, g)[:x.size]

    g_f = g_u.copy()
    theta = model.theta
    nffts, spectra = _feature_spectra(feats, n_taps)
    for _ in range(n_alt):
        # θ given the FIRs: y - G_u u = -(G_f φ) θ
        a = np.vstack([sp_fft.irfft(spec * sp_fft.rfft(g_f, n)[:, None], n, axis=0)[:f.shape[0]]
                       for f, spec, n in zip(feats, spectra, nffts)])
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


def _several_channels(records) -> bool:
    return any(np.ndim(x) == 2 and np.shape(x)[1] > 1 for rec in records for x in rec)


def fit_lure(records, n_taps: int, step_size: float, operating_point=0.0, *, g0=None,
             structure: str = "auto", n_alt: int | None = None, ridge: float = 1e-6, hysteresis="auto",
             rate: str = "implicit"):
    """Fit a Lur'e model to (drive, response) records.

    Parameters
    ----------
    records : list of (drive, response)
        Drive (K,) or (K, M) [input units] and absolute response (K,) or (K, P) [output units], each record
        starting from rest. Several columns give a :class:`MimoLureModel` (one-path).
    n_taps : int
        FIR length of ``G_u`` and ``G_f`` [samples] (the identified linear model's, as a rule).
    step_size : float
        Sample time [s].
    operating_point : float or array (P,)
        Output(s) at rest under zero drive [output units].
    g0 : array (Q,) or (Q, P, M), optional
        Starting FIR (the identified linear model's taps); default: a least-squares FIR of the records.
    structure : {"auto", "one-path", "two-path"}
        See the module docstring; ``"auto"`` keeps the structure whose free run fits the records better.
        Several channels: one-path (``"auto"`` is one-path; ``"two-path"`` is refused).
    n_alt : int, optional
        Alternations of the least-squares fit (default 12 for one channel: on the zoo, 4 left the
        asym-damper's free run divergent; 8 for several: see the module docstring).
    ridge : float
        Tikhonov regularization of θ, relative to the mean diagonal of its normal equations.
    hysteresis : {"auto", True, False}
        One channel: add the hysteresis operators (:data:`HYSTERESIS_WIDTHS`) to the basis, or not, or fit both
        and keep the one whose free run fits the records better (default; with ``structure="auto"`` four fits).
    rate : {"implicit", "explicit", "auto"}
        One channel: the rate of the static functions over the current sample, each free-run step solved for
        the output (default), or one sample back, or both fits and the better free run kept (see the module
        docstring). Several channels: one sample back.

    Returns
    -------
    LureModel or MimoLureModel
        ``info["fit_db"]``: free-run NEE of the records [dB] (``inf`` when the free run diverges on one).
    """
    if structure not in _STRUCTURES:
        raise DfidConfigError(f"fit_lure: structure must be one of {_STRUCTURES}, got {structure!r}", field="structure")
    records = list(records)
    mimo = _several_channels(records)
    n_alt = (8 if mimo else 12) if n_alt is None else n_alt
    if int(n_alt) < 1:
        raise DfidConfigError(f"fit_lure: n_alt must be >= 1, got {n_alt!r}", field="n_alt")
    if mimo:
        if structure == "two-path":
            raise DfidConfigError("fit_lure: a Lur'e model with several channels is one-path (the forces enter where "
                                  "the drives do); structure='two-path' is single-channel only", field="structure")
        if not records:
            raise DfidConfigError("fit_lure: no record", field="records")
        return _fit_mimo(records, int(n_taps), float(step_size), operating_point, g0, int(n_alt), ridge)
    recs = _records(records, operating_point)
    if not any(np.any(u) for u, _ in recs):
        raise DfidConfigError("fit_lure: no record with a non-zero drive", field="records")
    kinds = ("one-path", "two-path") if structure == "auto" else (structure,)
    if hysteresis not in (True, False, "auto"):
        raise DfidConfigError(f"fit_lure: hysteresis must be True, False or 'auto', got {hysteresis!r}",
                              field="hysteresis")
    if rate not in _RATES + ("auto",):
        raise DfidConfigError(f"fit_lure: rate must be one of {_RATES + ('auto',)}, got {rate!r}", field="rate")
    options = {"auto": ((), HYSTERESIS_WIDTHS), True: (HYSTERESIS_WIDTHS,), False: ((),)}[hysteresis]
    rates = _RATES if rate == "auto" else (rate,)
    fits = [_fit_one(recs, int(n_taps), float(step_size), operating_point, g0, k == "two-path", int(n_alt), ridge, w,
                     r) for r in rates for w in options for k in kinds]
    best = min(fits, key=lambda m: m.info["fit_db"])
    if len(fits) > 1:
        best.info["structures_db"] = {m.structure + (" + hysteresis" if m.widths else "")
                                      + (f" + {m.rate} rate" if len(rates) > 1 else ""): m.info["fit_db"]
                                      for m in fits}
    return best
