"""Figures 6-10 of `dfid paper`, one function per figure, drawn from the runs of :func:`run_cases`.

The threshold line and the step in the labels come from each run (``DfidResult.threshold_db``,
``DfidResult.law["step"]``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["write_figures"]

#: case-1 methods drawn in figure 7, in the table's order
FIGURE7_METHODS = ("pt-fxlms", "inverse-fir", "inverse-fir (LMS inverse)", "inverse-frf", "nonlinear-model")
#: at most this many PT-Fx-LMS iterations drawn in figure 8 (a)
FIGURE8_MAX_SHOWN = 9
#: the plant every figure 6-10 is drawn for (``dfid paper``'s cases 1-3 on the cubic plant)
PLANT = "cubic nonlinear suspension plant"
#: why the LMS learning curve of figure 5 ends below its own final model's NEE (caption of figure 5)
FIGURE5_NOTE = ("Why the LMS a-priori error is lower than the LMS final model's NEE: the a-priori error of an "
                "epoch is taken while the taps still adapt, sample by sample, so the filter keeps tracking the "
                "plant's local (operating-point dependent) gain; the final model is one frozen FIR simulated "
                "over the whole record. On the cubic plant no single linear model fits every operating point, "
                "so the frozen model is worse than the tracking filter.")


def write_figures(out, preset: str, runs: dict, intervals, y_b: float) -> dict:
    """Figures 6-10 for one target on the nonlinear plant; returns {figure number: file name}."""
    import matplotlib

    matplotlib.use("Agg")

    def run(case, method):
        return runs.get((case, "nonlinear", preset, method))

    context = f"{PLANT}, target {preset}"
    pt, conv = run("1", "pt-fxlms"), run("1", "inverse-fir")
    names = {"6": _save(figure6(pt, conv, context), out, f"figure6_{preset}.png"),
             "7": _save(figure7({m: run("1", m) for m in FIGURE7_METHODS}, context), out, f"figure7_{preset}.png"),
             "8": _save(figure8(pt, y_b, context), out, f"figure8_{preset}.png")}
    for case, no in (("2", "9"), ("3", "10")):
        fig = figure_case(case, run(case, "pt-fxlms"), run(case, "inverse-fir"), run(case + " + slices", "pt-fxlms"),
                          intervals, context)
        names[no] = _save(fig, out, f"figure{no}_{preset}.png")
    return names


def _save(fig, out, name):
    import matplotlib.pyplot as plt

    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _step(res) -> str:
    """The law's nominal step as the run logged it: μₙ for PT-Fx-LMS, β for the others."""
    symbol = "μₙ" if res.law.get("law") == "pt-fxlms" and res.law.get("normalized", True) else "β"
    return f"{symbol} = {res.law['step']:g}"


def _threshold(ax, res) -> None:
    """The threshold line, in the legend and labelled on the line itself."""
    text = f"threshold {res.threshold_db:g} dB".replace("-", "−")
    ax.axhline(res.threshold_db, color="r", ls="--", label=text)
    ax.annotate(text, xy=(0.0, res.threshold_db), xycoords=("axes fraction", "data"), xytext=(4, -3),
                textcoords="offset points", ha="left", va="top", color="r", fontsize=8)


def _nee_history(ax, res, fmt="o-", label=None) -> None:
    ax.plot(res.log["iteration"], res.log["nee_db"], fmt, ms=3, label=label)


def _finish(axes) -> None:
    """Grid, and each legend outside its axes on the right, so that it covers no data."""
    for a in np.ravel(axes):
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def figure5(table, curves, suptitle: str = ""):
    """Figure 5 (model quality): LMS learning curve and the final LMS, H1 and LS models' NEE, one panel
    per plant, each on its own y axis (the cubic plant's four curves lie within a few dB), with
    :data:`FIGURE5_NOTE` as caption. ``table``: rows (plant, method, nee_identification_db);
    ``curves``: {plant: LMS a-priori error per epoch [dB]}. For ``figure5.py``'s ``_plot`` to call."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for ax, (plant, curve), letter in zip(axes, curves.items(), "ab"):
        sub = table[table.plant == plant].set_index("method")
        ax.plot(np.arange(1, len(curve) + 1), curve, label="LMS a-priori error per epoch")
        ax.axhline(sub.loc["lms", "nee_identification_db"], color="C0", ls=":", label="LMS final model")
        ax.axhline(sub.loc["h1", "nee_identification_db"], color="C3", ls="--", label="H1 model")
        ax.axhline(sub.loc["ls", "nee_identification_db"], color="C2", ls="-.", lw=0.8, label="LS model")
        ax.set_title(f"({letter}) {plant} plant, LMS vs H1 and LS")
        ax.set_xlabel("LMS epoch")
        ax.set_ylabel("model NEE [dB]")
    _finish(axes)
    fig.suptitle(suptitle)
    fig.text(0.5, 0.005, FIGURE5_NOTE, ha="center", va="bottom", fontsize=8, wrap=True)
    fig.get_layout_engine().set(rect=(0, 0.1, 1, 0.9))
    return fig


def figure6(pt, conv, context: str = PLANT):
    """Final drive, response vs target, the error on its own axis, NEE history: conventional vs PT-Fx-LMS."""
    import matplotlib.pyplot as plt

    t = pt.time
    fig, ax = plt.subplots(4, 2, figsize=(13, 10), sharex="row", constrained_layout=True)
    for col, (label, res) in enumerate((("(a) conventional (delayed inverse FIR)", conv), ("(b) PT-Fx-LMS", pt))):
        ax[0, col].plot(t, res.drive[:, 0], lw=0.7, label="final drive")
        ax[0, col].set_title(f"{label}, {_step(res)}")
        ax[0, col].set_ylabel("drive F [N]")
        ax[0, col].set_xlabel("time [s]")
        ax[1, col].plot(t, 1e3 * res.target[:, 0], "k", lw=0.8, label="target")
        ax[1, col].plot(t, 1e3 * res.response[:, 0], "--", lw=0.8, label="response")
        ax[1, col].set_ylabel("y [mm]")
        ax[1, col].set_xlabel("time [s]")
        ax[2, col].plot(t, 1e3 * (res.target[:, 0] - res.response[:, 0]), color="C3", lw=0.8,
                        label="error = target − response")
        ax[2, col].set_ylabel("error [mm]")
        ax[2, col].set_xlabel("time [s]")
        _nee_history(ax[3, col], res, label="NEE")
        _threshold(ax[3, col], res)
        ax[3, col].set_xlabel("batch loop index")
        ax[3, col].set_ylabel("NEE [dB]")
    _finish(ax)
    fig.suptitle(f"Figure 6: case 1, {context}: conventional vs PT-Fx-LMS (final drive, response, error, NEE)")
    return fig


def figure7(results: dict, context: str = PLANT):
    """NEE and max |error| per iteration, every case-1 method."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(14, 4.5), constrained_layout=True)
    for method, res in results.items():
        _nee_history(ax[0], res, label=f"{method}, {_step(res)}")
        ax[1].semilogy(res.log["iteration"], 1e3 * res.log["max_abs_error[y]"], "o-", ms=3, label=method)
    _threshold(ax[0], next(iter(results.values())))
    ax[0].set_ylabel("NEE [dB]")
    ax[1].set_ylabel("max |error| [mm]")
    for a in ax:
        a.set_xlabel("batch loop index")
    ax[0].set_title("(a) NEE per iteration")
    ax[1].set_title("(b) max |error| per iteration")
    _finish(ax)
    fig.suptitle(f"Figure 7: case 1, {context}: methods " + ", ".join(results))
    return fig


def figure8(pt, y_b: float, context: str = PLANT):
    """PT-Fx-LMS: (a) the response over the first iterations, (b) target, response and error spectra."""
    import matplotlib.pyplot as plt
    from scipy import signal

    t, target = pt.time, pt.target
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.8), constrained_layout=True)
    n_show = min(FIGURE8_MAX_SHOWN, len(pt.responses) - 1)
    sel = (t >= 0.3 * t[-1]) & (t <= 0.5 * t[-1])
    ax[0].plot(t[sel], 1e3 * target[sel, 0], "k", lw=1.5, label="target")
    for i in range(1, n_show + 1):
        ax[0].plot(t[sel], 1e3 * pt.responses[i][sel, 0], lw=0.7, alpha=0.4 + 0.6 * i / n_show,
                   label=f"iteration {i}" if i in (1, n_show) else None)
    ax[0].set_xlabel("time [s]")
    ax[0].set_ylabel("y [mm]")
    ax[0].set_title(f"(a) PT-Fx-LMS ({_step(pt)}) response over the first iterations")
    nper = min(8192, target.shape[0])
    for label, x in (("target", target[:, 0] - y_b), ("response", pt.response[:, 0] - y_b),
                     ("error", target[:, 0] - pt.response[:, 0])):
        f, p = signal.welch(x, fs=1 / pt.step_size, nperseg=nper, noverlap=nper // 2)
        ax[1].semilogy(f, p, label=label)
    ax[1].set_xlim(0, 25)
    ax[1].set_ylim(bottom=1e-12)
    ax[1].set_xlabel("frequency [Hz]")
    ax[1].set_ylabel("PSD [m²/Hz]")
    ax[1].set_title(f"(b) Welch spectra, final response ({nper}-sample window, 50 % overlap)")
    _finish(ax)
    fig.suptitle(f"Figure 8: case 1, {context}, method PT-Fx-LMS")
    return fig


def figure_case(case: str, res_pt, res_cv, res_sliced, intervals, context: str = PLANT):
    """Figures 9 (case 2: drive zeroed) and 10 (case 3: target zeroed): final drive or response,
    final errors and NEE histories, the intervals marked."""
    import matplotlib.pyplot as plt

    t = res_pt.time
    fig, ax = plt.subplots(3, 1, figsize=(12, 8.5), constrained_layout=True)
    if case == "2":
        ax[0].plot(t, res_pt.drive[:, 0], lw=0.7, label="final drive (PT-Fx-LMS)")
        ax[0].set_ylabel("F [N]")
    else:
        ax[0].plot(t, 1e3 * res_pt.target[:, 0], "k", lw=0.8, label="perturbed target")
        ax[0].plot(t, 1e3 * res_pt.response[:, 0], "--", lw=0.8, label="final response (PT-Fx-LMS)")
        ax[0].set_ylabel("y [mm]")
    for name, res in (("conventional", res_cv), ("PT-Fx-LMS", res_pt)):
        ax[1].plot(t, 1e3 * (res.target[:, 0] - res.response[:, 0]), lw=0.7, label=f"final error, {name}")
        _nee_history(ax[2], res, label=f"{name}, {_step(res)}")
    if res_sliced is not None:
        _nee_history(ax[2], res_sliced, "s--", label="PT-Fx-LMS, time slices")
    _threshold(ax[2], res_pt)
    ax[1].set_ylabel("error [mm]")
    ax[2].set_xlabel("batch loop index")
    ax[2].set_ylabel("NEE [dB]")
    for a in ax[:2]:
        for a0, b0 in intervals:
            a.axvline(a0, color="g", ls="--", lw=0.8)
            a.axvline(b0, color="g", ls="--", lw=0.8)
        a.set_xlabel("time [s]")
    _finish(ax)
    zeroed = ", ".join(f"{a:g}–{b:g} s" for a, b in intervals)
    if case == "2":
        ax[0].set_title(f"(a) the final drive of PT-Fx-LMS (its best test, iteration {res_pt.best_iteration}); "
                        "green: the intervals where the drive is zeroed")
    else:
        ax[0].set_title("(a) perturbed target and the final response of PT-Fx-LMS; green: the zeroed intervals")
    ax[1].set_title("(b) final error, conventional and PT-Fx-LMS")
    ax[2].set_title("(c) NEE per iteration")
    no = "9" if case == "2" else "10"
    fig.suptitle(f"Figure {no}: case {case}, {'drive' if case == '2' else 'target'} zeroed over {zeroed}"
                 + (" — the final drive is shown" if case == "2" else "")
                 + f"\n{context}; methods conventional (delayed inverse FIR) and PT-Fx-LMS")
    return fig
