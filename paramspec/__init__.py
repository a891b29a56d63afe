"""Parameters declared once: a field table (type, shape, unit, bounds, doc, C type) from
which the validation, the loaders, the docs' tables and the DSP kit's C structs are
derived. Standard library only; below plant/, protocol/ and hil/ (spec.py says why a
module of our own)."""

from .check import (
    Pair,
    SpecError,
    check,
    choice,
    flag,
    from_text,
    integer,
    number,
    pair,
    show,
)
from .markdown import markdown_table
from .spec import Spec, param, spec_of, specs
from .table import Row, known_keys, nested_class, overlay, rows, validate

__all__ = ["Pair", "Row", "Spec", "SpecError", "check", "choice", "flag", "from_text",
           "integer", "known_keys", "markdown_table", "nested_class", "number", "overlay",
           "pair", "param", "rows", "show", "spec_of", "specs", "validate"]
