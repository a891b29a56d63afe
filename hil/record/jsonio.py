"""summary.json writing: strict JSON (NaN and inf become null), numpy scalars as numbers."""

from __future__ import annotations

import json
import math
import numbers
from pathlib import Path
from typing import Any


def json_safe(obj: Any) -> Any:
    """A copy of ``obj`` that ``json.dumps(..., allow_nan=False)`` accepts."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, numbers.Integral):  # int and numpy integers
        return int(obj)
    try:
        value = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    return value if math.isfinite(value) else None


def json_text(data: dict[str, Any]) -> str:
    """``data`` as indented strict JSON text, with its final newline."""
    return json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n"


def write_text_atomic(path: Path, text: str) -> None:
    """Replace ``path`` with ``text`` atomically: a temporary file beside it, then a rename,
    so a reader (or a process killed mid-write) never sees half a file."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented strict JSON, replacing the file atomically."""
    write_text_atomic(path, json_text(data))
