"""`dfid paper --quick` end to end: one quick run (about 20 s) shared by the module's tests."""

import re

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.cli import main
from dfid_fmi.experiments.paper import PAPER_FIGURES, family
from dfid_fmi.experiments.paper_report import mean_removed_offset_db

pytestmark = pytest.mark.slow        # every test here plays runs, campaigns or subprocesses for seconds

METHODS = ["pt-fxlms", "inverse-fir", "inverse-fir (LMS inverse)", "inverse-frf", "nonlinear-model"]
LABELS = ["2", "2 + slices", "3", "3 + slices"]
TARGETS = ["paper-like", "broadband"]


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--quick", "--out", str(out)]) == 0
    table = pd.read_csv(out / "results.csv", dtype={"case": str})
    return out, table, (out / "report.md").read_text()


def _row(table, case, plant, target, method):
    sel = table[(table.case == case) & (table.plant == plant) & (table.target == target) & (table.method == method)]
    assert len(sel) == 1, (case, plant, target, method)
    return sel.iloc[0]


@pytest.mark.slow
def test_table_holds_every_run_once(paper):
    _, table, _ = paper
    expected = [("1", "nonlinear", t, m) for t in TARGETS for m in METHODS]
    expected += [(c, "nonlinear", t, m) for t in TARGETS for c in LABELS for m in METHODS
                 if m != "inverse-fir (LMS inverse)"]
    expected += [("1", "linear", t, m) for t in TARGETS for m in METHODS]
    assert list(table[["case", "plant", "target", "method"]].itertuples(index=False, name=None)) == expected
    case1 = table.case == "1"
    assert table.loc[case1, ["nee_outside_before_db", "nee_outside_after_db"]].isna().all().all()
    assert np.isfinite(table.loc[~case1, ["nee_outside_before_db", "nee_outside_after_db"]].to_numpy()).all()
    # the paper's counts stand beside the paper-like target only, by method family
    for r in table.itertuples():
        paper_n = PAPER_FIGURES.get((r.case, r.plant, family(r.method))) if r.target == "paper-like" else None
        assert (np.isnan(r.paper_iterations) if paper_n is None else r.paper_iterations == paper_n), r


def test_iteration_counts_agree_with_the_nee(paper):
    _, table, _ = paper
    reached = table["iterations_to_-40dB"].str.isdigit()
    assert (table.loc[reached, "final_nee_db"] <= -40).all()
    assert (table.loc[~reached, "final_nee_db"] > -40).all()
    assert table.loc[~reached, "iterations_to_-40dB"].eq("not reached in 20").all()
    # the mean-removed NEE divides by less energy: always the stricter one
    assert (table["final_nee_dyn_db"] > table["final_nee_db"]).all()


def test_quick_run_reaches_the_threshold_where_the_study_does(paper):
    _, table, _ = paper
    for plant in ("nonlinear", "linear"):
        for method in ("pt-fxlms", "inverse-fir", "inverse-frf"):
            assert int(_row(table, "1", plant, "paper-like", method)["iterations_to_-40dB"]) <= 20
        # the NARX model of the cubic plant is exact: one or two tests suffice
        assert int(_row(table, "1", plant, "paper-like", "nonlinear-model")["iterations_to_-40dB"]) <= 2
    # cases 2 and 3 start near the converged drive: fewer iterations than from zero
    n1 = int(_row(table, "1", "nonlinear", "paper-like", "pt-fxlms")["iterations_to_-40dB"])
    assert int(_row(table, "2", "nonlinear", "paper-like", "pt-fxlms")["iterations_to_-40dB"]) < n1
    # without slices the perturbed run also improves the response outside the intervals
    r2 = _row(table, "2", "nonlinear", "paper-like", "inverse-frf")
    assert r2["nee_outside_after_db"] < r2["nee_outside_before_db"]


def test_report_prose_uses_the_computed_figures(paper):
    _, table, report = paper
    assert "Quick run" in report and "differ from the paper" in report and "figure6_paper-like.png" in report
    lo, hi = mean_removed_offset_db(table)
    assert f"is {lo:.0f}–{hi:.0f} dB stricter here" in report
    pt = _row(table, "1", "nonlinear", "paper-like", "pt-fxlms")["iterations_to_-40dB"]
    assert f"PT-Fx-LMS {pt} iterations (paper {PAPER_FIGURES[('1', 'nonlinear', 'pt-fxlms')]})" in report
    lin = _row(table, "1", "linear", "paper-like", "pt-fxlms")["iterations_to_-40dB"]
    assert f"**Linear plant**: PT-Fx-LMS {lin} (paper {PAPER_FIGURES[('1', 'linear', 'pt-fxlms')]})" in report
    # the step bound is measured offline on both models: 1.9 converges, 2.1 diverges
    for plant in ("nonlinear", "linear"):
        part = report.split(f"{plant} plant μₙ = 1.9", 1)[1].split(";")[0].split(".\n")[0]
        assert "(converges)" in part and "μₙ = 2.1" in part and part.rstrip(".").endswith("(diverges)"), part
    # the NARX fit quoted in the prose is the one measured on the identification record
    fit = float(re.search(r"NARX model NEE nonlinear (−?[0-9.]+) dB", report)[1].replace("−", "-"))
    assert f"NARX ({fit:.0f} dB fit".replace("-", "−") in report
    for typed in ("10–14 dB", "about 1 s", "needs 3–4", "20–40 dB below", "content to ~20 Hz"):
        assert typed not in report, typed


def test_files_and_results_markdown(paper):
    out, table, _ = paper
    for name in ["results.md", "report.md", "figure5_model_quality.png", "figure5_model_quality.md"] + \
            [f"figure{n}_{t}.png" for n in (6, 7, 8, 9, 10) for t in TARGETS]:
        assert (out / name).stat().st_size > 0, name
    md = (out / "results.md").read_text().splitlines()
    assert md[0].startswith("| case | plant | target | method | iterations to −40 dB | paper |")
    assert len(md) == 2 + len(table)
    assert md[2].startswith(f"| 1 | nonlinear | paper-like | pt-fxlms | {table['iterations_to_-40dB'][0]} | 9 |")
