"""report.md and results.md of `dfid paper`.

Every number in the prose is computed here from the results table, the runs or the models
(:class:`~.paper.PaperRuns`); the paper's own iteration counts are cited from
:data:`~.paper_settings.PAPER_FIGURES`.
"""

from __future__ import annotations

import numpy as np

from .paper_settings import ITERATIONS_COLUMN, PAPER_FIGURES, PAPER_MU, Y_B

__all__ = ["results_markdown", "write_report", "threshold_db", "mean_removed_offset_db", "energy_below_hz",
           "gain_below_peak_db", "pulse_memory_s", "step_probe_outcome"]

#: the broadband target's spectrum is described by where these fractions of its dynamic energy lie
ENERGY_FRACTIONS = (0.90, 0.99)
#: the "memory" of a pulse response: the time holding this fraction of its energy
MEMORY_ENERGY_FRACTION = 0.999

_RESULT_COLUMNS = {"case": "case", "plant": "plant", "target": "target", "method": "method",
                   ITERATIONS_COLUMN: "iterations to {threshold}", "paper_iterations": "paper",
                   "final_nee_db": "final NEE [dB]", "final_nee_dyn_db": "final NEE, mean removed [dB]",
                   "max_abs_error_mm": "max abs error [mm]", "rollbacks": "rollbacks",
                   "nee_outside_before_db": "NEE outside intervals before [dB]", "nee_outside_after_db": "after [dB]"}


def _minus(text) -> str:
    """Typographic minus signs for prose."""
    return str(text).replace("-", "−")


def _db(x, fmt=".1f") -> str:
    return _minus(f"{x:{fmt}} dB")


def _cell(v) -> str:
    """A results-table value as written in results.csv (blank for missing)."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return ""
    return str(v)


# --------------------------------------------------------------------------- computed figures

def threshold_db(runs: dict) -> float:
    """The NEE threshold every run used."""
    values = {res.threshold_db for res in runs.values()}
    if len(values) != 1:
        raise ValueError(f"the runs used different thresholds: {sorted(values)}")
    return values.pop()


def mean_removed_offset_db(table) -> tuple[float, float]:
    """Range over the table of how much stricter the mean-removed NEE is: final_nee_dyn_db − final_nee_db."""
    d = table["final_nee_dyn_db"] - table["final_nee_db"]
    return float(d.min()), float(d.max())


def energy_below_hz(target, step_size: float, fraction: float) -> float:
    """The frequency below which ``fraction`` of the target's dynamic energy (mean removed) lies."""
    d = np.asarray(target, dtype=np.float64)
    d = (d[:, None] if d.ndim == 1 else d) - np.mean(d, axis=0)
    spec = np.sum(np.abs(np.fft.rfft(d, axis=0)) ** 2, axis=1)
    spec[1:-1] *= 2.0
    f = np.fft.rfftfreq(d.shape[0], step_size)
    return float(f[np.searchsorted(np.cumsum(spec) / spec.sum(), fraction)])


def gain_below_peak_db(model, freqs_hz) -> tuple[np.ndarray, float]:
    """|Ĝ(f)| relative to its peak [dB] at ``freqs_hz`` (SISO model) and the peak frequency [Hz]."""
    f, h = model.frequency_response()
    mag = np.abs(h[:, 0, 0])
    rel = 20 * np.log10(np.interp(freqs_hz, f, mag) / mag.max())
    return np.atleast_1d(rel), float(f[np.argmax(mag)])


def gain_span_db(model, band_hz) -> float:
    """max/min of |Ĝ| over a band [dB] (SISO model)."""
    f, h = model.frequency_response()
    mag = np.abs(h[(f >= band_hz[0]) & (f <= band_hz[1]), 0, 0])
    return float(20 * np.log10(mag.max() / mag.min()))


def pulse_memory_s(model, fraction: float = MEMORY_ENERGY_FRACTION) -> float:
    """Length [s] of the first part of the model's pulse response that holds ``fraction`` of its energy."""
    g2 = np.sum(model.taps ** 2, axis=(1, 2))
    return float((np.searchsorted(np.cumsum(g2) / g2.sum(), fraction) + 1) * model.step_size)


def step_probe_outcome(nee) -> str:
    """'converges' / 'diverges' / 'stalls' for an offline NEE history of :func:`probe_step_bound`."""
    if nee[-1] > nee[0]:
        return "diverges"
    return "converges" if nee[-1] <= min(nee) else "stalls"


def _slow_band(pr) -> dict:
    """Why PT-Fx-LMS is slow on the broadband target: its upper energy band, |Ĝ| there, and the
    error reduction N gradient steps give there."""
    model = pr.plants["nonlinear"].model
    pt = pr.runs[("1", "nonlinear", "broadband", "pt-fxlms")]
    fr = [energy_below_hz(pr.targets["broadband"], pt.step_size, q) for q in ENERGY_FRACTIONS]
    rel, f_peak = gain_below_peak_db(model, fr)
    n = len(pt.log) - 1
    reduction = 20 * n * np.log10(np.abs(1 - pt.law["step"] * 10 ** (rel / 10)))
    return {"f": fr, "rel_db": rel, "f_peak": f_peak, "n": n, "reduction_db": reduction, "step": pt.law["step"],
            "f_paper_like": energy_below_hz(pr.targets["paper-like"], pt.step_size, ENERGY_FRACTIONS[-1])}


# --------------------------------------------------------------------------- results.md

def results_markdown(table, threshold: float = -40.0) -> str:
    """The results table as Markdown (values as in results.csv)."""
    from ..report import markdown_table

    cols = [c for c in _RESULT_COLUMNS if c in table]
    heads = [_RESULT_COLUMNS[c].format(threshold=_db(threshold, "g")) for c in cols]
    return markdown_table(table[cols], headers=heads, formatter=_cell)


# --------------------------------------------------------------------------- report.md

def write_report(out, pr, results_md: str, figs: dict, wall: float) -> None:
    """Write report.md: settings, targets, models, results, figures, and where the numbers differ."""
    thr = threshold_db(pr.runs)
    lines = _header(pr, thr, wall) + _targets_section(pr) + _model_section(out, pr) + _results_section(pr, thr)
    lines += ["", results_md, ""] + _figures_section(figs)
    lines += ["## Where and why our numbers differ from the paper's", ""] + _differences(pr, thr) + [""]
    (out / "report.md").write_text("\n".join(lines))


def _lookup(table):
    def cell(case, plant, preset, method, col=ITERATIONS_COLUMN):
        sel = table[(table.case == case) & (table.plant == plant) & (table.target == preset)
                    & (table.method == method)]
        return sel.iloc[0][col] if len(sel) else "n/a"
    return cell


def _header(pr, thr, wall) -> list:
    st = pr.settings
    res = pr.runs[("1", "nonlinear", "paper-like", "pt-fxlms")]
    lo, hi = mean_removed_offset_db(pr.table)
    lines = ["# dfid paper: PT-Fx-LMS case studies re-measured on the bundled FMU", ""]
    if pr.quick:
        lines += ["**Quick run** (`--quick`): reduced settings, a smoke test — not the study's numbers.", ""]
    return lines + [
        f"Wall time {wall:.0f} s. Plant: `fmus/Suspension.fmu` (paper Table 1; `linear=true` for the k_J plant), "
        f"{1e-3 / res.step_size:g} kHz. Targets: {st.duration_s:g} s synthetic presets (the paper's race-car record "
        f"is not available). Threshold {_db(thr, 'g')} NEE = eᵀe/dᵀd on the absolute displacement target, as in the "
        "paper; the column 'mean removed' divides by the target's dynamic energy instead and is "
        f"{lo:.0f}–{hi:.0f} dB stricter here (the range of final_nee_dyn_db − final_nee_db over the results).", ""]


def _targets_section(pr) -> list:
    import pandas as pd

    from ..report import markdown_table
    from ..targets import band_energy_shares

    h = pr.settings.step_size
    shares = pd.DataFrame({name: band_energy_shares(t, h) for name, t in pr.targets.items()})
    shares.index.name = "band"
    return ["## Targets", "", "Energy share of the target's dynamic part per band:", "",
            markdown_table(shares, index=True,
                           formatter=lambda v: f"{100 * v:.1f} %" if isinstance(v, float) else str(v)), ""]


def _model_section(out, pr) -> list:
    info = next(iter(pr.plants.values())).model.info
    band = f"{info['band_hz'][0]:g}–{info['band_hz'][1]:g} Hz"
    return ["## Model (Figure 5)", "", "![figure 5](figure5_model_quality.png)", "",
            (out / "figure5_model_quality.md").read_text(), "",
            f"The DFID runs use the LMS model of each plant ({info['n_taps']} taps, {info['duration_s']:g} s of "
            f"{band} noise at {info['rms']:g} N rms): fresh-data NEE "
            + ", ".join(f"{p} {_db(x.model.quality['fresh'])}" for p, x in pr.plants.items()) + "; NARX model NEE "
            + ", ".join(f"{p} {_db(x.narx.info['nee_db'])}" for p, x in pr.plants.items())
            + " on the identification record.", ""]


def _results_section(pr, thr) -> list:
    return ["## Results", "",
            "Cases 2 and 3 start from the converged case-1 drive of the nonlinear plant: "
            + ", ".join(f"{t}: {m}" for t, m in pr.base_methods.items())
            + f" (PT-Fx-LMS's where it reached {_db(thr, 'g')}, else the best method's). The paper column gives "
            "the paper's count beside the paper-like target only (the paper's conventional method was the "
            "delayed inverse FIR)."]


def _figures_section(figs) -> list:
    lines = []
    for preset, names in figs.items():
        lines += [f"### Figures, {preset} target", ""]
        for no in ("6", "7", "8", "9", "10"):
            lines += [f"Figure {no}: ![figure {no}]({names[no]})", ""]
    return lines


def _differences(pr, thr) -> list:
    return [_case1_item(pr), _linear_item(pr), _broadband_item(pr), _step_item(pr),
            "* **Target**: synthetic (ISO 8608 road through a quarter car plus braking/cornering/aero body motion, "
            "low-passed); the paper's spectrum is described only qualitatively, so iteration counts are not "
            "comparable one to one.",
            _narx_item(pr),
            f"* **Case 3 zeroing** sets the target's *dynamic* part to zero (the target returns to the ride height "
            f"y_B = {_minus(f'{Y_B:g}')} m) over the intervals; zeroing an absolute displacement to 0 m would be a "
            f"{100 * abs(Y_B):g} cm step.",
            _locality_item(pr)]


def _iterations(value):
    """An iteration count of the table, or None when the threshold was not reached."""
    return int(value) if str(value).isdigit() else None


def _case1_item(pr) -> str:
    cell, pl = _lookup(pr.table), "paper-like"
    paper = PAPER_FIGURES
    n_pt, n_cv, n_lms = (_iterations(cell("1", "nonlinear", pl, m))
                         for m in ("pt-fxlms", "inverse-fir", "inverse-fir (LMS inverse)"))
    beats = n_cv is not None and (n_pt is None or n_cv < n_pt)
    slower = n_lms is None or (n_cv is not None and n_lms > n_cv)
    picture = ", which is the paper's picture" if slower else ""
    rollbacks = cell("1", "nonlinear", pl, "inverse-fir (LMS inverse)", "rollbacks")
    model = pr.plants["nonlinear"].model
    span = gain_span_db(model, model.info["band_hz"])
    return (
        f"* **Case 1, nonlinear plant, paper-like target**: PT-Fx-LMS {cell('1', 'nonlinear', pl, 'pt-fxlms')} "
        f"iterations (paper {paper[('1', 'nonlinear', 'pt-fxlms')]}); conventional delayed-inverse FIR "
        f"{cell('1', 'nonlinear', pl, 'inverse-fir')} with our least-squares inverse and "
        f"{cell('1', 'nonlinear', pl, 'inverse-fir (LMS inverse)')} with the paper's white-noise LMS inverse "
        f"(paper {paper[('1', 'nonlinear', 'conventional')]}); regularized inverse FRF "
        f"{cell('1', 'nonlinear', pl, 'inverse-frf')}. The paper's conventional method depends on how well its "
        "inverse was identified: the LS (Wiener) inverse computed exactly from Ĝ is far more accurate than "
        f"{pr.settings.inverse_taps} LMS taps adapted on white noise through a plant whose gain spans "
        f"{span:.0f} dB over the identification band, and with it the conventional method "
        f"{'beats' if beats else 'does not beat'} PT-Fx-LMS here. With the LMS inverse the conventional method "
        f"is {'slower' if slower else 'not slower'} ({rollbacks} rollback{'' if rollbacks == 1 else 's'})"
        f"{picture}.")


def _linear_item(pr) -> str:
    cell, pl = _lookup(pr.table), "paper-like"
    return (f"* **Linear plant**: PT-Fx-LMS {cell('1', 'linear', pl, 'pt-fxlms')} "
            f"(paper {PAPER_FIGURES[('1', 'linear', 'pt-fxlms')]}), conventional "
            f"{cell('1', 'linear', pl, 'inverse-fir')} / {cell('1', 'linear', pl, 'inverse-fir (LMS inverse)')} "
            f"(paper {PAPER_FIGURES[('1', 'linear', 'conventional')]}).")


def _broadband_item(pr) -> str:
    cell, s = _lookup(pr.table), _slow_band(pr)
    (f_lo, f_hi), (q_lo, q_hi) = s["f"], ENERGY_FRACTIONS
    return (
        f"* **Broadband target** ({100 * q_hi:.0f} % of its dynamic energy below {f_hi:.1f} Hz, against "
        f"{s['f_paper_like']:.1f} Hz for paper-like): PT-Fx-LMS {cell('1', 'nonlinear', 'broadband', 'pt-fxlms')}. "
        "A gradient step is slow wherever |Ĝ| is small: with μ = μₙ/max|Ĝ|² the error at a frequency f decays by "
        f"(1 − μₙ|Ĝ(f)|²/max|Ĝ|²) per iteration. From {f_lo:.1f} to {f_hi:.1f} Hz (the target's energy between "
        f"{100 * q_lo:.0f} and {100 * q_hi:.0f} %) the nonlinear plant's |Ĝ| is "
        f"{-s['rel_db'][0]:.0f}–{-s['rel_db'][1]:.0f} dB below its peak (at {s['f_peak']:.1f} Hz), so "
        f"{s['n']} iterations with μₙ = {s['step']:g} lower the error there by only "
        f"{-s['reduction_db'][0]:.0f} dB ({f_lo:.1f} Hz) to {-s['reduction_db'][1]:.1f} dB ({f_hi:.1f} Hz). "
        "The inverse methods do not care.")


def _step_item(pr) -> str:
    step = pr.runs[("1", "nonlinear", "paper-like", "pt-fxlms")].law["step"]
    probes = []
    for plant, nees in pr.step_probes.items():
        n = len(next(iter(nees.values()))) - 1
        probes.append(f"{plant} plant " + ", ".join(
            f"μₙ = {mu:g} {_minus(f'{nee[0]:.1f}')} → {_minus(f'{nee[-1]:+.1f}')} dB ({step_probe_outcome(nee)})"
            for mu, nee in nees.items()))
    mu = np.format_float_scientific(PAPER_MU, trim="-", exp_digits=1)
    return (f"* **Step size**: the paper's μ = {mu} has no portable units; we normalize μ = μₙ/max_f|Ĝ(f)|² "
            f"with μₙ = {step:g}, for which the gradient iteration on a linear model is stable below μₙ = 2. "
            f"Measured offline — {n} PT-Fx-LMS iterations with each plant's model as the plant, paper-like "
            "target, zero initial drive — the NEE goes: " + "; ".join(probes) + ".")


def _narx_item(pr) -> str:
    cell, pl = _lookup(pr.table), "paper-like"
    narx = pr.plants["nonlinear"].narx
    counts = [_iterations(cell("1", "nonlinear", t, "nonlinear-model")) for t in pr.targets]
    if None in counts:
        why = "yet it does not reach the threshold on every target here"
    else:
        k = max(counts)
        why = f"which is why {'one test suffices' if k == 1 else f'{k} tests suffice'} here"
    return (
        "* **Beyond the paper** — `nonlinear-model` (offline iteration on a polynomial NARX model fitted to the "
        f"identification record, then residual correction): case 1 nonlinear paper-like "
        f"{cell('1', 'nonlinear', pl, 'nonlinear-model')}, "
        f"broadband {cell('1', 'nonlinear', 'broadband', 'nonlinear-model')}. "
        f"The bundled plant's cubic spring is exactly representable by a degree-{narx.info['degree']} polynomial "
        f"NARX ({_db(narx.info['nee_db'], '.0f')} fit on the identification record), {why}; on a plant whose "
        "nonlinearity is not polynomial (a smooth bump stop) it needs more tests: see "
        "`benchmarks/bench_convergence.py`.")


def _locality_item(pr) -> str:
    cell = _lookup(pr.table)
    memory = pulse_memory_s(pr.plants["nonlinear"].model)
    return (
        "* **Locality (cases 2 and 3)**: case 2 on the paper-like target took PT-Fx-LMS "
        f"{cell('2', 'nonlinear', 'paper-like', 'pt-fxlms')} iterations (paper "
        f"{PAPER_FIGURES[('2', 'nonlinear', 'pt-fxlms')]}). The columns 'NEE outside intervals before/after' show "
        "how much each method disturbs the converged response outside the perturbed intervals; with time slices "
        "the drive outside the intervals is left bit-identical, so only the dynamics' memory spreads the change "
        f"(the nonlinear plant model's pulse response holds {100 * MEMORY_ENERGY_FRACTION:g} % of its energy in "
        f"its first {memory:.2f} s).")
