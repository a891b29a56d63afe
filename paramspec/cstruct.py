"""A C struct declared beside a parameter set: which declared fields it carries, in which
order, and the members derived from them (a constant the Python computes once, such as
1/Γ, that the C takes ready-made).

Only the table lives here; the DSP kit writes the C from it (hil/dspkit/gains_c.py), so a
declared field with a ``c_type`` is one line of a struct without a second declaration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["CStruct", "Derived", "Nested"]


@dataclass(frozen=True)
class Derived:
    """A member computed from the set (and the controller it built): ``value(gains, ctrl)``.

    ``shape`` is "scalar" or "pair" (a ``[2]`` array); ``c_type`` as in Spec."""

    name: str
    c_type: str
    value: Callable[[Any, Any], Any]
    doc: str
    shape: str = "scalar"


@dataclass(frozen=True)
class Nested:
    """A member that is the struct of another set (the sliding-mode part of every SMC)."""

    name: str
    of: type


@dataclass(frozen=True)
class CStruct:
    """``typedef struct { ... } name;``: members are declared field names, :class:`Derived`
    or :class:`Nested`, in the struct's order."""

    name: str
    doc: str
    members: tuple[str | Derived | Nested, ...]
