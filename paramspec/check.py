"""The checks of a declared value, with the message every error in the project uses:
``<dotted key> must be <what>, got <value>``.

:func:`check` validates one value against its :class:`~paramspec.spec.Spec` and returns it
normalised (a float for a number, a pair ``(az, el)`` for a per-axis value, a tuple for a
list). :func:`number`, :func:`pair`, :func:`choice`, :func:`flag` and :func:`integer` are
the same checks for values that have no declaration (a command-line option, a YAML key
read by hand).
"""

from __future__ import annotations

import math
from typing import Any

from .spec import Spec

__all__ = ["Pair", "SpecError", "check", "choice", "flag", "from_text", "integer", "number",
           "pair", "show"]

Pair = tuple[float, float]


class SpecError(ValueError):
    """A value failed its check. ``key`` is the (dotted) key, ``problem`` the rest of the
    message ("must be > 0, got -3"): a loader of nested sets prefixes the key."""

    def __init__(self, key: str, problem: str = "") -> None:
        # one argument: a whole message (a copy re-raised with a prefix, or unpickled)
        super().__init__(f"{key} {problem}" if problem else key)
        self.key = key if problem else key.split(" ", 1)[0]
        self.problem = problem if problem else key.partition(" ")[2]


def show(v: Any) -> str:
    """A value as a message shows it: as given (its repr: -3, -3.0, 'x', None)."""
    return repr(v)


def _fail(key: str, what: str, v: Any) -> SpecError:
    return SpecError(key, f"must be {what}, got {show(v)}")


def _number(key: str, v: Any, s: Spec) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _fail(key, "a number", v)
    x = float(v)
    if math.isnan(x):
        raise _fail(key, "finite" if s.inf == "refuse" else "a number", v)
    if math.isinf(x) and s.inf == "refuse":
        raise _fail(key, "finite", v)
    if math.isinf(x) and s.inf == "allow":
        ok_lo = s.low is None or x > s.low
        ok_hi = s.high is None or x < s.high
        if ok_lo and ok_hi:
            return x
    lo, hi = s.low, s.high
    bad = ((lo is not None and (x <= lo if s.low_strict else x < lo))
           or (hi is not None and (x >= hi if s.high_strict else x > hi))
           or (math.isinf(x) and s.inf == "bound"))
    if bad:
        hint = f" ({s.hint})" if s.hint else ""
        raise _fail(key, s.bound_text() + hint, v)
    return x


def _integer(key: str, v: Any, s: Spec) -> int:
    hint = f" ({s.hint})" if s.hint else ""
    if isinstance(v, bool) or not isinstance(v, int):
        raise _fail(key, s.bound_text() + hint, v)
    lo, hi = s.low, s.high
    if ((lo is not None and (v <= lo if s.low_strict else v < lo))
            or (hi is not None and (v >= hi if s.high_strict else v > hi))):
        raise _fail(key, s.bound_text() + hint, v)
    return v


def _scalar(key: str, v: Any, s: Spec) -> Any:
    if s.kind == "number":
        return _number(key, v, s)
    if s.kind == "integer":
        return _integer(key, v, s)
    if s.kind == "flag":
        if not isinstance(v, bool):
            raise _fail(key, "true or false", v)
        return v
    if s.kind == "choice":
        if not isinstance(v, str) or v not in s.choices:
            raise _fail(key, f"one of {', '.join(s.choices)}", v)
        return v
    if s.kind == "mapping":
        if not isinstance(v, dict) or not all(isinstance(k, str) for k in v):
            raise _fail(key, f"a mapping of {s.hint}" if s.hint else "a mapping", v)
        return dict(v)
    if not isinstance(v, str):
        raise _fail(key, "a text", v)
    return v


def check(s: Spec, key: str, v: Any) -> Any:
    """``v`` validated against ``s`` (its message names ``key``, ``key[i]`` for an
    element), normalised: float, ``(az, el)``, tuple."""
    if v is None and s.optional:
        return None
    if s.shape == "pair":
        if isinstance(v, (list, tuple)):
            if len(v) != 2:
                raise _fail(key, "a number or a pair (az, el)", v)
            return (_scalar(f"{key}[0]", v[0], s), _scalar(f"{key}[1]", v[1], s))
        x = _scalar(key, v, s)
        return (x, x)
    if s.shape == "list":
        if not isinstance(v, (list, tuple)) or len(v) < s.min_len:
            what = "a non-empty list" if s.min_len == 1 else "a list"
            if s.kind == "integer":  # "a list of integers >= 1", not "of numbers an integer"
                what += " of integers"
                bound = s.bound_text().removeprefix("an integer").strip()
            else:
                what += " of numbers"
                bound = s.bound_text()
            hint = f" ({s.hint})" if s.hint else ""
            raise _fail(key, what + (f" {bound}" if bound else "") + hint, v)
        return tuple(_scalar(f"{key}[{i}]", x, s) for i, x in enumerate(v))
    return _scalar(key, v, s)


def from_text(s: Spec, text: str) -> Any:
    """A command-line value (the ``v`` of ``--faults k=v``) as the value ``s`` declares: a
    number, an integer, true/false, else the text stripped. Text that is not what ``s``
    wants is returned as it is, for :func:`check` to refuse in the one form
    (``seed must be an integer, got 'x'``)."""
    t = text.strip()
    try:
        if s.kind == "number":
            return float(t)
        if s.kind == "integer":
            return int(t)
    except ValueError:
        return t
    if s.kind == "flag" and t.lower() in ("true", "false"):
        return t.lower() == "true"
    return t


def number(key: str, v: Any, *, low: float | None = None, strict: bool = True,
           orig: Any = None) -> float:
    """``v`` as a finite float, optionally ``> low`` (``strict``) or ``>= low``."""
    del orig  # the message shows v itself
    return _number(key, v, Spec(low=low, low_strict=strict))


def pair(key: str, v: Any, *, low: float | None = 0.0, strict: bool = True) -> Pair:
    """A per-axis value: scalar (broadcast) or a length-2 sequence ``(az, el)``."""
    out: Pair = check(Spec(shape="pair", low=low, low_strict=strict), key, v)
    return out


def choice(key: str, v: Any, choices: tuple[str, ...]) -> str:
    """``v`` if it is one of ``choices``."""
    out: str = _scalar(key, v, Spec(kind="choice", choices=tuple(choices)))
    return out


def flag(key: str, v: Any) -> bool:
    """``v`` if it is a bool (YAML true/false)."""
    out: bool = _scalar(key, v, Spec(kind="flag"))
    return out


def integer(key: str, v: Any, *, low: int | None = None) -> int:
    """``v`` if it is an int (not a bool), optionally ``>= low``."""
    return _integer(key, v, Spec(kind="integer", low=low))
