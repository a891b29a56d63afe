"""A parameter's declaration: type, shape, unit, bounds, doc and C type, in one record.

A parameter set is a frozen dataclass whose fields are declared with :func:`param`; the
declaration rides in the field's ``metadata`` (``dataclasses.fields(cls)[i].metadata
["spec"]``), so the Python type stays the dataclass (attribute access, ``replace``,
equality) and everything else is derived from the one table: the validation with its
dotted messages (:mod:`paramspec.check`), the mapping loader (:mod:`paramspec.table`), the
docs' tables (:mod:`paramspec.markdown`) and, for the DSP kit's gains, the C structs and
enums (hil/dspkit/gains_c.py).

Why a module of our own and not pydantic v2 or msgspec: neither is a dependency today
(adding one for ~300 lines is a poor trade), both produce their own error texts (pydantic's
``1 validation error for ...`` blocks, msgspec's ``Expected `float`, got `str` - at
`$.Kp[0]```) where the project's one-line ``<dotted key> must be <what>, got <value>`` must
stay, and neither carries a C type, a C enum prefix or a per-axis pair as first-class
metadata; we would keep a side table anyway. ``plant/`` imports nothing of ``hil/``, so the
schema is a package of its own below both (tests/architecture/layering.py), standard
library only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["KINDS", "SHAPES", "Spec", "param", "spec_of", "specs"]

#: what a value is: a float, an int, a bool, one of ``choices``, free text, a mapping with
#: names as keys (passed on verbatim: python-can's keyword arguments)
KINDS = ("number", "integer", "flag", "choice", "text", "mapping")
#: scalar; pair = per axis (az, el), a scalar broadcast to both; list = a tuple of any length
SHAPES = ("scalar", "pair", "list")
#: non-finite numbers: refused with "must be finite"; refused by the bound's phrase
#: ("> 0 and finite", for fields where inf is a value the bound's side could mean);
#: allowed ("> 0 (inf allowed)": an unlimited motor, no end stop)
INF_RULES = ("refuse", "bound", "allow")


@dataclass(frozen=True)
class Spec:
    """One parameter's declaration.

    Attributes
    ----------
    kind, shape : see :data:`KINDS`, :data:`SHAPES`.
    unit : SI unit as written in the docs ("N·m", "1/s"); "" for none.
    doc : one line for the docs' table.
    low, high : bounds (None: none); ``low_strict`` / ``high_strict``: > / < rather than >= / <=.
    inf : :data:`INF_RULES`.
    optional : None is a value (``none_doc`` says what it means).
    choices : the values of a ``choice``.
    min_len : least length of a ``list``.
    hint : said in parentheses after the bound in a message ("0 = ideal"); for a
        ``mapping``, what it maps ("can.Bus keyword arguments").
    c_type : the member's C type in the kit's structs ("real" = dspkit_real_t,
        "uint8_t", ...), None when the kit has no such member.
    c_enum : for a ``choice``: the C enum prefix (``DSPKIT_SW`` gives DSPKIT_SW_SAT = index).
    c_none : the C value that stands for None ("INFINITY": no limit).
    c_len : for a ``list``: the C array's length (a macro name or a number); longer
        lists are refused when the C is generated, not in Python.
    """

    kind: str = "number"
    shape: str = "scalar"
    unit: str = ""
    doc: str = ""
    low: float | None = None
    low_strict: bool = False
    high: float | None = None
    high_strict: bool = False
    inf: str = "refuse"
    optional: bool = False
    none_doc: str = ""
    choices: tuple[str, ...] = ()
    min_len: int = 0
    hint: str = ""
    c_type: str | None = None
    c_enum: str = ""
    c_none: str = ""
    c_len: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS or self.shape not in SHAPES or self.inf not in INF_RULES:
            raise TypeError(f"Spec: kind {self.kind!r}, shape {self.shape!r}, inf "
                            f"{self.inf!r}: expected one of {KINDS}, {SHAPES}, {INF_RULES}")
        if (self.kind == "choice") != bool(self.choices):
            raise TypeError("Spec: a choice needs choices, and only a choice has them")

    def bound_text(self) -> str:
        """The bound as the messages and the docs say it: "> 0", "in (0, 1]", ">= 0 and
        finite", "an integer in 0..48"; "" for none."""
        lo, hi = self.low, self.high
        if self.kind == "integer":
            if lo is not None and hi is not None:
                return f"an integer in {lo:g}..{hi:g}"
            if lo is not None:
                return f"an integer {'>' if self.low_strict else '>='} {lo:g}"
            return "an integer"
        if lo is not None and hi is not None:
            text = (f"in {'(' if self.low_strict else '['}{_num(lo)}, {_num(hi)}"
                    f"{')' if self.high_strict else ']'}")
        elif lo is not None:
            text = f"{'>' if self.low_strict else '>='} {_num(lo)}"
        elif hi is not None:
            text = f"{'<' if self.high_strict else '<='} {_num(hi)}"
        else:
            return ""
        if self.inf == "bound" and hi is None:  # a range's high bound says it already
            text += " and finite"
        elif self.inf == "allow" and lo is not None and hi is None:
            text += " (inf allowed)"
        return text


def _num(x: float) -> str:
    return "pi" if x == math.pi else "-pi" if x == -math.pi else f"{x:g}"


def param(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING,
          **spec: Any) -> Any:
    """A dataclass field declared by a :class:`Spec` (keywords), with its default or
    ``default_factory`` (neither: required). A list default is kept as a tuple (frozen)."""
    s = Spec(**spec)
    if isinstance(default, list):
        default = tuple(default)
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={"spec": s})


def spec_of(f: dataclasses.Field[Any]) -> Spec | None:
    """The declaration of field ``f``, or None (a field of a nested set, a plain field)."""
    return f.metadata.get("spec")


def specs(cls: Any) -> dict[str, Spec]:
    """Name -> declaration of every declared field of dataclass ``cls``, in order."""
    out = {}
    for f in dataclasses.fields(cls):
        s = spec_of(f)
        if s is not None:
            out[f.name] = s
    return out
