"""hil/controllers stays a pure layer: numpy + stdlib, no plant/protocol/hil, no wall clock."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "hil" / "controllers"
# paramspec: the parameters' declarations (standard library only, below every layer)
ALLOWED = {"__future__", "abc", "collections", "dataclasses", "math", "types", "typing",
           "numpy", "paramspec"}
PLUGIN_IMPORTS = {"plugins.py": {"importlib", "inspect", "functools"},
                  "registry.py": {"functools"}, "variants.py": {"functools"}}


@pytest.mark.parametrize("path", sorted(SRC.glob("*.py")), ids=lambda p: p.name)
def test_imports_are_numpy_stdlib_or_local(path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots = [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level > 0:  # relative: inside hil/controllers
                continue
            roots = [(node.module or "").split(".")[0]]
        else:
            continue
        # no `time`: time is passed in; only the benchmark may read a clock (via timeit)
        allowed = ALLOWED | {"timeit"} if path.name == "benchmark.py" else ALLOWED
        # the outside controllers: importing a module by name and reading entry points is
        # what plugins.py is for (still no plant/protocol/hil, no clock); the registry
        # caches what it resolved
        allowed = allowed | PLUGIN_IMPORTS.get(path.name, set())
        for r in roots:
            assert r in allowed, f"{path.name} imports {r}"
