"""Target alignment: a constant sample lag between a target and the rig's response, and the shift that removes it.

This project's sample convention (:mod:`dfid_fmi.rig.base`) reads response row ``k`` at ``t_k`` after drive
row ``k`` is set, before the step. ``fmpy.simulate_fmu`` records the outputs after each ``doStep``, while
the input set at the step's start still holds: its row ``k + 1`` is an output with direct feedthrough of
drive row ``k``. A target made that way is one sample late on its feedthrough channels (its strictly
proper channels, a displacement, agree). A law that can delay the drive absorbs that on a single
channel, but not when the late channel shares its input with channels that are on time, and the drive
it finds is then one sample off the one that made the target.

Conventions defined here (``docs/fmu-conventions.md``):

* **lag** ``L`` of a channel: the *response leads the target by L samples*, ``target[k] ≈ response[k − L]``.
  An fmpy-made target has ``L = +1`` on its feedthrough channels.
* **target shift** ``N``: the target used by the run is ``shifted[k] = target[k − N]``; ``N = −1`` moves
  every sample one row earlier, the rows left at the end repeat the last sample (at the start, for
  ``N > 0``, the first). A lag ``L`` is removed by ``N = −L``.

:func:`estimate_lag` detects a lag from a played response; :func:`shift_target` applies a shift;
:func:`parse_shift` validates one (an integer for every channel, or ``{channel: integer}``).
"""

from __future__ import annotations

import numpy as np

from .errors import DfidConfigError

__all__ = ["MAX_LAG", "MARGIN_DB", "MATCH_DB", "parse_shift", "shift_target", "estimate_lag", "lag_message",
           "shift_text"]

#: largest lag [samples] :func:`estimate_lag` looks for, either way
MAX_LAG = 2
#: a lag is reported only when the NEE at it is this much [dB] below the NEE at lag 0
MARGIN_DB = 6.0
#: ... and the response matches the target there at least this well [dB NEE] (else the response is
#: too far from the target for the comparison to say anything about timing)
MATCH_DB = -10.0


def parse_shift(value, outputs, n_rows: int | None = None, *, field: str = "target_shift") -> np.ndarray:
    """The per-channel shifts (P,) of ``value``: an integer for every channel, or ``{channel: integer}``
    (channels not named are not shifted).

    Raises
    ------
    DfidConfigError
        ``value`` is not an integer (or such a table), names a channel the run does not have, or
        ``|N| >= n_rows / 4`` (a shift that large is no timing convention but a different target);
        the message starts with ``field``.
    """
    outputs = list(outputs)
    items = value.items() if isinstance(value, dict) else [(None, value)]
    shifts = np.zeros(len(outputs), dtype=np.int64)
    for name, n in items:
        where = field if name is None else f"{field} {name}"
        if isinstance(n, bool) or not isinstance(n, (int, np.integer, float, np.floating)) \
                or not np.isfinite(n) or int(n) != n:
            raise DfidConfigError(f"{where}: must be an integer number of samples, got {n!r}", field=field)
        n = int(n)
        if n_rows is not None and 4 * abs(n) >= n_rows:
            raise DfidConfigError(f"{where}: {n} samples is not below a quarter of the target's {n_rows} rows; "
                                  f"a target shift corrects a timing convention of a sample or two", field=field)
        if name is None:
            shifts[:] = n
        elif name not in outputs:
            raise DfidConfigError(f"{where}: {name!r} is not one of the outputs {outputs}", field=field)
        else:
            shifts[outputs.index(name)] = n
    return shifts


def shift_target(target, shifts) -> np.ndarray:
    """``shifted[k, p] = target[k − N_p, p]``, the vacated rows holding the edge sample (see the module)."""
    target = np.asarray(target, dtype=np.float64)
    out = target.copy()
    k = target.shape[0]
    for p, n in enumerate(np.broadcast_to(np.asarray(shifts, dtype=np.int64), (target.shape[1],))):
        if n < 0:
            out[:k + n, p] = target[-n:, p]
            out[k + n:, p] = target[-1, p]
        elif n > 0:
            out[n:, p] = target[:k - n, p]
            out[:n, p] = target[0, p]
    return out


def _nee_at(t, r, lag: int) -> float:
    """NEE [dB] of ``t[k]`` against ``g · r[k − lag]`` on the rows both cover, each with its mean there removed
    and ``g`` the least-squares gain: ``1 − ρ²`` of the cross-correlation coefficient ρ at that lag, so a
    response at another level (a ramp's first level, a first test off the target's amplitude) is timed
    as well as one at the target's."""
    k = t.shape[0]
    a, b = (t[lag:], r[:k - lag]) if lag >= 0 else (t[:k + lag], r[-lag:])
    a = a - a.mean()
    b = b - b.mean()
    aa, bb = float(a @ a), float(b @ b)
    if aa <= 0 or bb <= 0:
        return float("nan")
    return float(10 * np.log10(max(1.0 - float(a @ b) ** 2 / (aa * bb), 1e-30)))


def estimate_lag(target, response, outputs, *, max_lag: int = MAX_LAG) -> dict:
    """The constant lag between ``target`` and ``response`` (both (K, P)), per channel and over all channels.

    For each integer lag in ``−max_lag .. max_lag`` the NEE of the target against the response moved by
    that lag and scaled by its least-squares gain (dynamic parts, on the rows both cover); a channel's lag is the best one when its NEE is
    :data:`MARGIN_DB` below the NEE at lag 0 and better than :data:`MATCH_DB`, else 0. Comparing NEEs
    rather than raw correlation peaks asks for what matters: that moving the response explains most of
    the remaining error, not only that a peak is a little higher.

    Returns
    -------
    dict
        ``{"channels": {name: {"lag": L, "nee_db": {lag: dB}}}, "overall": L or None, "message": str or None}``;
        ``overall`` is the common lag when every channel has the same one (0: none), None when they
        differ; ``message`` is the one-line advice when any channel lags (:func:`lag_message`).
    """
    t = np.asarray(target, dtype=np.float64)
    r = np.asarray(response, dtype=np.float64)
    lags = range(-max_lag, max_lag + 1)
    channels = {}
    for p, name in enumerate(outputs):
        nees = {lag: _nee_at(t[:, p], r[:, p], lag) for lag in lags}
        best = min(lags, key=lambda lag: nees[lag] if np.isfinite(nees[lag]) else np.inf)
        clear = best != 0 and nees[best] <= nees[0] - MARGIN_DB and nees[best] <= MATCH_DB
        channels[name] = {"lag": int(best) if clear else 0, "nee_db": {int(k): round(v, 2) for k, v in nees.items()}}
    found = {c["lag"] for c in channels.values()}
    result = {"channels": channels, "overall": found.pop() if len(found) == 1 else None}
    result["message"] = lag_message(result)
    return result


def shift_text(shifts, outputs) -> str:
    """The ``--target-shift`` arguments for per-channel shifts: ``-1`` when all agree, else ``a=-1``."""
    shifts = [int(s) for s in shifts]
    if len(set(shifts)) == 1:
        return f"--target-shift {shifts[0]}"
    return " ".join(f"--target-shift {name}={s}" for name, s in zip(outputs, shifts) if s)


def lag_message(result: dict) -> str | None:
    """One line naming the lag, the likely cause and the ``--target-shift`` that removes it (None: no lag)."""
    channels = result["channels"]
    lagging = {name: c["lag"] for name, c in channels.items() if c["lag"]}
    if not lagging:
        return None

    def samples(n):
        return f"{abs(n)} sample{'s' if abs(n) != 1 else ''}"

    if result["overall"] is not None:
        lag = result["overall"]
        where = f"{'leads' if lag > 0 else 'lags'} the target by {samples(lag)} on all channels"
    else:
        where = "; ".join(f"{'leads' if n > 0 else 'lags'} the target by {samples(n)} on {name}"
                          for name, n in lagging.items())
        rest = [name for name in channels if name not in lagging]
        where += f" (on time on {', '.join(rest)})" if rest else ""
    fmpy = (" a target made with fmpy.simulate_fmu is one sample late on its feedthrough channels in this "
            "project's convention;" if set(lagging.values()) == {1} else "")
    fix = shift_text([-channels[name]["lag"] for name in channels], list(channels))
    return f"the response {where}:{fmpy} rerun with {fix}"
