"""Re-measurements of the paper's studies on the bundled FMU (used by examples/ and `dfid paper`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["model_quality_study"]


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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from .fmus import bundled_fmu
    from .identify import identify, model_quality
    from .identify.excitation import band_limited_noise
    from .rig import FmuRig

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = fmu_path or bundled_fmu("suspension")
    rows, curves = [], {}
    for plant, linear in (("linear (k_J)", True), ("cubic nonlinear", False)):
        with FmuRig(path, inputs=["F"], outputs=["y"], start_values={"linear": linear}) as rig:
            for method in ("lms", "h1", "ls", "linearize"):
                if progress:
                    print(f"figure 5: {plant} plant, {method}", file=sys.stderr, flush=True)
                t0 = time.perf_counter()
                model = identify(rig, method, band_hz=band_hz, rms=rms, duration_s=duration_s, seed=seed,
                                 n_taps=n_taps, epochs=epochs, nperseg=nperseg, progress=False)
                if method == "linearize":
                    u = band_limited_noise(duration_s, rig.step_size, band_hz, rms, seed=seed,
                                           tail_s=n_taps * rig.step_size)
                    u2 = band_limited_noise(duration_s, rig.step_size, band_hz, rms, seed=seed + 1,
                                            tail_s=n_taps * rig.step_size)
                    model.quality["identification"] = model_quality(model, rig, u)
                    model.quality["fresh"] = model_quality(model, rig, u2)
                rows.append({"plant": plant, "method": method,
                             "nee_identification_db": round(model.quality["identification"], 2),
                             "nee_fresh_db": round(model.quality["fresh"], 2),
                             "wall_s": round(time.perf_counter() - t0, 2)})
                if method == "lms":
                    curves[plant] = model.learning_curve_db
    table = pd.DataFrame(rows)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True, constrained_layout=True)
    for ax, (plant, curve), letter in zip(axes, curves.items(), "ab"):
        sub = table[table.plant == plant].set_index("method")
        ax.plot(np.arange(1, len(curve) + 1), curve, label="LMS a-priori error per epoch")
        ax.axhline(sub.loc["lms", "nee_identification_db"], color="C0", ls=":", label="LMS final model")
        ax.axhline(sub.loc["h1", "nee_identification_db"], color="C3", ls="--", label="H1 model")
        ax.axhline(sub.loc["ls", "nee_identification_db"], color="C2", ls="-.", lw=0.8, label="LS model")
        ax.set_title(f"({letter}) {plant} plant")
        ax.set_xlabel("LMS epoch")
        ax.grid(True, alpha=0.3)
        ax.legend()
    axes[0].set_ylabel("model NEE [dB]")
    fig.suptitle(f"Model quality: {duration_s:g} s, {band_hz[0]:g}–{band_hz[1]:g} Hz noise, {rms:g} N rms, "
                 f"{n_taps} taps")
    fig.savefig(out / "figure5_model_quality.png", dpi=120)
    plt.close(fig)

    table.to_csv(out / "figure5_model_quality.csv", index=False)
    md = ["| plant | method | NEE on identification data [dB] | NEE on fresh excitation [dB] | wall [s] |",
          "|---|---|---:|---:|---:|"]
    for r in rows:
        md.append(f"| {r['plant']} | {r['method']} | {r['nee_identification_db']:.1f} | {r['nee_fresh_db']:.1f} "
                  f"| {r['wall_s']:.1f} |")
    (out / "figure5_model_quality.md").write_text(
        f"Model quality (paper Figure 5), bundled suspension FMU, {duration_s:g} s band-limited noise "
        f"{band_hz[0]:g}–{band_hz[1]:g} Hz at {rms:g} N rms, {n_taps}-tap FIR, {epochs} LMS epochs, "
        f"H1 with {nperseg}-sample Hann segments. NEE is the prediction error energy over the "
        "response deviation from the operating point.\n\n" + "\n".join(md) + "\n")
    return table
