"""Reading a feature map's source without running it: a label for each of its terms.

A map returns a list of ``m`` floats; plots of its fitted ``W`` need a name per
column. :func:`term_labels` takes them from the map itself, by parsing (never
executing) its source: the list literal of ``m`` elements it builds, each
element's end-of-line comment (a leading term number such as ``1``, ``#3:`` or
``(4)`` is dropped, since maps number their terms from 0 or from 1), or else the
element's own expression. The label starts with the term's index.
"""
from __future__ import annotations

import ast
import io
import re
import tokenize

LABEL_CHARS = 34
_LEADING_NUMBER = re.compile(r"^\(?\[?(?:term\s*)?\d+\]?\)?[:.)\-]?\s+", re.IGNORECASE)


def _comments(source: str) -> dict[int, str]:
    """Line number -> the text of the comment on that line."""
    out = {}
    try:
        for tok in tokenize.generate_tokens(io.StringIO(source).readline):
            if tok.type == tokenize.COMMENT:
                out[tok.start[0]] = tok.string.lstrip("#").strip()
    except (tokenize.TokenError, IndentationError, SyntaxError):
        pass
    return out


def _short(text: str, limit: int = LABEL_CHARS) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 1] + "…"


def term_labels(source: str | None, m: int) -> list[str]:
    """``m`` labels, ``"<i>: <what>"``, for the terms of the map ``source`` (see the module docstring).

    ``source`` None (the raw observation) or a map with no list literal of ``m``
    elements gives ``"term <i>"``.
    """
    fallback = [f"term {i}" for i in range(m)]
    if not source:
        return fallback
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return fallback
    lists = [node for node in ast.walk(tree) if isinstance(node, ast.List) and len(node.elts) == m]
    if not lists:
        return fallback
    elements = lists[-1].elts            # the last one written: the list the map returns, as a rule
    comments = _comments(source)
    labels = []
    for i, element in enumerate(elements):
        comment = comments.get(element.end_lineno) if element.end_lineno == element.lineno else (
            comments.get(element.lineno) or comments.get(element.end_lineno))
        text = _LEADING_NUMBER.sub("", comment) if comment else (ast.get_source_segment(source, element) or "")
        labels.append(f"{i}: {_short(text)}" if text else f"term {i}")
    return labels
