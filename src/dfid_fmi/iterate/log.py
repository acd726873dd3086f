"""The iteration log: one row per physical test, structured events, written atomically."""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np

__all__ = ["IterationLog", "INITIAL", "ROLLBACK", "STEP_HALVED", "STALLED", "UNREACHABLE", "STOP_EVENTS", "RESPONSE_LIMIT", "PREDICTED_LIMIT",
           "write_log"]

#: events (each row carries a list of them)
INITIAL = "initial"
ROLLBACK = "rollback"
STEP_HALVED = "step halved"
STALLED = "stalled"
UNREACHABLE = "unreachable within the drive limits"
RESPONSE_LIMIT = "response limit"
PREDICTED_LIMIT = "predicted response limit"
#: events that end a run before the threshold or max_iter
STOP_EVENTS = (STALLED, UNREACHABLE, RESPONSE_LIMIT, PREDICTED_LIMIT)


def write_log(frame, path) -> Path:
    """Write a log DataFrame to CSV atomically (a crash never leaves half a file)."""
    from ..files import atomic_write

    return atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))


def _db(num, den) -> float:
    if den <= 0:
        return float("nan")
    return 10.0 * np.log10(num / den) if num > 0 else float("-inf")



@numba.njit(cache=True, nogil=True)
def _output_stats(response, error, target_mean):
    """Per column of (K, P) records, in one pass each (no temporaries): max |e|, and the TRAC sums of the
    dynamic parts Σ d̃ỹ, Σ d̃², Σ ỹ² (d = response + error, means removed; the sums are taken about the
    target's mean, so a large offset cancels before squaring)."""
    k, p_n = response.shape
    out = np.zeros((p_n, 4))
    for j in range(p_n):
        sy, sd, emax = 0.0, 0.0, 0.0
        for i in range(k):
            y = response[i, j] - target_mean[j]
            sy += y
            sd += y + error[i, j]
            ae = abs(error[i, j])
            if ae > emax:
                emax = ae
        my, md = sy / k, sd / k
        sdy, sdd, syy = 0.0, 0.0, 0.0
        for i in range(k):
            y = response[i, j] - target_mean[j] - my
            d = response[i, j] + error[i, j] - target_mean[j] - md
            sdy += d * y
            sdd += d * d
            syy += y * y
        out[j, 0], out[j, 1], out[j, 2], out[j, 3] = emax, sdy, sdd, syy
    return out


@numba.njit(cache=True)
def _rms_peak(x):
    """(RMS, max |x|) of every column of (K, M), one pass each."""
    k, m_n = x.shape
    out = np.zeros((m_n, 2))
    for j in range(m_n):
        s, peak = 0.0, 0.0
        for i in range(k):
            s += x[i, j] * x[i, j]
            if abs(x[i, j]) > peak:
                peak = abs(x[i, j])
        out[j, 0], out[j, 1] = np.sqrt(s / max(k, 1)), peak
    return out


class IterationLog:
    """Rows of per-test metrics, computed from the error and the target's per-channel energies.

    Parameters
    ----------
    target : ndarray (K, P)
        Only its per-channel energies (and pseudo-damage) are kept, not a copy.
    inputs, outputs : sequence of str
        Channel names (column suffixes ``[name]``).
    weights : ndarray (P,)
        Output weights of the total NEE ``Σ w_p Σe_p² / Σ w_p Σd_p²``.
    damage_exponent : float or None
        Basquin exponent of ``damage_ratio[out]`` (None: not computed).
    srs_damping : float, optional
        With it (and ``step_size``), also the worst shock-response-spectrum error
        ``srs_error_db[out]`` (maximax, this damping ratio, at the PSD bands' centres) and its
        frequency ``srs_worst_hz[out]``: for shock-like targets.
    step_size : float, optional
        Time step [s]: with it, the third-octave PSD error ``psd_error_db[out]`` (worst band over
        the band holding 99 % of the target's energy, signed) and that band's centre
        ``psd_worst_hz[out]`` are logged too.
    path : path, optional
        CSV rewritten (atomically) by :meth:`write`.
    """

    def __init__(self, target, inputs, outputs, *, weights, damage_exponent=5.0, path=None, step_size=None,
                 srs_damping=None):
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)
        self.srs_damping = None if srs_damping is None else float(srs_damping)
        self.weights = weights
        self.damage_exponent = None if damage_exponent is None else float(damage_exponent)
        self.step_size = step_size
        self.level_db = None
        self.retarget(target)
        self.path = None if path is None else Path(path)
        self.rows: list[dict] = []
        self.events: list[list[str]] = []

    def retarget(self, target, level_db: float | None = None) -> None:
        """Judge the following rows against ``target`` (a level of a ramp-up, logged as ``level_db``)."""
        from ..metrics import band_psd, psd_bands_for

        self.level_db = level_db
        self.d2 = np.sum(target * target, axis=0)
        dyn2 = np.sum((target - target.mean(axis=0)) ** 2, axis=0)   # without keeping a (K, P) copy
        self.dyn2 = dyn2 if np.any(dyn2 > 0) else self.d2
        if self.damage_exponent is not None:
            from ..metrics import pseudo_damage_columns

            self.target_damage = pseudo_damage_columns(target, self.damage_exponent)
        mean = target.mean(axis=0)
        self.target_peak = np.max(np.abs(target - mean), axis=0)
        self.target_mean = mean
        self.fs = None if self.step_size is None or not np.any(dyn2 > 0) else 1.0 / float(self.step_size)
        if self.fs is not None:
            self.bands = psd_bands_for(target, self.fs)
            self.target_bands = band_psd(target, self.fs, self.bands)
            if self.srs_damping is not None:
                from ..metrics import shock_response_spectrum

                self.target_srs = shock_response_spectrum(target, self.fs, self.bands[:, 1], self.srs_damping)

    def nee_db(self, e2) -> float:
        """The weighted total NEE [dB] (paper's, on the target as given) from per-channel error energies."""
        return _db(float(np.sum(self.weights * e2)), float(np.sum(self.weights * self.d2)))

    def add(self, iteration: int, drive, response, error, e2, *, step: float, wall_s: float, events=(),
            clip_info=None) -> dict:
        """Append the row of one test; ``e2`` = Σe² per channel, ``clip_info`` = (fraction, rms) per input."""
        row = {"iteration": iteration, "nee_db": self.nee_db(e2),
               "nee_dyn_db": _db(float(np.sum(self.weights * e2)), float(np.sum(self.weights * self.dyn2)))}
        if self.level_db is not None:
            row["level_db"] = self.level_db
        row.update(self._output_columns(response, error, e2))
        row.update(self._input_columns(drive, clip_info))
        row["step"] = step
        row["wall_s"] = wall_s
        self.rows.append(row)
        self.events.append(list(events))
        return row

    def _output_columns(self, response, error, e2) -> dict:
        from ._threads import run_all
        from ..metrics import band_psd, pseudo_damage_columns

        cols = {}
        multi = len(self.outputs) > 1
        # the three passes over the record at once, in threads (compiled loops and FFTs without the GIL)
        psd, damage, stats = run_all([
            lambda: band_psd(response, self.fs, self.bands) if self.fs is not None else None,
            lambda: (pseudo_damage_columns(response, self.damage_exponent) if self.damage_exponent is not None
                     else None),
            lambda: _output_stats(np.asarray(response, dtype=np.float64), np.asarray(error, dtype=np.float64),
                                  np.asarray(self.target_mean, dtype=np.float64))])
        for j, name in enumerate(self.outputs):
            if multi:
                cols[f"nee_db[{name}]"] = _db(float(e2[j]), float(self.d2[j]))
                cols[f"nee_dyn_db[{name}]"] = _db(float(e2[j]), float(self.dyn2[j]))
            cols[f"max_abs_error[{name}]"] = float(stats[j, 0])
            cols[f"rms_error[{name}]"] = float(np.sqrt(e2[j] / response.shape[0]))
            cols[f"rms_error_pct[{name}]"] = (100.0 * float(np.sqrt(e2[j] / self.dyn2[j])) if self.dyn2[j] > 0
                                              else float("nan"))
            cols[f"peak_error_pct[{name}]"] = (100.0 * cols[f"max_abs_error[{name}]"] / self.target_peak[j]
                                               if self.target_peak[j] > 0 else float("nan"))
            den = float(stats[j, 2] * stats[j, 3])
            cols[f"trac[{name}]"] = float(stats[j, 1] ** 2 / den) if den > 0 else float("nan")
            if damage is not None:
                ref = self.target_damage[j]
                cols[f"damage_ratio[{name}]"] = float(damage[j] / ref) if ref > 0 else float("nan")
        if self.fs is not None:
            from ..metrics import worst_band_db

            db, hz = worst_band_db(psd, self.target_bands, self.bands)
            for j, name in enumerate(self.outputs):
                cols[f"psd_error_db[{name}]"] = float(db[j])
                cols[f"psd_worst_hz[{name}]"] = float(hz[j])
            if self.srs_damping is not None:
                from ..metrics import shock_response_spectrum

                srs = shock_response_spectrum(response, self.fs, self.bands[:, 1], self.srs_damping)
                db, hz = worst_band_db(srs ** 2, self.target_srs ** 2, self.bands)
                for j, name in enumerate(self.outputs):
                    cols[f"srs_error_db[{name}]"] = float(db[j])
                    cols[f"srs_worst_hz[{name}]"] = float(hz[j])
        return cols

    def _input_columns(self, drive, clip_info) -> dict:
        cols = {}
        rms_peak = _rms_peak(np.asarray(drive, dtype=np.float64))
        for j, name in enumerate(self.inputs):
            cols[f"drive_rms[{name}]"] = float(rms_peak[j, 0])
            cols[f"drive_peak[{name}]"] = float(rms_peak[j, 1])
            if clip_info is not None:
                cols[f"clipped[{name}]"] = float(clip_info[0][j])     # fraction of samples the limits changed
                cols[f"clip_rms[{name}]"] = float(clip_info[1][j])    # RMS of the change (input units)
        return cols

    def add_event(self, name: str) -> None:
        """Add an event to the last row."""
        self.events[-1].append(name)

    @property
    def last(self) -> dict:
        return self.rows[-1]

    def nee_history(self) -> list[float]:
        """The paper's NEE [dB] of every test so far."""
        return [r["nee_db"] for r in self.rows]

    def frame(self):
        """The log as a DataFrame; the ``event`` column joins each row's events with ``;``."""
        import pandas as pd

        df = pd.DataFrame(self.rows)
        df["event"] = [";".join(e) for e in self.events]
        return df

    def write(self) -> None:
        """Rewrite the CSV (when a path was given), so the log survives a crash."""
        if self.path is not None:
            write_log(self.frame(), self.path)
