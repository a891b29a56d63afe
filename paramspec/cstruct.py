"""A C struct declared beside a parameter set: which declared fields it carries, in which
order, and the members derived from them (a constant the Python computes once, such as
1/Γ, that the C takes ready-made).

Only the table lives here; the DSP kit writes the C from it (hil/dspkit/gains_c.py): a
declared field with a ``c_type`` is a member of its set's struct by that alone.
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
    """``typedef struct { ... } name;``: first the ``nested`` sets' structs, then every
    declared field with a ``c_type`` that no nested struct carries (declaration order),
    then the ``derived`` members. A new field with a ``c_type`` is therefore a new member
    without a second declaration."""

    name: str
    doc: str
    nested: tuple[Nested, ...] = ()
    derived: tuple[Derived, ...] = ()
