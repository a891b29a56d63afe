"""plant/ is pure physics: numpy, scipy and the standard library only."""

from __future__ import annotations

import ast
from pathlib import Path

ALLOWED = {"numpy", "scipy", "plant", "__future__"}


def test_plant_imports_only_numpy_scipy_stdlib():
    import sys

    root = Path(__file__).resolve().parents[2] / "plant"
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                top = n.split(".")[0]
                assert top in ALLOWED or top in sys.stdlib_module_names, (path.name, n)
