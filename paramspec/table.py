"""A declared parameter set as a whole: validate an instance, overlay a mapping on one, list
its rows (for the docs' tables and the generators).

The set's class calls :func:`validate` in ``__post_init__`` (then its cross-field rules, in
code: "static_nm must be >= coulomb_nm"); a loader calls :func:`overlay` with the YAML
mapping. Nested sets (the plant's ``actuator.az``) are fields whose type is a declared
dataclass; :func:`rows` walks into them.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from .check import SpecError, check
from .spec import Spec, spec_of

__all__ = ["Row", "known_keys", "nested_class", "overlay", "rows", "validate"]

_T = TypeVar("_T")


def validate(obj: Any, prefix: str = "") -> None:
    """Check and normalise every declared field of dataclass instance ``obj`` in place
    (frozen-safe); the first bad one raises :class:`SpecError` naming ``prefix.name``."""
    for f in dataclasses.fields(obj):
        s = spec_of(f)
        if s is not None:
            key = f"{prefix}.{f.name}" if prefix else f.name
            object.__setattr__(obj, f.name, check(s, key, getattr(obj, f.name)))


def known_keys(d: Mapping[Any, Any], names: Iterable[str], prefix: str = "") -> None:
    """Refuse the first key of mapping ``d`` (in its own order: the first one written) that
    is not one of ``names``, by its dotted name, in the one form every unknown key in the
    project takes: ``<prefix>.<key> is not a known key (expected one of a, b, c)``. A key
    that is not text (YAML's ``1:``) is never known. ``names`` are listed in their order
    (a set sorted)."""
    order = sorted(names) if isinstance(names, (set, frozenset)) else list(names)
    for k in d:
        if not isinstance(k, str) or k not in order:
            key = f"{prefix}.{k}" if prefix else str(k)
            raise SpecError(key, f"is not a known key (expected one of {', '.join(order)})")


def overlay(cls: type[_T], d: Mapping[str, Any] | None, base: _T | None = None,
            prefix: str = "") -> _T:
    """``cls`` from mapping ``d`` (flat: values, not sections); missing keys keep ``base``
    (default: the declared defaults). An unknown key is refused by its dotted name."""
    d = dict(d or {})
    known_keys(d, [f.name for f in dataclasses.fields(cls)], prefix)  # type: ignore[arg-type]
    if base is None:
        return cls(**d)
    return dataclasses.replace(base, **d)  # type: ignore[type-var]


def nested_class(cls: type, name: str) -> type | None:
    """The dataclass type of field ``name`` of ``cls`` (unwrapping ``X | None``), else None."""
    hint = typing.get_type_hints(cls)[name]
    for cand in (hint, *typing.get_args(hint)):
        if dataclasses.is_dataclass(cand):
            return cand  # type: ignore[return-value]
    return None


@dataclass(frozen=True)
class Row:
    """One declared parameter: its dotted key, declaration and default (MISSING: none)."""

    key: str
    spec: Spec
    default: Any


def rows(cls: type, prefix: str = "", base: Any = None) -> Iterator[Row]:
    """Every declared parameter of ``cls`` and its nested sets, in declaration order;
    defaults from ``base`` (an instance) where given, else the declared ones."""
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if base is not None:
            default = getattr(base, f.name)
        elif f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = dataclasses.MISSING
        s = spec_of(f)
        if s is not None:
            yield Row(key, s, default)
            continue
        sub = nested_class(cls, f.name)
        if sub is not None:
            sub_base = default if dataclasses.is_dataclass(default) else None
            yield from rows(sub, key, sub_base)
