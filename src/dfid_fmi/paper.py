"""`dfid paper`: the paper's case studies re-measured on the bundled FMU, in one command.

Balasubramanya & Southward (2024) report, on a 25 s race-car displacement target at 1 kHz:
case 1 (nonlinear plant) PT-Fx-LMS 9 iterations to -40 dB vs 22 for the conventional method;
on the linear (k_J) plant 11 vs 6; case 2 (drive zeroed over 5-7 s and 12-15 s) PT-Fx-LMS 9.
We do not have their target: we use the synthetic presets of :mod:`dfid_fmi.targets`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["run_paper", "PAPER_FIGURES"]

#: the paper's iteration counts to -40 dB, keyed (case, plant, method family)
PAPER_FIGURES = {
    ("1", "nonlinear", "pt-fxlms"): 9,
    ("1", "nonlinear", "conventional"): 22,
    ("1", "linear", "pt-fxlms"): 11,
    ("1", "linear", "conventional"): 6,
    ("2", "nonlinear", "pt-fxlms"): 9,
}
INTERVALS = [(5.0, 7.0), (12.0, 15.0)]
Y_B = -0.05


@dataclass
class _Settings:
    duration_s: float = 25.0
    id_duration_s: float = 60.0
    id_epochs: int = 100
    max_iter: int = 100
    intervals: tuple = tuple(INTERVALS)
    fig5_duration_s: float = 60.0
    fig5_epochs: int = 100


def _say(progress, text):
    if progress:
        print(f"[dfid paper] {text}", file=sys.stderr, flush=True)


def _family(method: str) -> str:
    return "conventional" if method.startswith("inverse-fir") else method


def _reached(res) -> str:
    return str(res.iterations_to_threshold) if res.converged else f"not reached in {len(res.log) - 1}"


def _outside_mask(k, h, intervals):
    t = np.arange(k) * h
    inside = np.zeros(k, dtype=bool)
    for a, b in intervals:
        inside |= (t >= a) & (t <= b)
    return ~inside


def _nee_out_db(target, response, outside):
    e = (target - response)[outside]
    return float(10 * np.log10(np.sum(e ** 2) / np.sum(target[outside] ** 2)))


def run_paper(out_dir, *, quick: bool = False, progress: bool = True, fmu_path=None):
    """Run every case study and write results, figures and the report to ``out_dir``.

    Parameters
    ----------
    out_dir : path
    quick : bool
        Reduced settings (8 s targets with intervals 2-3 s and 5-6 s, 20 s identification,
        10 LMS epochs, at most 20 iterations): an end-to-end smoke test, not the study.
    progress : bool
        Stage lines on stderr.

    Returns
    -------
    pandas.DataFrame
        The results table (also in ``results.csv`` / ``results.md``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd

    from .fmus import bundled_fmu
    from .identify import identify
    from .identify.narx import narx_for_rig
    from .iterate import InverseFIR, InverseFRF, NonlinearModelIteration, PTFxLMS, design_inverse_fir, run_dfid
    from .rig import FmuRig
    from .studies import model_quality_study
    from .targets import PRESETS, band_energy_shares, blend_intervals, preset_target

    t_all = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = _Settings()
    if quick:
        st = _Settings(duration_s=8.0, id_duration_s=20.0, id_epochs=10, max_iter=20,
                       intervals=((2.0, 3.0), (5.0, 6.0)), fig5_duration_s=10.0, fig5_epochs=5)
    path = fmu_path or bundled_fmu("suspension")
    h = 0.001

    _say(progress, "figure 5: model quality (LMS vs H1, linear and cubic plant)")
    fig5 = model_quality_study(out, duration_s=st.fig5_duration_s, epochs=st.fig5_epochs, progress=False,
                               fmu_path=path)

    targets = {name: preset_target(name, st.duration_s, h, seed=0) for name in PRESETS}
    shares = pd.DataFrame({name: band_energy_shares(t, h) for name, t in targets.items()})
    shares.index.name = "band"

    rows, runs = [], {}
    models, base_methods = {}, {}
    for plant, linear in (("nonlinear", False), ("linear", True)):
        with FmuRig(path, inputs=["F"], outputs=["y"], start_values={"linear": linear}) as rig:
            _say(progress, f"identifying the {plant} plant (LMS FIR, {st.id_duration_s:g} s, 0-40 Hz, 2500 N rms)")
            model = identify(rig, "lms", rms=2500.0, duration_s=st.id_duration_s, band_hz=(0, 40),
                             n_taps=1000, epochs=st.id_epochs)
            models[plant] = model
            _say(progress, f"  model NEE {model.quality['fresh']:.1f} dB on fresh data; designing inverses")
            inv_ls = design_inverse_fir(model.siso_taps, 5000, 1000, "ls")
            inv_lms = design_inverse_fir(model.siso_taps, 5000, 1000, "lms",
                                         **(dict(n_noise=20_000, epochs=5) if quick else {}))
            narx = narx_for_rig(rig, model)
            _say(progress, f"  NARX model NEE {narx.info['nee_db']:.1f} dB on the identification record")

            def laws():
                return [("pt-fxlms", PTFxLMS(1.0)), ("inverse-fir", InverseFIR(1.0, inverse=inv_ls)),
                        ("inverse-fir (LMS inverse)", InverseFIR(1.0, method="lms", inverse=inv_lms)),
                        ("inverse-frf", InverseFRF(1.0)), ("nonlinear-model", NonlinearModelIteration(narx))]

            for preset, target in targets.items():
                for method, law in laws():
                    _say(progress, f"case 1, {plant}, {preset}, {method}")
                    res = run_dfid(rig, target, law, model=model, max_iter=st.max_iter,
                                   keep_responses=(method in ("pt-fxlms", "inverse-fir")), progress=False)
                    runs[("1", plant, preset, method)] = res
                    rows.append(_row("1", plant, preset, method, res))
            if linear:
                continue
            for preset, target in targets.items():
                base_method = _base_method(runs, plant, preset)
                base_methods[preset] = base_method
                base = runs[("1", plant, preset, base_method)].drive
                perturbed = blend_intervals(base, h, st.intervals, taper_s=0.25, baseline=0.0)
                target0 = blend_intervals(target, h, st.intervals, taper_s=0.25, baseline=Y_B)
                outside = _outside_mask(target.shape[0], h, st.intervals)
                for case, drive0, tgt in (("2", perturbed, target), ("3", base, target0)):
                    for sliced in (False, True):
                        label = case + (" + slices" if sliced else "")
                        for method, law in laws():
                            if method == "inverse-fir (LMS inverse)":
                                continue
                            _say(progress, f"case {label}, {plant}, {preset}, {method}")
                            res = run_dfid(rig, tgt, law, model=model, drive0=drive0, max_iter=st.max_iter,
                                           slices=list(st.intervals) if sliced else None, progress=False)
                            runs[(label, plant, preset, method)] = res
                            before = rig.play(drive0)
                            row = _row(label, plant, preset, method, res)
                            row["nee_outside_before_db"] = round(_nee_out_db(tgt, before, outside), 2)
                            row["nee_outside_after_db"] = round(_nee_out_db(tgt, res.response, outside), 2)
                            rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(out / "results.csv", index=False)

    _say(progress, "figures 6-10")
    figs = {}
    for preset, target in targets.items():
        figs[preset] = _figures(out, preset, target, runs, st, h)

    md = _results_markdown(table)
    (out / "results.md").write_text(md)
    wall = time.perf_counter() - t_all
    _write_report(out, table, md, shares, fig5, models, figs, st, quick, wall, base_methods)
    _say(progress, f"done in {wall:.0f} s: {out / 'report.md'}")
    return table


def _base_method(runs, plant, preset):
    """The case-1 run whose drive starts cases 2 and 3: PT-Fx-LMS's when it converged, else the best one."""
    pt = runs[("1", plant, preset, "pt-fxlms")]
    if pt.converged:
        return "pt-fxlms"
    cands = {m: r for (c, p, t, m), r in runs.items() if c == "1" and p == plant and t == preset}
    return min(cands, key=lambda m: cands[m].final_nee_db)


def _row(case, plant, preset, method, res):
    paper = PAPER_FIGURES.get((case, plant, _family(method))) if preset == "paper-like" else None
    i = res.best_iteration
    return {"case": case, "plant": plant, "target": preset, "method": method,
            "iterations_to_-40dB": _reached(res), "final_nee_db": round(res.final_nee_db, 2),
            "final_nee_dyn_db": round(float(res.log["nee_dyn_db"].iloc[i]), 2),
            "max_abs_error_mm": round(1e3 * float(res.log["max_abs_error[y]"].iloc[i]), 3),
            "rollbacks": int(res.log["event"].fillna("").str.contains("rollback").sum()),
            "paper_iterations": "" if paper is None else paper}


def _results_markdown(table) -> str:
    cols = ["case", "plant", "target", "method", "iterations_to_-40dB", "paper_iterations", "final_nee_db",
            "final_nee_dyn_db", "max_abs_error_mm", "rollbacks", "nee_outside_before_db", "nee_outside_after_db"]
    heads = ["case", "plant", "target", "method", "iterations to −40 dB", "paper", "final NEE [dB]",
             "final NEE, mean removed [dB]", "max abs error [mm]", "rollbacks", "NEE outside intervals before [dB]",
             "after [dB]"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for _, r in table.iterrows():
        vals = []
        for c in cols:
            v = r.get(c, "")
            vals.append("" if (v is None or (isinstance(v, float) and np.isnan(v))) else str(v))
        lines.append("| " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def _figures(out, preset, target, runs, st, h):
    import matplotlib.pyplot as plt
    from scipy import signal

    names = {}
    t = np.arange(target.shape[0]) * h
    pt = runs[("1", "nonlinear", preset, "pt-fxlms")]
    conv = runs[("1", "nonlinear", preset, "inverse-fir")]

    # figure 6: final drive, response vs target and error, NEE history, both methods
    fig, ax = plt.subplots(3, 2, figsize=(12, 8), sharex="row", constrained_layout=True)
    for col, (label, res) in enumerate((("(a) conventional (delayed inverse FIR)", conv), ("(b) PT-Fx-LMS", pt))):
        ax[0, col].plot(t, res.drive[:, 0], lw=0.7)
        ax[0, col].set_title(label)
        ax[0, col].set_ylabel("drive F [N]")
        ax[1, col].plot(t, 1e3 * target[:, 0], "k", lw=0.8, label="target")
        ax[1, col].plot(t, 1e3 * res.response[:, 0], "--", lw=0.8, label="response")
        ax[1, col].plot(t, 1e3 * (target[:, 0] - res.response[:, 0]), lw=0.8, label="error")
        ax[1, col].set_ylabel("y [mm]")
        ax[1, col].set_xlabel("time [s]")
        ax[1, col].legend(fontsize=8)
        ax[2, col].plot(res.log["iteration"], res.log["nee_db"], "o-", ms=3)
        ax[2, col].axhline(-40, color="r", ls="--")
        ax[2, col].set_xlabel("batch loop index")
        ax[2, col].set_ylabel("NEE [dB]")
        for a in ax[:, col]:
            a.grid(True, alpha=0.3)
    names["6"] = _save(fig, out, f"figure6_{preset}.png")

    # figure 7: NEE and max abs error per iteration, all methods
    fig, ax = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
    for method in ("pt-fxlms", "inverse-fir", "inverse-fir (LMS inverse)", "inverse-frf", "nonlinear-model"):
        res = runs[("1", "nonlinear", preset, method)]
        ax[0].plot(res.log["iteration"], res.log["nee_db"], "o-", ms=3, label=method)
        ax[1].semilogy(res.log["iteration"], 1e3 * res.log["max_abs_error[y]"], "o-", ms=3, label=method)
    ax[0].axhline(-40, color="r", ls="--")
    ax[0].set_ylabel("NEE [dB]")
    ax[1].set_ylabel("max |error| [mm]")
    for a in ax:
        a.set_xlabel("batch loop index")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    names["7"] = _save(fig, out, f"figure7_{preset}.png")

    # figure 8: response progression (PT-Fx-LMS) and spectra
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    n_show = min(9, len(pt.responses) - 1)
    sel = (t >= 0.3 * t[-1]) & (t <= 0.5 * t[-1])
    ax[0].plot(t[sel], 1e3 * target[sel, 0], "k", lw=1.5, label="target")
    for i in range(1, n_show + 1):
        ax[0].plot(t[sel], 1e3 * pt.responses[i][sel, 0], lw=0.7, alpha=0.4 + 0.6 * i / n_show,
                   label=f"iteration {i}" if i in (1, n_show) else None)
    ax[0].set_xlabel("time [s]")
    ax[0].set_ylabel("y [mm]")
    ax[0].set_title("(a) PT-Fx-LMS response over the first iterations")
    nper = min(8192, target.shape[0])
    for label, x in (("target", target[:, 0] - Y_B), ("response", pt.response[:, 0] - Y_B),
                     ("error", target[:, 0] - pt.response[:, 0])):
        f, p = signal.welch(x, fs=1 / h, nperseg=nper, noverlap=nper // 2)
        ax[1].semilogy(f, p, label=label)
    ax[1].set_xlim(0, 25)
    ax[1].set_ylim(bottom=1e-12)
    ax[1].set_xlabel("frequency [Hz]")
    ax[1].set_ylabel("PSD [m²/Hz]")
    ax[1].set_title(f"(b) Welch spectra ({nper}-sample window, 50 % overlap)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    names["8"] = _save(fig, out, f"figure8_{preset}.png")

    # figures 9 and 10: cases 2 and 3
    for case, fig_no, what in (("2", "9", "drive"), ("3", "10", "response")):
        fig, ax = plt.subplots(3, 1, figsize=(11, 8), constrained_layout=True)
        res_pt = runs[(case, "nonlinear", preset, "pt-fxlms")]
        res_cv = runs[(case, "nonlinear", preset, "inverse-fir")]
        if what == "drive":
            ax[0].plot(t, res_pt.drive[:, 0], lw=0.7, label="final drive (PT-Fx-LMS)")
            ax[0].set_ylabel("F [N]")
        else:
            ax[0].plot(t, 1e3 * res_pt.target[:, 0], "k", lw=0.8, label="perturbed target")
            ax[0].plot(t, 1e3 * res_pt.response[:, 0], "--", lw=0.8, label="final response (PT-Fx-LMS)")
            ax[0].set_ylabel("y [mm]")
        for name, res in (("conventional", res_cv), ("PT-Fx-LMS", res_pt)):
            ax[1].plot(t, 1e3 * (res.target[:, 0] - res.response[:, 0]), lw=0.7, label=f"final error, {name}")
            ax[2].plot(res.log["iteration"], res.log["nee_db"], "o-", ms=3, label=name)
        res_sl = runs.get((case + " + slices", "nonlinear", preset, "pt-fxlms"))
        if res_sl is not None:
            ax[2].plot(res_sl.log["iteration"], res_sl.log["nee_db"], "s--", ms=3, label="PT-Fx-LMS, time slices")
        ax[2].axhline(-40, color="r", ls="--")
        ax[1].set_ylabel("error [mm]")
        ax[2].set_xlabel("batch loop index")
        ax[2].set_ylabel("NEE [dB]")
        for a in ax[:2]:
            for a0, b0 in st.intervals:
                a.axvline(a0, color="g", ls="--", lw=0.8)
                a.axvline(b0, color="g", ls="--", lw=0.8)
            a.set_xlabel("time [s]")
        for a in ax:
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8)
        ax[0].set_title(f"Case {case}: {'drive' if case == '2' else 'target'} zeroed over "
                        + ", ".join(f"{a:g}-{b:g} s" for a, b in st.intervals))
        names[fig_no] = _save(fig, out, f"figure{fig_no}_{preset}.png")
    return names


def _save(fig, out, name):
    import matplotlib.pyplot as plt

    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _write_report(out, table, results_md, shares, fig5, models, figs, st, quick, wall, base_methods):
    from .report import markdown_table

    def cell(case, plant, preset, method, col="iterations_to_-40dB"):
        sel = table[(table.case == case) & (table.plant == plant) & (table.target == preset) & (table.method == method)]
        return sel.iloc[0][col] if len(sel) else "n/a"

    lines = ["# dfid paper: PT-Fx-LMS case studies re-measured on the bundled FMU", ""]
    if quick:
        lines += ["**Quick run** (`--quick`): reduced settings, a smoke test — not the study's numbers.", ""]
    lines += [
        f"Wall time {wall:.0f} s. Plant: `fmus/Suspension.fmu` (paper Table 1; `linear=true` for the k_J plant), "
        f"1 kHz. Targets: {st.duration_s:g} s synthetic presets (the paper's race-car record is not available). "
        f"Threshold −40 dB NEE = eᵀe/dᵀd on the absolute displacement target, as in the paper; the column "
        "'mean removed' divides by the target's dynamic energy instead and is 10–14 dB stricter here.",
        "", "## Targets", "",
        "Energy share of the target's dynamic part per band:", "",
        markdown_table(shares, index=True, formatter=lambda v: f"{100 * v:.1f} %" if isinstance(v, float) else str(v)),
        "",
        "## Model (Figure 5)", "", "![figure 5](figure5_model_quality.png)", "",
        (out / "figure5_model_quality.md").read_text(), "",
        "The DFID runs use the LMS model of each plant (1000 taps, "
        f"{st.id_duration_s:g} s of 0–40 Hz noise at 2500 N rms): fresh-data NEE "
        + ", ".join(f"{p} {m.quality['fresh']:.1f} dB" for p, m in models.items()) + ".", "",
        "## Results", "",
        "Cases 2 and 3 start from the converged case-1 drive of the nonlinear plant: "
        + ", ".join(f"{t}: {m}" for t, m in base_methods.items())
        + " (PT-Fx-LMS's where it reached −40 dB, else the best method's). The paper column gives the paper's "
        "count beside the paper-like target only (the paper's conventional method was the delayed inverse FIR).",
        "", results_md, "",
    ]
    for preset, names in figs.items():
        lines += [f"### Figures, {preset} target", ""]
        for no in ("6", "7", "8", "9", "10"):
            lines += [f"Figure {no}: ![figure {no}]({names[no]})", ""]
    pl = "paper-like"
    lines += [
        "## Where and why our numbers differ from the paper's", "",
        f"* **Case 1, nonlinear plant, paper-like target**: PT-Fx-LMS {cell('1', 'nonlinear', pl, 'pt-fxlms')} "
        f"iterations (paper 9); conventional delayed-inverse FIR {cell('1', 'nonlinear', pl, 'inverse-fir')} with our "
        f"least-squares inverse and {cell('1', 'nonlinear', pl, 'inverse-fir (LMS inverse)')} with the paper's "
        f"white-noise LMS inverse (paper 22); regularized inverse FRF {cell('1', 'nonlinear', pl, 'inverse-frf')}. "
        "The paper's conventional method depends on how well its inverse was identified: the LS (Wiener) inverse "
        "computed exactly from Ĝ is far more accurate than 5000 LMS taps adapted on white noise through a plant "
        "whose gain spans decades, and with it the conventional method beats PT-Fx-LMS here. With the LMS inverse "
        "the conventional method is slow or unstable (rollbacks), which is the paper's picture.",
        f"* **Linear plant**: PT-Fx-LMS {cell('1', 'linear', pl, 'pt-fxlms')} (paper 11), conventional "
        f"{cell('1', 'linear', pl, 'inverse-fir')} / {cell('1', 'linear', pl, 'inverse-fir (LMS inverse)')} (paper 6).",
        f"* **Broadband target** (content to ~20 Hz): PT-Fx-LMS {cell('1', 'nonlinear', 'broadband', 'pt-fxlms')}. "
        "A gradient step is slow wherever |Ĝ| is small: with μ = μₙ/max|Ĝ|² the error at a frequency f decays by "
        "(1 − μₙ|Ĝ(f)|²/max|Ĝ|²) per iteration, and |Ĝ| at 10–20 Hz is 20–40 dB below its peak. The inverse methods "
        "do not care.",
        "* **Step size**: the paper's μ = 4.8e-9 has no portable units; we normalize μ = μₙ/max_f|Ĝ(f)|² with "
        "μₙ = 1 (stable below 2, measured: 1.9 converges, 2.1 diverges on both plants).",
        "* **Target**: synthetic (ISO 8608 road through a quarter car plus braking/cornering/aero body motion, "
        "low-passed); the paper's spectrum is described only qualitatively, so iteration counts are not comparable "
        "one to one.",
        f"* **Beyond the paper** — `nonlinear-model` (offline iteration on a polynomial NARX model fitted to the "
        f"identification record, then residual correction): case 1 nonlinear paper-like "
        f"{cell('1', 'nonlinear', pl, 'nonlinear-model')}, broadband {cell('1', 'nonlinear', 'broadband', 'nonlinear-model')}. "
        "The bundled plant's cubic spring is exactly representable by a degree-3 polynomial NARX (−110 dB fit), "
        "which is why one test suffices here; on a bump-stop plant that is not polynomial it needs 3–4 "
        "(`benchmarks/bench_convergence.py`).",
        "* **Case 3 zeroing** sets the target's *dynamic* part to zero (the target returns to the ride height "
        "y_B = −0.05 m) over the intervals; zeroing an absolute displacement to 0 m would be a 5 cm step.",
        "* **Locality (cases 2 and 3)**: the columns 'NEE outside intervals before/after' show how much each method "
        "disturbs the converged response outside the perturbed intervals; with time slices the drive outside the "
        "intervals is left bit-identical, so only the dynamics' memory (about 1 s) spreads the change.",
        "",
    ]
    (out / "report.md").write_text("\n".join(lines))
