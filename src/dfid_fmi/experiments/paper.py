"""`dfid paper`: the paper's case studies re-measured on the bundled FMU, in one command.

Balasubramanya & Southward (2024) run PT-Fx-LMS and a conventional method on a 25 s race-car
displacement target at 1 kHz: case 1 from a zero drive, on the nonlinear and on the linear (k_J)
plant; case 2 with the converged drive zeroed over two intervals (:data:`INTERVALS`). Their
iteration counts to −40 dB are quoted in :data:`PAPER_FIGURES`. We do not have their target: we
use the synthetic presets of :mod:`dfid_fmi.targets`, and add case 3 (the *target* zeroed there).

Stages: :func:`run_cases` (identification and every DFID run: the results table and the runs),
:func:`probe_step_bound` (PT-Fx-LMS iterated offline on each model), then the figures
(:mod:`.paper_figures`) and the report (:mod:`.paper_report`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .paper_settings import (INTERVALS, ITERATIONS_COLUMN, PAPER_FIGURES, PAPER_MU, PLANTS, STEP_PROBE_ITERATIONS,
                             STEP_PROBES, Y_B)

__all__ = ["run_paper", "run_cases", "probe_step_bound", "PaperRuns", "PAPER_FIGURES", "PAPER_MU"]


@dataclass
class _Settings:
    duration_s: float = 25.0
    id_duration_s: float = 60.0
    id_band_hz: tuple = (0, 40)
    id_rms: float = 2500.0
    id_taps: int = 1000
    id_epochs: int = 100
    inverse_taps: int = 5000
    inverse_delay: int = 1000
    max_iter: int = 100
    intervals: tuple = tuple(INTERVALS)
    fig5_duration_s: float = 60.0
    fig5_epochs: int = 100
    step_size: float = 0.001


QUICK = dict(duration_s=8.0, id_duration_s=20.0, id_epochs=10, max_iter=20, intervals=((2.0, 3.0), (5.0, 6.0)),
             fig5_duration_s=10.0, fig5_epochs=5)


@dataclass
class _Plant:
    """What the update laws of one plant run on."""

    model: object
    inv_ls: np.ndarray
    inv_lms: np.ndarray
    narx: object
    spec: object = None      # the PlantSpec of the rig
    runs_dir: Path | None = None   # where each run's folder goes


@dataclass
class PaperRuns:
    """Everything the case studies measured.

    ``runs`` maps (case, plant, target, method) to its :class:`~dfid_fmi.iterate.DfidResult`;
    ``base_methods`` names, per target, the case-1 run whose drive starts cases 2 and 3;
    ``step_probes`` maps plant -> {μₙ: NEE [dB] per offline iteration} (:func:`probe_step_bound`).
    """

    table: object
    runs: dict
    plants: dict
    targets: dict
    base_methods: dict
    settings: _Settings
    quick: bool = False
    step_probes: dict = field(default_factory=dict)


def _say(progress, text):
    if progress:
        print(f"[dfid paper] {text}", file=sys.stderr, flush=True)


def family(method: str) -> str:
    """The paper's name for a method: the inverse-FIR variants are its 'conventional' method."""
    return "conventional" if method.startswith("inverse-fir") else method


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
    from .. import bundled_fmu
    from ..targets import PRESETS, preset_target
    from .figure5 import model_quality_study
    from .paper_figures import write_figures
    from .paper_report import results_markdown, threshold_db, write_report

    t_all = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = _Settings(**QUICK) if quick else _Settings()
    path = fmu_path or bundled_fmu("suspension")

    _say(progress, "figure 5: model quality (LMS vs H1, linear and cubic plant)")
    model_quality_study(out, duration_s=st.fig5_duration_s, epochs=st.fig5_epochs, progress=False, fmu_path=path)
    targets = {name: preset_target(name, st.duration_s, st.step_size, seed=0) for name in PRESETS}
    pr = run_cases(path, targets, st, out / "runs", quick=quick, progress=progress)
    pr.table.to_csv(out / "results.csv", index=False)
    pr.step_probes = {plant: probe_step_bound(p.model, targets["paper-like"]) for plant, p in pr.plants.items()}

    _say(progress, "figures 6-10")
    figs = {preset: write_figures(out, preset, pr.runs, st.intervals, Y_B) for preset in targets}
    md = results_markdown(pr.table, threshold_db(pr.runs))
    (out / "results.md").write_text(md)
    wall = time.perf_counter() - t_all
    write_report(out, pr, md, figs, wall)
    _say(progress, f"done in {wall:.0f} s: {out / 'report.md'}")
    return pr.table


def run_cases(path, targets: dict, st: _Settings, runs_dir, *, quick: bool = False,
              progress: bool = True) -> PaperRuns:
    """Identify both plants and run every case: 1 on both plants, 2 and 3 (with and without time
    slices) on the nonlinear one, each with :func:`~dfid_fmi.spec.execute` into its own folder of
    ``runs_dir``. Returns the results table (one row per run) and the runs."""
    import pandas as pd

    from ..spec import PlantSpec, open_rig

    rows, runs, plants, base_methods = [], {}, {}, {}
    for plant, linear in PLANTS:
        spec = PlantSpec(str(path), inputs=("F",), outputs=("y",), start={"linear": linear})
        with open_rig(spec) as rig:
            plants[plant] = p = _prepare_plant(rig, plant, st, quick, progress)
            p.spec, p.runs_dir = spec, Path(runs_dir)
            rows += _case_1(rig, plant, p, targets, st, runs, progress)
            if not linear:
                base_methods = {preset: _base_method(runs, plant, preset) for preset in targets}
                rows += _cases_2_3(rig, plant, p, targets, base_methods, st, runs, progress)
    return PaperRuns(pd.DataFrame(rows), runs, plants, targets, base_methods, st, quick)


def _prepare_plant(rig, plant: str, st: _Settings, quick: bool, progress) -> _Plant:
    """The LMS model of the plant, its least-squares and LMS inverse FIRs and its NARX model."""
    from ..identify import identify
    from ..identify.narx import narx_for_rig
    from ..iterate import design_inverse_fir

    band = f"{st.id_band_hz[0]:g}-{st.id_band_hz[1]:g} Hz"
    _say(progress, f"identifying the {plant} plant (LMS FIR, {st.id_duration_s:g} s, {band}, {st.id_rms:g} N rms)")
    model = identify(rig, "lms", rms=st.id_rms, duration_s=st.id_duration_s, band_hz=st.id_band_hz,
                     n_taps=st.id_taps, epochs=st.id_epochs)
    _say(progress, f"  model NEE {model.quality['fresh']:.1f} dB on fresh data; designing inverses")
    inv_ls = design_inverse_fir(model.siso_taps, st.inverse_taps, st.inverse_delay, "ls")
    inv_lms = design_inverse_fir(model.siso_taps, st.inverse_taps, st.inverse_delay, "lms",
                                 **(dict(n_noise=20_000, epochs=5) if quick else {}))
    narx = narx_for_rig(rig, model)
    _say(progress, f"  NARX model NEE {narx.info['nee_db']:.1f} dB on the identification record")
    return _Plant(model, inv_ls, inv_lms, narx)


def _laws(p: _Plant):
    """Fresh (method, law) pairs, in the table's order."""
    from ..iterate import InverseFIR, InverseFRF, NonlinearModelIteration, PTFxLMS

    return [("pt-fxlms", PTFxLMS(1.0)), ("inverse-fir", InverseFIR(1.0, inverse=p.inv_ls)),
            ("inverse-fir (LMS inverse)", InverseFIR(1.0, method="lms", inverse=p.inv_lms)),
            ("inverse-frf", InverseFRF(1.0, band_hz=None)), ("nonlinear-model", NonlinearModelIteration(p.narx))]


def _law_spec(method: str):
    """The registered law and options behind a method name of the table."""
    from ..spec import LawSpec

    if method == "inverse-fir (LMS inverse)":
        return LawSpec("inverse-fir", {"method": "lms"})
    return LawSpec(method, {"band_hz": None} if method == "inverse-frf" else {})


def _execute(rig, key, p: _Plant, st: _Settings, target, law, *, drive0=None, sliced=False, keep=False):
    """One run through :func:`~dfid_fmi.spec.execute` (the same outputs as ``dfid run``)."""
    import re

    from ..iterate.stopping import StopRule
    from ..spec import RunSpec, TargetSpec, execute

    case, plant, preset, method = key
    spec = RunSpec(plant=p.spec, target=TargetSpec(preset=preset, duration_s=st.duration_s, seed=0),
                   law=_law_spec(method), stop=StopRule(max_iter=st.max_iter, threshold_on="nee"),
                   slices=tuple(st.intervals) if sliced else ())
    folder = p.runs_dir / re.sub(r"[^A-Za-z0-9_.-]+", "_", f"case{case}_{plant}_{preset}_{method}")
    return execute(spec, folder, rig=rig, model=p.model, target=target, law=law, drive0=drive0,
                   keep_responses=keep, progress=False, overwrite=True).result


def _case_1(rig, plant, p: _Plant, targets, st: _Settings, runs, progress) -> list:
    """Case 1: every method from a zero drive, on every target."""
    rows = []
    for preset, target in targets.items():
        for method, law in _laws(p):
            _say(progress, f"case 1, {plant}, {preset}, {method}")
            res = _execute(rig, ("1", plant, preset, method), p, st, target, law,
                           keep=method in ("pt-fxlms", "inverse-fir"))
            runs[("1", plant, preset, method)] = res
            rows.append(_row("1", plant, preset, method, res))
    return rows


def _cases_2_3(rig, plant, p: _Plant, targets, base_methods, st: _Settings, runs, progress) -> list:
    """Cases 2 (drive zeroed over the intervals) and 3 (target returned to y_B there), each with
    and without time slices, from the converged case-1 drive."""
    from ..targets import blend_intervals

    rows = []
    for preset, target in targets.items():
        base = runs[("1", plant, preset, base_methods[preset])].drive
        perturbed = blend_intervals(base, st.step_size, st.intervals, taper_s=0.25, baseline=0.0)
        target0 = blend_intervals(target, st.step_size, st.intervals, taper_s=0.25, baseline=Y_B)
        outside = outside_mask(target.shape[0], st.step_size, st.intervals)
        for case, drive0, tgt in (("2", perturbed, target), ("3", base, target0)):
            before = _nee_out_db(tgt, rig.play(drive0), outside)
            for sliced in (False, True):
                label = case + (" + slices" if sliced else "")
                for method, law in _laws(p):
                    if method == "inverse-fir (LMS inverse)":
                        continue
                    _say(progress, f"case {label}, {plant}, {preset}, {method}")
                    res = _execute(rig, (label, plant, preset, method), p, st, tgt, law, drive0=drive0, sliced=sliced)
                    runs[(label, plant, preset, method)] = res
                    row = _row(label, plant, preset, method, res)
                    row["nee_outside_before_db"] = round(before, 2)
                    row["nee_outside_after_db"] = round(_nee_out_db(tgt, res.response, outside), 2)
                    rows.append(row)
    return rows


def _base_method(runs, plant, preset):
    """The case-1 run whose drive starts cases 2 and 3: PT-Fx-LMS's when it converged, else the best one."""
    pt = runs[("1", plant, preset, "pt-fxlms")]
    if pt.converged:
        return "pt-fxlms"
    cands = {m: r for (c, p, t, m), r in runs.items() if c == "1" and p == plant and t == preset}
    return min(cands, key=lambda m: cands[m].best_nee_db)


def _reached(res) -> str:
    return str(res.iterations_to_threshold) if res.converged else f"not reached in {len(res.log) - 1}"


def _row(case, plant, preset, method, res):
    paper = PAPER_FIGURES.get((case, plant, family(method))) if preset == "paper-like" else None
    i = res.best_iteration
    return {"case": case, "plant": plant, "target": preset, "method": method,
            ITERATIONS_COLUMN: _reached(res), "final_nee_db": round(res.best_nee_db, 2),
            "final_nee_dyn_db": round(float(res.log["nee_dyn_db"].iloc[i]), 2),
            "max_abs_error_mm": round(1e3 * float(res.log["max_abs_error[y]"].iloc[i]), 3),
            "rollbacks": int(res.log["event"].fillna("").str.contains("rollback").sum()),
            "paper_iterations": "" if paper is None else paper}


def outside_mask(k, h, intervals):
    """True at the samples outside every interval."""
    t = np.arange(k) * h
    inside = np.zeros(k, dtype=bool)
    for a, b in intervals:
        inside |= (t >= a) & (t <= b)
    return ~inside


def _nee_out_db(target, response, outside):
    e = (target - response)[outside]
    return float(10 * np.log10(np.sum(e ** 2) / np.sum(target[outside] ** 2)))


def probe_step_bound(model, target, steps=STEP_PROBES, n_iter: int = STEP_PROBE_ITERATIONS) -> dict:
    """PT-Fx-LMS iterated offline on the linear model itself (the model as the plant), from a zero
    drive: {μₙ: NEE [dB] of iterations 0 … n_iter}. Cheap (FFT correlations only); shows on each
    model where the normalized step stops converging."""
    from ..iterate import PTFxLMS

    target = np.asarray(target, dtype=np.float64)
    ref = float(np.sum(target ** 2))
    out = {}
    for step in steps:
        law = PTFxLMS(step)
        law.setup(model, target)
        drive = np.zeros((target.shape[0], model.taps.shape[2]))
        nee = []
        for _ in range(n_iter + 1):
            e = target - model.predict(drive)
            nee.append(float(10 * np.log10(np.sum(e ** 2) / ref)))
            drive = drive + law.correction(drive, e)
        out[step] = nee
    return out
