"""Plain-text tables and notes sized from their content, for the CLI and the notebooks.

Every column is as wide as its widest cell (the header included); notes are
wrapped to :data:`WIDTH` characters, so a table printed in a terminal or a
notebook output (about 120 characters wide in JupyterLab's default layout)
neither overruns its columns nor wraps in the middle of a number.
"""
from __future__ import annotations

import textwrap
from typing import Any, Sequence

WIDTH = 100          # notes are wrapped to this many characters
GAP = "  "           # between columns


def format_table(header: Sequence[str], rows: Sequence[Sequence[Any]], align: str | None = None) -> list[str]:
    """``rows`` under ``header``, one line each, every column sized from its content.

    ``align`` has one character per column, ``<`` (left) or ``>`` (right); by
    default the first column is left-aligned and the others right-aligned. Cells
    are shown with ``str``; a row shorter than the header is padded with blanks.
    Trailing blanks are dropped.
    """
    n = len(header)
    align = align or "<" + ">" * (n - 1)
    if len(align) != n:
        raise ValueError(f"align has {len(align)} characters for {n} columns")
    cells = [[str(c) for c in header]] + [[str(c) for c in row] + [""] * (n - len(row)) for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(n)]
    lines = []
    for r in cells:
        parts = [f"{c:{a}{w}}" for c, a, w in zip(r, align, widths)]
        lines.append(GAP.join(parts).rstrip())
    return lines


def note(text: str, indent: str = "") -> list[str]:
    """``text`` wrapped to :data:`WIDTH` characters, continuation lines indented by two more spaces."""
    return textwrap.wrap(text, WIDTH, initial_indent=indent, subsequent_indent=indent + "  ",
                         break_long_words=False, break_on_hyphens=False)
