"""`dfid paper --quick` end to end."""

import pandas as pd

from dfid_fmi.cli import main


def test_paper_quick_end_to_end(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--quick", "--out", str(out)]) == 0
    table = pd.read_csv(out / "results.csv")
    cases = set(table["case"].astype(str))
    assert cases == {"1", "2", "3", "2 + slices", "3 + slices"}
    assert set(table["plant"]) == {"nonlinear", "linear"}
    assert set(table["target"]) == {"paper-like", "broadband"}
    assert {"pt-fxlms", "inverse-fir", "inverse-frf"} <= set(table["method"])
    c1 = table[(table["case"].astype(str) == "1") & (table["plant"] == "nonlinear") & (table["target"] == "paper-like")]
    assert c1.set_index("method").loc["pt-fxlms", "paper_iterations"] == 9
    for name in ["results.md", "report.md", "figure5_model_quality.png"] + \
            [f"figure{n}_{t}.png" for n in (6, 7, 8, 9, 10) for t in ("paper-like", "broadband")]:
        assert (out / name).stat().st_size > 0, name
    report = (out / "report.md").read_text()
    assert "Quick run" in report and "differ from the paper" in report and "figure6_paper-like.png" in report
    assert "| case | plant | target | method |" in (out / "results.md").read_text()
