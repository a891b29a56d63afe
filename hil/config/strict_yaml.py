"""YAML as the project reads it: PyYAML's safe loader, refusing a key given twice.

PyYAML keeps the last of two equal keys without a word (``rate_hz: 500`` then
``rate_hz: 1000`` is 1000), so a pasted block or a merge conflict's leftover silently
changes a preset. :class:`UniqueKeyLoader` refuses the second one with the lines of both.
A merge key (``<<: *base``) still overrides what it merges: that is what merging is for.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

__all__ = ["DuplicateKeyError", "UniqueKeyLoader", "parse"]

_MERGE_TAG = "tag:yaml.org,2002:merge"


class DuplicateKeyError(yaml.YAMLError):
    """A mapping gives ``key`` twice; lines are 1-based."""

    def __init__(self, key: Any, first_line: int, line: int) -> None:
        super().__init__(f"line {line}: duplicate key {key!r} (first given at line "
                         f"{first_line}); a key may be given once")
        self.key = key
        self.first_line = first_line
        self.line = line


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` whose mappings refuse a duplicate key (:class:`DuplicateKeyError`)
    and which reads ``1e300`` and ``5e-4`` as numbers (YAML 1.2; 1.1 wants ``1.0e+300``
    and left ``m1_kg: 1e300`` a string, refused as "not a number" beside what was meant).
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: the base class says so
                    continue
                line = key_node.start_mark.line + 1
                if first is not None:
                    raise DuplicateKeyError(key, first, line)
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


# YAML 1.2's floats: PyYAML's 1.1 pattern needs a dot, so 1e300 stayed a string
UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def parse(text: str) -> Any:
    """The YAML document of ``text`` (None when it has none); ``yaml.YAMLError`` if bad."""
    return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
