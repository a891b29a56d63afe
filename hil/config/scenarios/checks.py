"""The checks of a sweep factor: each returns the normalised value or raises
``ValueError("must be ..., got ...")`` (the sweep prefixes the factor's name). Shared by
the scenarios' fields and the sweep's other factors (hil/campaign/sweep/cases.py)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

Check = Callable[[Any], Any]


def choice(options: Callable[[], tuple[str, ...]] | tuple[str, ...]) -> Check:
    """One of ``options`` (a tuple, or a function giving it when checked)."""
    def check(v: Any) -> Any:
        opts = options() if callable(options) else options
        if not isinstance(v, str) or v not in opts:
            raise ValueError(f"must be one of {', '.join(opts)}, got {v!r}")
        return v
    return check


def number(low: float | None, strict: bool, *, none: bool = False,
           top: float | None = None) -> Check:
    """A finite number above ``low`` (``strict``: not equal), at most ``top``; None when
    ``none``."""
    def check(v: Any) -> Any:
        if v is None and none:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"must be a finite number, got {v!r}")
        if low is not None and (v <= low if strict else v < low):
            raise ValueError(f"must be {'>' if strict else '>='} {low:g}, got {v!r}")
        if top is not None and v > top:
            raise ValueError(f"must be <= {top:g}, got {v!r}")
        return float(v)
    return check


def text(v: Any) -> str | None:
    """A non-empty string or None."""
    if v is None or isinstance(v, str) and v:
        return v
    raise ValueError(f"must be a file name, got {v!r}")
