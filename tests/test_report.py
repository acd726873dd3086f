"""`dfid report`: the HTML page of a run and of a campaign, its figures and links, and the page as a
person sees it (rendered in headless Chromium where it is installed)."""

import contextlib
import html
import io
import json
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from dfid_fmi.campaign import run_campaign
from dfid_fmi.cli import main
from dfid_fmi.io import write_timeseries_csv
from dfid_fmi.report import _acceptance_parts, _Run, write_html_report
from dfid_fmi.targets import filtered_noise_target

pytestmark = pytest.mark.slow        # every test here plays runs, campaigns or subprocesses for seconds

CAMPAIGN = """
[campaign]
name = "report-test"
max_iter = 6

[plants.nonlinear]
fmu = "suspension"
inputs = ["F"]
outputs = ["y"]
limits = { amplitude = 6000.0, rms = 2000.0 }

[targets.t]
preset = "paper-like"
duration_s = 3.0
seed = 1

[identification]
method = "h1"
rms = 2500.0
duration_s = 6.0
n_taps = 600
nperseg = 2048

[methods.pt]
law = "pt-fxlms"
step = 1.0

[methods.frf]
law = "inverse-frf"
step = 0.8
"""

#: the figures a run page holds once: by data-kind; per channel ones get "-<channel>"
RUN_KINDS = ("nee", "metrics", "model")
OUTPUT_KINDS = ("time", "psd")
INPUT_KINDS = ("drive",)


@pytest.fixture(scope="module")
def run_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report_run")
    d = filtered_noise_target(4.0, 0.001, cutoff_hz=4.0, rms=0.01, seed=5)
    target = write_timeseries_csv(folder / "target.csv", np.arange(len(d)) * 0.001, d, ["y"])
    out = folder / "run"
    assert main(["run", "--fmu", "suspension", "--input", "F", "--output", "y", "--target", str(target),
                 "--method", "inverse-frf", "--max-iter", "10", "--out", str(out)]) == 0
    return out, write_html_report(out)


@pytest.fixture(scope="module")
def campaign_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report_campaign")
    (folder / "c.toml").write_text(CAMPAIGN)
    out = folder / "out"
    df = run_campaign(folder / "c.toml", out, workers=2, progress=False)
    assert (df["status"] != "failed").all(), df["error"].tolist()
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        page = write_html_report(out, progress=True)
    return out, page, err.getvalue()


def _kinds(text):
    return re.findall(r"<figure data-kind='([^']*)'><img [^>]*src='data:image/png;base64,", text)


@pytest.mark.slow
def test_run_report_has_one_figure_per_kind(run_report):
    folder, page = run_report
    text = page.read_text()
    kinds = _kinds(text)
    assert len(kinds) == len(set(kinds)), kinds
    expected = {*RUN_KINDS, *(f"{k}-y" for k in OUTPUT_KINDS), *(f"{k}-F" for k in INPUT_KINDS)}
    assert set(kinds) == expected
    log = pd.read_csv(folder / "log.csv")
    # the iteration table: one row per test, in a horizontally scrollable div
    table = text.split("id='iterations'", 1)[1]
    assert table.count("<tr") == len(log) + 1 and "<div class='scroll tall'><table>" in table
    # titles name plant, target and method; no remote resource
    assert "plant Suspension.fmu · target target.csv · method inverse-frf" in html.unescape(text)
    assert not re.search(r"""(src|href)=['"]https?:""", text)


def test_every_log_metric_is_drawn_and_acceptance_is_a_table(run_report):
    folder, _ = run_report
    run = _Run(folder)
    log = pd.read_csv(folder / "log.csv")
    found = {f"{name}[{c}]" for name, chans in run.metrics().items() for c in chans}
    assert found == {c for c in log.columns if re.fullmatch(r"\w+\[[^\]]+\]", c)}
    assert {"rms_error_pct", "damage_ratio", "drive_rms", "drive_peak"} <= set(run.metrics())
    # a column added later (here: a made-up one) is picked up by its name[channel] pattern
    run.log["new_metric[y]"] = np.arange(len(run.log))
    assert run.metrics()["new_metric"] == ["y"]
    assert run.psd_tolerance_db() == 1.5
    # the acceptance record as spec.execute writes it
    run.summary = {"acceptance": {"rule": "psd_db<=2,rms_pct<=5", "mode": "instead", "accepted": False,
                                  "binding": "rms_pct<=5 on y (6.1)",
                                  "criteria": {"psd_db<=2": {"y": {"value": 1.2, "accepted": True}},
                                               "rms_pct<=5": {"y": {"value": 6.1, "accepted": False}}}}}
    assert run.psd_tolerance_db() == 2.0
    parts = "".join(_acceptance_parts(run.summary["acceptance"]))
    assert "<h2>Acceptance</h2>" in parts and "rms_pct&lt;=5" in parts and "not accepted" in parts
    assert parts.count("<tr") == 3                      # header + one row per criterion and channel


@pytest.mark.slow
def test_campaign_report_links_every_case(campaign_report):
    folder, page, _ = campaign_report
    text = page.read_text()
    res = pd.read_csv(folder / "results.csv")
    assert "Iterations to threshold (method × plant" in text and "data:image/png;base64," in text
    links = re.findall(r"<a href='([^']+)'>([^<]+)</a>", text)
    by_case = {html.unescape(name): html.unescape(href) for href, name in links}
    assert set(by_case) >= set(res["case"])
    for _, row in res.iterrows():
        href = by_case[row["case"]]
        assert href == f"{row['folder']}/report.html"
        case_page = (page.parent / href)
        assert case_page.is_file()
        case_text = case_page.read_text()
        assert "href='../../report.html'" in case_text     # and back
        assert {f"{k}" for k in RUN_KINDS} <= set(_kinds(case_text))
        assert f"method {row['method']} ({row['law']})" in html.unescape(case_text)
    assert "campaign-nee" in _kinds(text)


# --------------------------------------------------------------------------- as a person sees it

_CHECK = """<script>
window.addEventListener('load', function () {
  var imgs = Array.from(document.images);
  var vw = document.documentElement.clientWidth, over = [];
  function wide(el) { return el.scrollWidth > el.clientWidth + 1; }
  if (document.documentElement.scrollWidth > vw + 1) over.push('html');
  if (wide(document.body)) over.push('body');
  document.querySelectorAll('body *').forEach(function (el) {
    if (el.closest('.scroll') || el.closest('script')) return;     // wide tables scroll inside their div
    if (wide(el) || el.getBoundingClientRect().right > vw + 1) over.push(el.tagName + '.' + el.className);
  });
  document.body.setAttribute('data-check', JSON.stringify({
    images: imgs.length, loaded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
    overflow: over.slice(0, 10)}));
});
</script>"""

_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _render(chromium, page, tmp_path, width, screenshot=None):
    """Load ``page`` (plus a checking script) in headless Chromium; the script's findings from the DOM."""
    probe = page.with_name(page.stem + ".probe.html")
    probe.write_text(page.read_text().replace("</body>", _CHECK + "</body>"))
    base = [chromium, *_FLAGS, f"--user-data-dir={tmp_path / f'profile{width}'}",
            f"--window-size={width},4000", "--virtual-time-budget=5000"]
    try:
        dom = subprocess.run(base + ["--dump-dom", probe.as_uri()], capture_output=True, text=True,
                             timeout=120).stdout
        if screenshot:
            subprocess.run(base + ["--hide-scrollbars", f"--screenshot={screenshot}", probe.as_uri()],
                           capture_output=True, timeout=120)
    finally:
        probe.unlink()
    m = re.search(r'data-check="([^"]*)"', dom)
    assert m, "the page's checking script did not run:\n" + dom[:2000]
    return json.loads(html.unescape(m.group(1)))


@pytest.mark.slow
def test_report_renders_in_chromium(run_report, campaign_report, tmp_path):
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("chromium not installed (Debian package `chromium`): the report rendering check is skipped")
    for page, width in ((run_report[1], 1280), (run_report[1], 720), (campaign_report[1], 1280)):
        n = len(_kinds(page.read_text()))
        shot = tmp_path / f"{page.parent.name}_{width}.png"
        got = _render(chromium, page, tmp_path, width, screenshot=shot if width == 1280 else None)
        assert got["images"] == n and got["loaded"] == n, (page, width, got)
        assert got["overflow"] == [], (page, width, got)
        if width == 1280:
            assert shot.is_file() and shot.stat().st_size > 10_000


def test_campaign_report_shows_progress_per_case(campaign_report):
    folder, page, err = campaign_report
    res = pd.read_csv(folder / "results.csv")
    lines = [line for line in err.splitlines() if line.startswith("report: case ")]
    assert len(lines) == len(res), err
    for i, (line, case) in enumerate(zip(lines, res["case"]), start=1):
        assert line.startswith(f"report: case {i}/{len(res)} {case}: ") and line.endswith(" s)"), line
        assert str(folder / res["folder"][i - 1] / "report.html") in line
    assert re.search(rf"report: {len(res)} case page\(s\) and the campaign page in [0-9.]+ s", err), err
