"""Text for the reports: values for Markdown and HTML table cells, and HTML escaping (shared by the pages of
:mod:`dfid_fmi.report` and the captions of :mod:`dfid_fmi.report_figures`)."""

from __future__ import annotations

import math


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        return f"{v:.4g}" if abs(v) < 1e-3 and v != 0 else f"{v:.2f}".rstrip("0").rstrip(".") if abs(v) < 1e6 else f"{v:.4g}"
    return str(v).replace("|", "\\|")


def _cell(v):
    """A nested value (list, dict) as short text for a table cell; scalars as they are."""
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt(x) if isinstance(x, float) else _cell(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) if isinstance(x, float) else str(_cell(x)) for x in v) + "]"
    return v


def _esc(v) -> str:
    import html

    return html.escape(str(v), quote=True)
