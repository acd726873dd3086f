"""Error metrics: normalized error energy (NEE) and friends.

NEE follows the paper (Balasubramanya & Southward 2024, eq. 10): ``NEE = eᵀe / dᵀd`` over the
whole record and every channel, usually quoted in dB (``10·log10``).
"""

from __future__ import annotations

import numba
import numpy as np

from .errors import DfidConfigError

__all__ = ["nee", "nee_db", "pseudo_damage", "rainflow_cycles", "damage_ratio", "rms_error_percent", "peak_error_percent", "trac",
           "third_octave_bands", "band_psd", "psd_bands_for", "psd_error_db",
           "worst_band_db", "shock_response_spectrum", "srs_error_db"]


def _as2d(x) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    return a[:, None] if a.ndim == 1 else a


def nee(error, reference) -> float:
    """Normalized error energy ``Σ e² / Σ d²`` (a ratio, not dB).

    Parameters
    ----------
    error : array_like, shape (K,) or (K, P)
        Error signal ``d − y`` (same units as ``reference``).
    reference : array_like, shape (K,) or (K, P)
        The signal the error is normalized by (target, or measured response).
    """
    e, d = _as2d(error), _as2d(reference)
    if e.shape != d.shape:
        raise DfidConfigError(f"error has shape {e.shape} but reference has shape {d.shape}", field="error")
    den = float(np.sum(d * d))
    if den == 0.0:
        raise DfidConfigError("the reference signal has zero energy: NEE is undefined", field="reference")
    return float(np.sum(e * e)) / den


def nee_db(error, reference) -> float:
    """:func:`nee` in dB, ``10·log10(Σ e² / Σ d²)``; ``-inf`` for a zero error."""
    ratio = nee(error, reference)
    return float(10.0 * np.log10(ratio)) if ratio > 0 else float("-inf")


def pseudo_damage(x, exponent: float = 5.0) -> float:
    """Relative pseudo-damage of a signal: ``Σ nᵢ · Sᵢ^m`` over its rainflow cycles (ranges Sᵢ,
    counts nᵢ = 1 or ½), Basquin exponent ``m``, counted by :func:`rainflow_cycles` (ASTM E1049-85,
    the ``rainflow`` package's algorithm); the unit is arbitrary, only ratios mean something."""
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1))
    if a.size < 3:
        return 0.0
    return float(_damage(a, float(exponent)))


def rainflow_cycles(x):
    """Rainflow cycles of a signal, in the order the ``rainflow`` package (3.x) yields them:
    ``(ranges, counts, start indices, end indices)``; counts are 1 (full) or 0.5 (half cycles).

    ASTM E1049-85 three-point counting on the reversals, half cycles for the residue — the
    ``rainflow`` package's ``extract_cycles``, compiled (numba): one pass, a stack of reversal indices.
    """
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1))
    buf = np.empty((max(a.size, 1), 4))
    n = _rainflow(a, buf, 1.0, True)[0]
    return buf[:n, 0], buf[:n, 1], buf[:n, 2].astype(np.int64), buf[:n, 3].astype(np.int64)


@numba.njit(cache=True)
def _reversals(a):
    """Indices of the reversal points (first and last points included), as rainflow.reversals."""
    n = a.shape[0]
    idx = np.empty(n, dtype=np.int64)
    if n < 2:
        for i in range(n):
            idx[i] = i
        return idx[:n]
    m = 0
    idx[m] = 0
    m += 1
    x = a[1]
    d_last = x - a[0]
    for i in range(2, n):
        x_next = a[i]
        if x_next == x:
            continue
        d_next = x_next - x
        if d_last * d_next < 0:
            idx[m] = i - 1                # the last sample of a plateau, as rainflow.reversals
            m += 1
        x = x_next
        d_last = d_next
    idx[m] = n - 1 if n > 2 else 1
    m += 1
    return idx[:m]


@numba.njit(cache=True)
def _rainflow(a, out, m, store):
    """The rainflow cycles of ``a``: with ``store``, rows (range, count, i1, i2) of ``out``; always
    Σ count · range^m. Returns (number of cycles, that sum)."""
    rev = _reversals(a)
    stack = np.empty(rev.shape[0], dtype=np.int64)
    lo, hi = 0, 0                       # stack[lo:hi] holds the points (a deque: popleft = lo += 1)
    nc = 0
    total = 0.0
    for r in range(rev.shape[0]):
        stack[hi] = rev[r]
        hi += 1
        while hi - lo >= 3:
            x1, x2, x3 = a[stack[hi - 3]], a[stack[hi - 2]], a[stack[hi - 1]]
            big_x = abs(x3 - x2)
            big_y = abs(x2 - x1)
            if big_x < big_y:
                break
            if hi - lo == 3:
                rng, count, i1, i2 = abs(a[stack[lo]] - a[stack[lo + 1]]), 0.5, stack[lo], stack[lo + 1]
                lo += 1
            else:
                rng, count, i1, i2 = big_y, 1.0, stack[hi - 3], stack[hi - 2]
                last = stack[hi - 1]
                hi -= 3
                stack[hi] = last
                hi += 1
            if store:
                out[nc, 0], out[nc, 1], out[nc, 2], out[nc, 3] = rng, count, i1, i2
            total += count * rng ** m
            nc += 1
    while hi - lo > 1:
        rng = abs(a[stack[lo]] - a[stack[lo + 1]])
        if store:
            out[nc, 0], out[nc, 1], out[nc, 2], out[nc, 3] = rng, 0.5, stack[lo], stack[lo + 1]
        total += 0.5 * rng ** m
        nc += 1
        lo += 1
    return nc, total


@numba.njit(cache=True)
def _damage(a, m):
    """Σ count · range^m over the rainflow cycles of ``a``, without storing them."""
    return _rainflow(a, np.empty((1, 4)), m, False)[1]


@numba.njit(cache=True, nogil=True)
def _damage_columns(x, m):
    out = np.zeros(x.shape[1])
    for j in range(x.shape[1]):
        if x.shape[0] >= 3:
            out[j] = _damage(np.ascontiguousarray(x[:, j]), m)
    return out


def pseudo_damage_columns(x, exponent: float = 5.0) -> np.ndarray:
    """:func:`pseudo_damage` of every column of ``x`` (K, P), one compiled loop over the columns (serial:
    numba's parallel loops run Python code at every call, where Ctrl-C has to wait; it releases the GIL,
    so other work can run beside it in threads)."""
    return _damage_columns(np.asarray(_as2d(x), dtype=np.float64), float(exponent))


def damage_ratio(response, target, exponent: float = 5.0, target_damage=None) -> np.ndarray:
    """Per-channel pseudo-damage of the response over that of the target (1.0 = equal)."""
    y = _as2d(response)
    d = _as2d(target)
    ref = (pseudo_damage_columns(d, exponent) if target_damage is None
           else np.asarray(target_damage, dtype=np.float64))
    num = pseudo_damage_columns(y, exponent)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ref > 0, num / ref, np.nan)


def rms_error_percent(error, target) -> np.ndarray:
    """Per-channel RMS error as a percentage of the target's dynamic RMS (mean removed)."""
    e = _as2d(error)
    d = _as2d(target)
    dyn = np.sqrt(np.mean((d - d.mean(axis=0)) ** 2, axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(dyn > 0, 100.0 * np.sqrt(np.mean(e * e, axis=0)) / dyn, np.nan)


def peak_error_percent(error, target) -> np.ndarray:
    """Per-channel peak error ``max|e|`` as a percentage of the target's dynamic peak ``max|d − mean d|``."""
    e = _as2d(error)
    d = _as2d(target)
    peak = np.max(np.abs(d - d.mean(axis=0)), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(peak > 0, 100.0 * np.max(np.abs(e), axis=0) / peak, np.nan)


def trac(target, response) -> np.ndarray:
    """Time response assurance criterion per channel, ``(dᵀy)² / (dᵀd · yᵀy)`` on the dynamic parts.

    1 when the response is the target's shape at any scale, 0 when orthogonal to it. The channel
    means are removed first (an offset such as a ride height would otherwise make every response
    look alike).
    """
    d = _as2d(target)
    y = _as2d(response)
    d = d - d.mean(axis=0)
    y = y - y.mean(axis=0)
    num = np.sum(d * y, axis=0) ** 2
    den = np.sum(d * d, axis=0) * np.sum(y * y, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / den, np.nan)


def third_octave_bands(f_lo: float, f_hi: float) -> np.ndarray:
    """Preferred third-octave bands (IEC 61260, base 10) whose centres lie in ``[f_lo, f_hi]``:
    rows (lower edge, centre, upper edge) [Hz]."""
    n = np.arange(np.floor(10 * np.log10(max(f_lo, 1e-3))), np.ceil(10 * np.log10(f_hi)) + 1)
    fc = 10.0 ** (n / 10.0)
    fc = fc[(fc >= f_lo * 0.999) & (fc <= f_hi * 1.001)]
    return np.column_stack([fc * 10 ** (-0.05), fc, fc * 10 ** 0.05])


def _spectrum(x, fs, mean=None):
    """(f, |X|²) of the mean-removed record: a periodogram of the whole record, no window, so band sums
    are the record's band energies exactly (Parseval); target and response are compared as given
    records, not as estimates of a random process."""
    from scipy import fft as sfft

    spec = sfft.rfft(x - (x.mean(axis=0) if mean is None else mean), axis=0, workers=-1)
    power = spec.real ** 2
    power += spec.imag ** 2
    return np.fft.rfftfreq(x.shape[0], 1.0 / fs), power


def band_psd(x, fs: float, bands) -> np.ndarray:
    """Energy of each column of ``x`` (mean removed) in each band [lower, upper): (B, P); NaN where a
    band holds no frequency bin of the record."""
    x = _as2d(x)
    out = np.empty((len(bands), x.shape[1]))
    mean = x.mean(axis=0)
    for c in range(0, x.shape[1], 2):              # two channels at a time: rig-sized records, bounded memory
        f, p = _spectrum(x[:, c:c + 2], fs, mean[c:c + 2])
        for b, (lo, _, hi) in enumerate(bands):
            i, j = np.searchsorted(f, lo, "left"), np.searchsorted(f, hi, "left")     # f is sorted: [lo, hi)
            out[b, c:c + 2] = np.sum(p[i:j], axis=0) if j > i else np.nan
    return out


def psd_error_db(response, target, fs: float, bands=None, energy: float = 0.99):
    """Per channel, the worst third-octave PSD error [dB] of the response against the target, and its band.

    Parameters
    ----------
    response, target : array_like (K,) or (K, P)
    fs : float
        Sample rate [Hz].
    bands : ndarray (B, 3), optional
        (lower, centre, upper) [Hz]; default: the third-octave bands over the band that holds
        ``energy`` of the target's dynamic energy (lowest to highest band with content).
    energy : float
        Share of the target's energy the default bands must cover.

    Returns
    -------
    (ndarray (P,), ndarray (P,))
        ``10·log10(P_y / P_d)`` of the band where ``|dB|`` is largest (signed: + means too much
        response), and that band's centre frequency [Hz].
    """
    d = _as2d(target)
    y = _as2d(response)
    if bands is None:
        bands = psd_bands_for(d, fs, energy)
    return worst_band_db(band_psd(y, fs, bands), band_psd(d, fs, bands), bands)


#: bands where the target holds less than this share of its strongest band's energy (-40 dB) are not
#: judged: their "error" would be a ratio of noise floors
BAND_FLOOR = 1e-4


def worst_band_db(response_bands, target_bands, bands):
    """From band energies (B, P): per channel the signed dB error of the band with the largest |dB|, and
    that band's centre [Hz] (bands without content, or below :data:`BAND_FLOOR` of the strongest, are
    skipped)."""
    floor = BAND_FLOOR * np.nanmax(target_bands, axis=0, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        db = 10.0 * np.log10(np.where(target_bands > floor, response_bands / target_bands, np.nan))
    worst = np.argmax(np.where(np.isnan(db), -1.0, np.abs(db)), axis=0)
    cols = np.arange(db.shape[1])
    return db[worst, cols], np.asarray(bands)[worst, 1]


def psd_bands_for(target, fs: float, energy: float = 0.99) -> np.ndarray:
    """Third-octave bands over the frequency range holding ``energy`` of the target's dynamic energy."""
    d = _as2d(target)
    f, p = _spectrum(d, fs)
    c = np.cumsum(np.sum(p, axis=1))
    if c[-1] <= 0:
        raise DfidConfigError("the target has no dynamic content: no PSD band to judge", field="target")
    lo = f[max(int(np.searchsorted(c, (1 - energy) / 2 * c[-1])), 1)]
    hi = f[min(int(np.searchsorted(c, (1 + energy) / 2 * c[-1])), f.size - 1)]
    half = 10 ** 0.05                                        # every band that overlaps [lo, hi]
    return third_octave_bands(max(lo, f[1]) / half, max(hi, 2 * f[1]) * half)


def shock_response_spectrum(x, fs: float, frequencies_hz, damping: float = 0.05) -> np.ndarray:
    """Maximax shock response spectrum of each column of ``x``: the peak absolute response of a
    single-degree-of-freedom oscillator (natural frequency f, damping ratio ``damping``) with ``x`` as
    its base input, per frequency: (F, P), in ``x``'s units.

    Smallwood's ramp-invariant recursive filter (Smallwood 1981, ISO 18431-4) for the absolute
    response; the signal's mean is removed first (an offset is no shock).
    """
    from scipy.signal import lfilter

    a = _as2d(x)
    a = a - a.mean(axis=0)
    out = np.empty((len(frequencies_hz), a.shape[1]))
    dt = 1.0 / float(fs)
    for i, f in enumerate(frequencies_hz):
        wn = 2 * np.pi * float(f)
        wd = wn * np.sqrt(1 - damping ** 2)
        e = np.exp(-damping * wn * dt)
        k = wd * dt
        c, sp = e * np.cos(k), e * np.sin(k) / k
        b = [1 - sp, 2 * (sp - c), e * e - sp]
        out[i] = np.max(np.abs(lfilter(b, [1.0, -2 * c, e * e], a, axis=0)), axis=0)
    return out


def srs_error_db(response, target, fs: float, bands=None, damping: float = 0.05):
    """Per channel, the worst SRS error [dB] (``20·log10(SRS_y / SRS_d)`` at the third-octave centres
    of ``bands``, default those of :func:`psd_bands_for`), signed, and its frequency [Hz]."""
    d = _as2d(target)
    bands = psd_bands_for(d, fs) if bands is None else np.asarray(bands)
    sd = shock_response_spectrum(d, fs, bands[:, 1], damping)
    sy = shock_response_spectrum(response, fs, bands[:, 1], damping)
    db, hz = worst_band_db(sy ** 2, sd ** 2, bands)       # squared: worst_band_db works on energies
    return db, hz
