"""The checks of a sweep factor: each returns the normalised value or raises
``ValueError("must be ..., got ...")`` (the sweep prefixes the factor's name). Shared by
the scenarios' fields and the sweep's other factors (hil/campaign/sweep/cases.py).

They are paramspec's checks (the project's one dialect), given without a key: the
message is the declaration's ``must be <what>, got <value>``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from paramspec import Spec, SpecError, check

Check = Callable[[Any], Any]


def _problem(s: Spec, v: Any) -> Any:
    try:
        return check(s, "", v)
    except SpecError as e:
        raise ValueError(e.problem) from None


def choice(options: Callable[[], tuple[str, ...]] | tuple[str, ...]) -> Check:
    """One of ``options`` (a tuple, or a function giving it when checked)."""
    def check_choice(v: Any) -> Any:
        opts = options() if callable(options) else options
        return _problem(Spec(kind="choice", choices=tuple(opts)), v)
    return check_choice


def number(low: float | None, strict: bool, *, none: bool = False,
           top: float | None = None) -> Check:
    """A finite number above ``low`` (``strict``: not equal), at most ``top``; None when
    ``none``."""
    above = Spec(low=low, low_strict=strict, optional=none)
    below = Spec(high=top, optional=True)  # said apart: "> 0" or "<= 50", as each fails

    def check_number(v: Any) -> Any:
        x = _problem(above, v)
        if top is not None and x is not None:
            _problem(below, v)
        return x
    return check_number


def text(v: Any) -> str | None:
    """A non-empty string or None."""
    if v is None or isinstance(v, str) and v:
        return v
    raise ValueError(f"must be a file name, got {v!r}")
