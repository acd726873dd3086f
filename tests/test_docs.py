"""The README as a front door and the documentation site's structure.

CI builds the site itself (`mkdocs build --strict` in `.ci/run`); these checks need no MkDocs.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MKDOCS = ROOT / "mkdocs.yml"
DOCS = ROOT / "docs"

_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_EXTERNAL = ("http://", "https://", "mailto:", "#")


def _code_free(text: str) -> str:
    """The text without fenced code blocks and inline code spans (links there are not links)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def _nav_paths() -> list[str]:
    """The page paths in mkdocs.yml's nav (`- Title: page.md` or `- page.md` lines)."""
    lines = MKDOCS.read_text(encoding="utf-8").splitlines()
    start = lines.index("nav:")
    paths = []
    for line in lines[start + 1:]:
        if line and not line.startswith(" "):
            break
        m = re.match(r"\s*-\s*(?:[^:]+:\s*)?([^\s:]+\.md)\s*$", line)
        if m:
            paths.append(m.group(1))
    return paths


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= 250, f"README.md has {n} lines; the front door stays at 250 or fewer (details go to docs/)"


def test_readme_relative_links_exist():
    links = _LINK.findall(_code_free(README.read_text(encoding="utf-8")))
    relative = [link for link in links if not link.startswith(_EXTERNAL)]
    assert relative, "README.md links to no docs page"
    missing = [link for link in relative if not (ROOT / link.split("#", 1)[0]).exists()]
    assert not missing, f"README.md links to files that do not exist: {missing}"


def test_mkdocs_nav_entries_exist():
    paths = _nav_paths()
    assert "index.md" in paths and len(paths) > 10, paths
    missing = [p for p in paths if not (DOCS / p).is_file()]
    assert not missing, f"mkdocs.yml nav names pages that do not exist under docs/: {missing}"
    assert len(set(paths)) == len(paths), "a page appears twice in the nav"


def test_every_docs_page_is_in_the_nav():
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert pages - set(_nav_paths()) == set(), "pages under docs/ that the nav does not list"


def test_included_results_files_exist():
    for page in DOCS.rglob("*.md"):
        for path in re.findall(r'^--8<-- "([^"]+)"', page.read_text(encoding="utf-8"), flags=re.M):
            assert (ROOT / path).is_file(), f"{page.relative_to(ROOT)} includes a missing file {path}"


def test_the_readmes_set_up_and_suite_times_are_the_ones_bench_suite_wrote():
    """README.md quotes the times of its two set-up commands between markers that benchmarks/bench_suite.py
    rewrites from the run that wrote benchmarks/results/suite.md: the same commit, the same wall times."""
    text = README.read_text(encoding="utf-8")
    assert "<!-- bench_suite -->" in text and "<!-- /bench_suite -->" in text, "README.md lost its bench_suite markers"
    block = text.split("<!-- bench_suite -->", 1)[1].split("<!-- /bench_suite -->", 1)[0]
    suite = (ROOT / "benchmarks" / "results" / "suite.md").read_text(encoding="utf-8")
    commit = re.search(r"commit ([0-9a-f]{7,})", suite).group(1)
    assert f"commit {commit}" in block, (commit, block)
    walls = {row.split("|")[1].strip(): int(row.split("|")[3]) for row in suite.splitlines()
             if row.startswith("| ") and row.split("|")[3].strip().isdigit()}
    assert {"set-up", "whole suite"} <= set(walls), walls
    for wall in walls.values():
        minutes, seconds = divmod(wall, 60)
        assert (f"{minutes} min {seconds} s" if minutes else f"{seconds} s") in block, (wall, block)
