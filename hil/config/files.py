"""Finding and reading the project's YAML files, with one-line errors.

Files are looked up by name in ``configs/<kind>/`` (``HIL_CONFIG_DIR`` overrides the folder)
or taken as a path when the argument contains a ``/`` or ends in ``.yaml``. Every error
names the file (and the line, for a YAML syntax error).
"""

from __future__ import annotations

import os
from collections.abc import Collection
from pathlib import Path
from typing import Any

import yaml

from hil.errors import ConfigError

REPO_CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"


def config_dir() -> Path:
    """The folder holding ``presets/`` and ``buses/`` (``HIL_CONFIG_DIR`` overrides)."""
    return Path(os.environ.get("HIL_CONFIG_DIR", REPO_CONFIG_DIR))


def resolve(kind: str, name_or_path: str) -> Path:
    """Find a YAML file of ``kind`` (``presets`` or ``buses``) by name or path."""
    if "/" in name_or_path or name_or_path.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
    else:
        path = config_dir() / kind / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in (config_dir() / kind).glob("*.yaml"))
        raise ConfigError(
            f"{path}: no such {kind[:-1]} file (known {kind}: {', '.join(known) or 'none'})"
        )
    return path


def load_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping; a parse error names the file and line."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}:{where} not valid YAML: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def check_keys(data: dict[str, Any], allowed: set[str], where: str, path: Path) -> None:
    """Reject keys that are not in ``allowed`` (typos must not be silently ignored)."""
    unknown = sorted(set(data) - allowed)
    if unknown:
        prefix = f"{where}." if where else ""
        expected = ", ".join(sorted(allowed))
        raise ConfigError(f"{path}: unknown key {prefix}{unknown[0]} (expected one of: {expected})")


def key_values(text: str, option: str, known: Collection[str]) -> list[tuple[str, str]]:
    """``key=value,key=value`` (an option's text, e.g. ``--faults``) -> [(key, value)];
    empty items are skipped, an item that is not ``known=...`` is a one-line error."""
    out = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in known:
            raise ConfigError(f"{option}: unknown item {item!r} (known: {', '.join(known)})")
        out.append((key, value))
    return out
