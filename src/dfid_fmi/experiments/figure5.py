"""Figure 5 of the paper re-measured on the bundled FMU: model quality of LMS, LS, H1 and the
numeric linearization on the linear (k_J) and the cubic plant (used by examples/ and `dfid paper`)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path


__all__ = ["model_quality_study"]

PLANTS = (("linear (k_J)", True), ("cubic nonlinear", False))
METHODS = ("lms", "h1", "ls", "linearize")
COLUMNS = {"plant": "plant", "method": "method", "nee_identification_db": "NEE on identification data [dB]",
           "nee_fresh_db": "NEE on fresh excitation [dB]", "wall_s": "wall [s]"}


@dataclass(frozen=True)
class _Excitation:
    duration_s: float
    band_hz: tuple
    rms: float
    n_taps: int
    epochs: int
    seed: int
    nperseg: int


def model_quality_study(out_dir, *, duration_s: float = 60.0, band_hz=(0.0, 40.0), rms: float = 2500.0,
                        n_taps: int = 1000, epochs: int = 100, seed: int = 0, nperseg: int = 8192,
                        fmu_path=None, progress: bool = True):
    """Figure 5 of the paper: LMS learning curve and H1 model NEE, linear (k_J) and cubic plant.

    Identifies the bundled suspension FMU (``linear=true`` and the cubic spring) from one
    band-limited noise excitation with normalized LMS, least squares, H1 and the numeric
    linearization, rates every model on the identification data and on a fresh excitation
    (``seed + 1``), and writes ``figure5_model_quality.png``, ``figure5_model_quality.md`` and
    ``figure5_model_quality.csv`` to ``out_dir``.

    Returns
    -------
    pandas.DataFrame
        One row per (plant, method): NEE [dB] on identification and fresh data, wall seconds.
    """
    import pandas as pd

    from .. import bundled_fmu

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ex = _Excitation(duration_s, tuple(band_hz), rms, n_taps, epochs, seed, nperseg)
    rows, curves = _identify_plants(fmu_path or bundled_fmu("suspension"), ex, progress)
    table = pd.DataFrame(rows)
    _plot(table, curves, ex, out / "figure5_model_quality.png")
    table.to_csv(out / "figure5_model_quality.csv", index=False)
    (out / "figure5_model_quality.md").write_text(_markdown(table, ex))
    return table


def _identify_plants(path, ex: _Excitation, progress: bool):
    """One row per (plant, method) and the LMS learning curve of each plant."""
    from ..rig import FmuRig

    rows, curves = [], {}
    for plant, linear in PLANTS:
        with FmuRig(path, inputs=["F"], outputs=["y"], start_values={"linear": linear}) as rig:
            for method in METHODS:
                if progress:
                    print(f"figure 5: {plant} plant, {method}", file=sys.stderr, flush=True)
                t0 = time.perf_counter()
                model = _identify_rated(rig, method, ex)
                rows.append({"plant": plant, "method": method,
                             "nee_identification_db": round(model.quality["identification"], 2),
                             "nee_fresh_db": round(model.quality["fresh"], 2),
                             "wall_s": round(time.perf_counter() - t0, 2)})
                if method == "lms":
                    curves[plant] = model.learning_curve_db
    return rows, curves


def _identify_rated(rig, method: str, ex: _Excitation):
    """The model of ``rig`` by ``method``, with its NEE on the identification and a fresh excitation."""
    from ..identify import identify, model_quality
    from ..identify.excitation import band_limited_noise

    model = identify(rig, method, band_hz=ex.band_hz, rms=ex.rms, duration_s=ex.duration_s, seed=ex.seed,
                     n_taps=ex.n_taps, epochs=ex.epochs, nperseg=ex.nperseg, progress=False)
    if method == "linearize":     # not made from data: rate it on the same excitations as the others
        for key, seed in (("identification", ex.seed), ("fresh", ex.seed + 1)):
            u = band_limited_noise(ex.duration_s, rig.step_size, ex.band_hz, ex.rms, seed=seed,
                                   tail_s=ex.n_taps * rig.step_size)
            model.quality[key] = model_quality(model, rig, u)
    return model


def _plot(table, curves, ex: _Excitation, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .paper_figures import figure5

    fig = figure5(table, curves, f"Model quality (paper Figure 5), bundled suspension FMU: {ex.duration_s:g} s, "
                                 f"{ex.band_hz[0]:g}–{ex.band_hz[1]:g} Hz noise, {ex.rms:g} N rms, {ex.n_taps} taps")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _markdown(table, ex: _Excitation) -> str:
    from ..report import markdown_table

    md = markdown_table(table[list(COLUMNS)], headers=COLUMNS.values(),
                        formatter=lambda v: f"{v:.1f}" if isinstance(v, float) else str(v))
    return (f"Model quality (paper Figure 5), bundled suspension FMU, {ex.duration_s:g} s band-limited noise "
            f"{ex.band_hz[0]:g}–{ex.band_hz[1]:g} Hz at {ex.rms:g} N rms, {ex.n_taps}-tap FIR, {ex.epochs} LMS "
            f"epochs, H1 with {ex.nperseg}-sample Hann segments. NEE is the prediction error energy over the "
            "response deviation from the operating point.\n\n" + md)
