"""Checks of typed configuration values, with the message every error in the project uses:
``<dotted key> must be <what>, got <value>``.

Standard library only, so the controllers (a pure layer) can use them; hil.config uses the
same ones. (plant/params.py keeps its own ParamError checks: plant imports nothing of hil.)
"""

from __future__ import annotations

import math
from typing import Any

Pair = tuple[float, float]


def number(key: str, v: Any, *, low: float | None = None, strict: bool = True,
           orig: Any = None) -> float:
    """``v`` as a finite float, optionally ``> low`` (``strict``) or ``>= low``."""
    orig = v if orig is None else orig
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{key} must be a number, got {orig!r}")
    x = float(v)
    if not math.isfinite(x):
        raise ValueError(f"{key} must be finite, got {orig!r}")
    if low is not None and (x <= low if strict else x < low):
        raise ValueError(f"{key} must be {'>' if strict else '>='} {low:g}, got {orig!r}")
    return x


def pair(key: str, v: Any, *, low: float | None = 0.0, strict: bool = True) -> Pair:
    """A per-axis value: scalar (broadcast) or a length-2 sequence ``(az, el)``."""
    if isinstance(v, (list, tuple)):
        if len(v) != 2:
            raise ValueError(f"{key} must be a number or a pair (az, el), got {v!r}")
        return (number(f"{key}[0]", v[0], low=low, strict=strict, orig=v[0]),
                number(f"{key}[1]", v[1], low=low, strict=strict, orig=v[1]))
    x = number(key, v, low=low, strict=strict, orig=v)
    return (x, x)


def choice(key: str, v: Any, choices: tuple[str, ...]) -> str:
    """``v`` if it is one of ``choices``."""
    if not isinstance(v, str) or v not in choices:
        raise ValueError(f"{key} must be one of {', '.join(choices)}, got {v!r}")
    return v


def flag(key: str, v: Any) -> bool:
    """``v`` if it is a bool (YAML true/false)."""
    if not isinstance(v, bool):
        raise ValueError(f"{key} must be true or false, got {v!r}")
    return v


def integer(key: str, v: Any) -> int:
    """``v`` if it is an int (not a bool)."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{key} must be an integer, got {v}")
    return v
