"""Report helpers: Markdown tables without extra dependencies."""

from __future__ import annotations

import math

__all__ = ["markdown_table"]


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        return f"{v:.4g}" if abs(v) < 1e-3 and v != 0 else f"{v:.2f}".rstrip("0").rstrip(".") if abs(v) < 1e6 else f"{v:.4g}"
    return str(v).replace("|", "\\|")


def markdown_table(df, index: bool = False, headers=None, formatter=None) -> str:
    """A pandas DataFrame as a GitHub Markdown table (numbers right-aligned)."""
    import pandas as pd

    data = df.reset_index() if index else df
    heads = list(headers) if headers is not None else [str(c) for c in data.columns]
    fmt = formatter or _fmt
    rows = [[fmt(v) for v in rec] for rec in data.itertuples(index=False, name=None)]
    align = ["---:" if pd.api.types.is_numeric_dtype(data[c]) else "---" for c in data.columns]
    lines = ["| " + " | ".join(heads) + " |", "|" + "|".join(align) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"
