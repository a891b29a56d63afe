"""The docs' table of a declared parameter set, generated from its declarations.

One row per parameter: the dotted key, its default, what is allowed (shape, bound,
choices, what None means), the unit and the doc line. tests/test_docs_parameters.py holds
the tables in the docs equal to these (a table that disagrees with a schema fails).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

from .check import show
from .spec import Spec
from .table import Row, rows

__all__ = ["allowed_text", "default_text", "markdown_table"]

HEADER = ("| key | default | allowed | unit | meaning |", "|---|---|---|---|---|")


def default_text(v: Any) -> str:
    """A default as the table shows it."""
    if v is dataclasses.MISSING:
        return "required"
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return "[" + ", ".join(default_text(x) for x in v) + "]"
    if isinstance(v, str):
        return v
    return show(v)


def allowed_text(s: Spec) -> str:
    """What a value may be, in words: "(az, el) > 0, or none (unlimited)"."""
    if s.kind == "choice":
        text = " \\| ".join(s.choices)
    elif s.kind == "flag":
        text = "true \\| false"
    elif s.kind == "mapping":
        return f"a mapping of {s.hint}" if s.hint else "a mapping"
    else:
        text = s.bound_text() or ("a number" if s.kind == "number" else s.kind)
    if s.hint:
        text += f" ({s.hint})"
    if s.shape == "pair":
        text = f"(az, el) {text}"
    elif s.shape == "list":
        if s.min_len > 1:
            text = f"list of at least {s.min_len}, each {text}"
        else:
            text = f"{'non-empty ' if s.min_len else ''}list, each {text}"
    if s.optional:
        text += f", or none ({s.none_doc})" if s.none_doc else ", or none"
    return text


def _cell(text: str) -> str:
    return text.replace("|", "\\|") if "\\|" not in text else text


def markdown_table(cls: type, prefix: str = "", base: Any = None,
                   extra: Iterable[Row] = ()) -> str:
    """The markdown table of ``cls``'s parameters (keys under ``prefix``)."""
    lines = list(HEADER)
    for r in [*rows(cls, prefix, base), *extra]:
        lines.append(f"| `{r.key}` | {_cell(default_text(r.default))} | "
                     f"{allowed_text(r.spec)} | {_cell(r.spec.unit)} | {_cell(r.spec.doc)} |")
    return "\n".join(lines) + "\n"
