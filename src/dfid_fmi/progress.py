"""A progress line for a computation that turns out slow: said after a few seconds, not before.

``with slow_step("lure-model: fitting the Lur'e model to 3 record(s)", enabled=progress): ...``
prints nothing when the block ends within :data:`FIRST_S`; otherwise one line on stderr at
:data:`FIRST_S` (and again every :data:`EVERY_S`), and a closing line with the time it took, so a
user watching the command knows it is working and on what.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

__all__ = ["slow_step", "say", "FIRST_S", "EVERY_S", "LINE_CHARS"]

#: longest line a message is printed as; a longer one is broken after its clauses ("; ", ": ")
LINE_CHARS = 150

#: seconds after which a still-running step is said
FIRST_S = 5.0
#: seconds between the repeated lines of a long step
EVERY_S = 30.0


@contextlib.contextmanager
def slow_step(label: str, *, enabled: bool = True, first_s: float = FIRST_S, every_s: float = EVERY_S):
    """Say ``label`` on stderr if the block is still running after ``first_s`` (see the module docstring)."""
    if not enabled:
        yield
        return
    t0 = time.perf_counter()
    said = threading.Event()
    done = threading.Event()

    def tick():
        wait = first_s
        while not done.wait(wait):
            print(f"{label} ... ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
            said.set()
            wait = every_s

    thread = threading.Thread(target=tick, daemon=True, name="dfid-slow-step")
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join(timeout=1.0)
        if said.is_set():
            print(f"{label}: done in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)


def say(text: str, *, file=None, indent: str = "  ") -> None:
    """Print a long message on stderr as lines of at most :data:`LINE_CHARS`, broken after a clause.

    The message is cut after "; ", ": " or ", " (so a phrase stays on one line), the continuation
    lines indented; a clause longer than a line is broken between words.
    """
    import re

    out = sys.stderr if file is None else file
    pieces = []
    for clause in re.split(r"(?<=[;:,]) ", " ".join(str(text).split())):
        while len(indent) + len(clause) > LINE_CHARS:          # a clause longer than a line: between words
            cut = clause.rfind(" ", 0, LINE_CHARS - len(indent))
            if cut <= 0:
                break
            pieces.append(clause[:cut])
            clause = clause[cut + 1:]
        pieces.append(clause)
    lines, line = [], ""
    for piece in pieces:
        if line and len(line) + 1 + len(piece) > LINE_CHARS:
            lines.append(line)
            line = indent + piece
        else:
            line = f"{line} {piece}" if line else piece
    if line:
        lines.append(line)
    print("\n".join(lines), file=out, flush=True)
