"""Docstrings in ``src/`` say what and why; measured figures and history live in benchmark results.

A docstring that quotes "−41.6 dB measured on the friction carriage" or "4 tests instead of 5" is
stale after the next benchmark run. The figures belong in ``benchmarks/results/*.md``, which the
benchmarks write; a docstring may point there.

The rule, per **sentence** of every module, class, function and method docstring under
``src/dfid_fmi`` (and of every block of consecutive ``#`` comment lines):

- A sentence ends at ``.``/``!``/``?`` followed by a space and a capital letter, ``(`` or a
  backtick, at a blank line, and where a line begins a numpydoc item (``name : type``), a section
  underline (``-----``) or a list item (``1.``, ``-``, ``*``). Text inside backticks (````code````,
  ``:role:`x```) is not read: a format example such as ````"y reached 0.1 at t = 3.2 s"```` is fine.
- **A figure** is a number (optionally signed, with a range ``6–37``/``4/3``/``3 to 7``) followed by a
  unit: ``dB``, ``%``, ``×``/``x``, ``Hz``, ``kHz``, ``ms``, ``µs`` (with or without a space) or, after
  a space, ``s``, ``min``, ``h``, ``seconds``, ``minutes``, ``tests``, ``runs``, ``iterations``,
  ``cores``.
- **A word of measurement or history**: ``measured`` (not ``is/are measured``, not ``measured
  from``: a sign convention), ``took``, ``takes``, ``reached``, ``was``, ``were``, ``gave``, ``got``,
  ``used to``, ``down from``, ``up from``, ``cost``/``costs``, ``before the``,
  ``faster``, ``slower``, ``speed-up``, ``on this machine``, ``in our runs``, ``on N cores``, or
  ``gives`` with a ``dB`` figure after it in the sentence.
- **A default is not a figure**: a parenthesis opening with ``default`` (``(default 200 000: 200 s at
  1 kHz)``), ``default X`` and ``X by default`` are blanked before the sentence is read.
- A sentence is flagged when it holds a figure **and** such a word, or when ``instead of`` stands
  right next to a number (``4 tests instead of 5``, ``in 50 instead of 120``, ``instead of 3``);
  ``instead of`` elsewhere (``(50 % overlap) instead of the smoothed cross products``) describes a
  design, not its history, and passes.

Parameter defaults and units (``threshold_db : float, default −40 dB``, ``duration_s : float
Length [s] (default 20 s)``) carry no word of measurement and pass.
"""

from __future__ import annotations

import ast
import io
import re
import textwrap
import tokenize
from pathlib import Path

import dfid_fmi

SRC = Path(dfid_fmi.__file__).resolve().parent

_NUM = r"(?<![\w.])[-−+~≈]?\d+(?:[.,]\d+)?(?:\s*(?:[-–/]|to)\s*[-−]?\d+(?:[.,]\d+)?)?"
_UNIT = (r"(?:\s*(?:dB|%|×|x|kHz|Hz|ms|µs)|\s+(?:s|min|h|seconds?|minutes?|tests?|runs?|"
         r"iterations?|cores?))(?![\w])")
FIGURE = re.compile(_NUM + _UNIT)
HISTORY = re.compile(
    r"(?<!\bis )(?<!\bare )\bmeasured\b(?! from)|\b(?:took|takes|reached|was|were|gave|got|used to|"
    r"down from|up from|costs?|before the|faster|slower|speed-?up|on this machine|"
    r"in our runs|on \d+ cores?)\b|\bgives\b.*?\d\s*dB", re.I)
INSTEAD = re.compile(_NUM + r"(?:" + _UNIT + r")?\s+instead of\b|\binstead of\s+" + _NUM, re.I)
_DEFAULT = re.compile(r"\(default\b[^()]*\)|\bdefault:?\s+" + _NUM + r"(?:" + _UNIT + r")?|"
                      + _NUM + r"(?:" + _UNIT + r")?\s+by default", re.I)
_LITERAL = re.compile(r"``.*?``|`[^`]*`", re.S)
_ITEM = re.compile(r"^(?:\w[\w, *]*\s:(?:\s|$)|-{3,}\s*$|=+\s*$|(?:\d+\.|[-*•])\s)")
_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z(`])")


def _chunks(lines: list[tuple[int, str]]):
    """(first line, last line, text) of each run of lines that no blank line, item or heading splits."""
    run: list[tuple[int, str]] = []
    for number, line in lines + [(0, "")]:
        stripped = line.strip()
        if run and (not stripped or _ITEM.match(stripped)):
            yield run
            run = []
        if stripped:
            run.append((number, stripped))


def _sentences(lines: list[tuple[int, str]]):
    """(first line, last line, sentence read, sentence) for every sentence, literals and defaults blanked."""
    for run in _chunks(lines):
        joined, starts = "", []
        for number, line in run:
            starts.append((len(joined), number))
            joined += line + " "
        clean = _LITERAL.sub(lambda m: " " * len(m.group(0)), joined)
        clean = _DEFAULT.sub(lambda m: " " * len(m.group(0)), clean)
        pos = 0
        for end in [m for m in _END.finditer(clean)] + [None]:
            stop = end.start() if end else len(clean)
            first = max(n for off, n in starts if off <= pos)
            last = max(n for off, n in starts if off < max(stop, pos + 1))
            yield first, last, clean[pos:stop], joined[pos:stop].strip()
            pos = end.end() if end else stop


def flagged(text: str, first_line: int = 1) -> list[tuple[int, int, str]]:
    """The sentences of ``text`` (a docstring or a comment block) that quote a measured figure."""
    lines = [(first_line + i, line) for i, line in enumerate(text.splitlines())]
    found = []
    for first, last, clean, raw in _sentences(lines):
        if (FIGURE.search(clean) and HISTORY.search(clean)) or INSTEAD.search(clean):
            found.append((first, last, raw))
    return found


def _docstrings(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                yield body[0].value.lineno, body[0].value.value


def _comment_blocks(source: str):
    """(first line, text) of each run of consecutive ``#``/``#:`` comment lines; a comment after code is
    a block of its own."""
    block: list[tuple[int, str, bool]] = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type != tokenize.COMMENT:
            continue
        line = tok.start[0]
        alone = tok.line.strip().startswith("#")
        if block and (line != block[-1][0] + 1 or not alone or not block[-1][2]):
            yield block[0][0], "\n".join(t for _, t, _ in block)
            block = []
        block.append((line, tok.string.lstrip("#").lstrip(":").strip(), alone))
    if block:
        yield block[0][0], "\n".join(t for _, t, _ in block)


def figures_in(pkg_dir: Path, comments: bool = False) -> list[str]:
    """``file:first-last: sentence`` for every flagged docstring (or comment) sentence under ``pkg_dir``."""
    found = []
    for path in sorted(pkg_dir.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        texts = _comment_blocks(source) if comments else _docstrings(ast.parse(source))
        for first_line, text in texts:
            for first, last, sentence in flagged(text, first_line):
                span = f"{first}" if first == last else f"{first}-{last}"
                found.append(f"{path.relative_to(pkg_dir.parent)}:{span}: {sentence[:160]}")
    return found


def test_no_measured_figure_or_history_in_docstrings():
    found = figures_in(SRC)
    assert not found, ("docstrings quoting measured figures or history (say what and why; the figure "
                       "belongs in benchmarks/results/):\n" + "\n".join(found))


def test_no_measured_figure_or_history_in_comments():
    found = figures_in(SRC, comments=True)
    assert not found, "comments quoting measured figures or history:\n" + "\n".join(found)


# ---------------------------------------------------------------------------------------------------
# the rule can fail, and lets defaults and units pass

def test_measured_results_and_history_are_flagged():
    bad = [
        "Measured on the zoo's friction carriage: −41.6 dB implicit, −27.5 dB explicit.",
        "The whole fit now takes 5.7 s.",
        "asym-damper 4/3 tests instead of 6/4.",
        "bump-stop paper-like 4 instead of 3; see README.",
        "10 iterations reach what 30 did, in 50 instead of 120 FFT round trips.",
        "285 s on 2 cores; 827 s before the block Levinson solve.",
        "Its first test was −5.7 dB against the secant stage's.",
        "The suite took 421 s.",
        "Each test costs 3–7 s on the 2x2 beam.",
        "The fit gives an error 6 dB lower.",
        "Measured\non the zoo: 82 tests over the 18 cells.",                 # wrapped over two lines
    ]
    for text in bad:
        assert flagged(text), text


def test_defaults_units_and_descriptions_pass():
    good = textwrap.dedent("""\
        Run the iteration until the error is below the threshold.

        Parameters
        ----------
        threshold_db : float
            Stop when the error is below this (default −40 dB).
        duration_s : float
            Length of each target [s] (default 20 s; 20 000 rows at 1 ms).
        seed : int
            The same seed gives the same drives.
        x : ndarray
            Displacement [m], measured from the static ride height; the natural frequency is 11.3 Hz.
        overlap : float
            Overlap of the Welch segments (default 50 %).
        message : str
            ``"y reached 0.131 at t = 3.2 s (limits -0.12 .. 0.12)"`` for the first violation.
        fallback : str
            The warning makes the offset visible instead of silent.
        block_fft : int
            Welch segments (50 % overlap) instead of the smoothed full-record cross products.
        max_samples : int
            No model stage above this (default 200 000: 200 s at 1 kHz): its free run costs O(K·Q).
        pilot : float
            Each burst rescaled by the response RMS it measured (−12 dB by default).

        Returns None instead of raising.
        """)
    assert flagged(good) == []


def test_the_scan_reads_docstrings_and_comments_of_a_package(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""Fine."""\n')
    (pkg / "m.py").write_text(textwrap.dedent('''\
        """Module.

        Measured on the bench: 82 tests
        over 18 cells.
        """


        def f(x):
            """What f does (default 3 s)."""
            # the blocked solve took 2.3 s
            # on the zoo
            return x  # 4 tests instead of 5


        class C:
            def g(self):
                """Before the fix it was −12 dB."""
        '''))
    assert figures_in(pkg) == ["pkg/m.py:3-4: Measured on the bench: 82 tests over 18 cells.",
                               "pkg/m.py:17: Before the fix it was −12 dB."]
    assert figures_in(pkg, comments=True) == ["pkg/m.py:10-11: the blocked solve took 2.3 s on the zoo",
                                              "pkg/m.py:12: 4 tests instead of 5"]
