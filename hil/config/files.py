"""Finding and reading the project's YAML files, with one-line errors.

Files are looked up by name in ``configs/<kind>/`` (``HIL_CONFIG_DIR`` overrides the folder)
or taken as a path when the argument contains a ``/`` or ends in ``.yaml``. Every error
names the file (and the line, for a YAML syntax error or a key given twice): a directory,
an unreadable file, UTF-16/32 or binary content, a top level that is not a mapping, keys
that are not names. The YAML itself is read by hil/config/strict_yaml.py.
"""

from __future__ import annotations

import codecs
import os
from collections.abc import Collection
from pathlib import Path
from typing import Any

import yaml

from hil.config import strict_yaml
from hil.errors import ConfigError
from paramspec import SpecError, known_keys

REPO_CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"


def config_dir() -> Path:
    """The folder holding ``presets/`` and ``buses/`` (``HIL_CONFIG_DIR`` overrides)."""
    return Path(os.environ.get("HIL_CONFIG_DIR", REPO_CONFIG_DIR))


def require_file(path: Path, what: str) -> Path:
    """``path`` if it is a file; otherwise a one-line error saying what it is instead."""
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a {what} file")
    if not path.is_file():
        raise ConfigError(f"{path}: no such {what} file")
    return path


_KIND_NAMES = {"presets": "preset", "buses": "bus profile"}


def resolve(kind: str, name_or_path: str) -> Path:
    """Find a YAML file of ``kind`` (``presets`` or ``buses``) by name or path."""
    if "/" in name_or_path or name_or_path.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
    else:
        path = config_dir() / kind / f"{name_or_path}.yaml"
    what = _KIND_NAMES.get(kind, kind)
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a {what} file")
    if not path.is_file():
        known = sorted(p.stem for p in (config_dir() / kind).glob("*.yaml"))
        raise ConfigError(
            f"{path}: no such {what} file (known {kind}: {', '.join(known) or 'none'})"
        )
    return path


_UTF16_32_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
                  (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"))


def decode_text(path: Path, raw: bytes) -> str:
    """The UTF-8 text of a configuration file (a UTF-8 byte-order mark is dropped); a
    UTF-16/32 or binary file is a one-line error saying which it looks like."""
    for bom, name in _UTF16_32_BOMS:
        if raw.startswith(bom):
            raise ConfigError(f"{path}: is {name} text (it starts with a {name} byte-order "
                              "mark); save it as UTF-8")
    nul = raw.find(b"\0")
    if nul >= 0:
        if raw[1::2].count(0) > len(raw) // 4 or raw[0::2].count(0) > len(raw) // 4:
            raise ConfigError(f"{path}: looks like UTF-16 text (every other byte is NUL); "
                              "save it as UTF-8")
        raise ConfigError(f"{path}: is not a text file (a NUL byte at offset {nul}); a "
                          "configuration file is UTF-8 text")
    try:
        return raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                          f"{exc.start}); save it as UTF-8") from None


def load_yaml(path: Path, empty: str | None = None) -> dict[str, Any]:
    """Read a YAML mapping; every error is one line naming the file (and the line).

    A file with no YAML document (empty, blanks or comments only) is ``{}``, or the error
    ``empty`` when given (e.g. ``"the preset is empty"``). A key given twice in a mapping
    is refused with the lines of both (hil/config/strict_yaml.py).
    """
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a YAML file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    text = decode_text(path, raw)
    try:
        data = strict_yaml.parse(text)
    except strict_yaml.DuplicateKeyError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid YAML: nested too deeply") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}:{where} not valid YAML: {problem}") from None
    if data is None:
        if empty is not None:
            raise ConfigError(f"{path}: {empty}")
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping (key: value lines), got "
                          f"{type(data).__name__}")
    return data


def check_keys(data: dict[str, Any], allowed: Collection[str], where: str, path: Path) -> None:
    """Reject a key that is not in ``allowed`` (typos must not be silently ignored), in
    paramspec's one form: ``<path>: <where>.<key> is not a known key (expected one of
    ...)``."""
    try:
        known_keys(data, allowed, where)
    except SpecError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def key_values(text: str, option: str, known: Collection[str]) -> list[tuple[str, str]]:
    """``key=value,key=value`` (an option's text, e.g. ``--faults``) -> [(key, value)];
    empty items are skipped. A key that is not ``known`` is refused in paramspec's one
    form (``--faults dorp is not a known key (expected one of ...)``); an item without
    ``=`` and a key given twice are refused too, one line each."""
    out: list[tuple[str, str]] = []
    given: dict[str, str] = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        if not key:
            raise ConfigError(f"{option} {item!r} must be key=value, got no key")
        try:
            known_keys({key: value}, known)
        except SpecError as exc:
            raise ConfigError(f"{option} {exc}") from None
        if not sep:
            raise ConfigError(f"{option} {key} must be given as {key}=value, got {item!r}")
        if key in given:
            raise ConfigError(f"{option}: {key} is given twice ({given[key]}, {item}); give "
                              "each key once")
        given[key] = item
        out.append((key, value))
    return out
