"""plant/ is pure physics: numpy, scipy and the standard library only; and its modules use
each other only through public names."""

from __future__ import annotations

import ast
from pathlib import Path

# paramspec: the parameters' declarations (standard library only, below plant)
ALLOWED = {"numpy", "scipy", "plant", "paramspec", "__future__"}
ROOT = Path(__file__).resolve().parents[2] / "plant"


def test_plant_imports_only_numpy_scipy_stdlib():
    import sys

    root = ROOT
    for path in root.rglob("*.py"):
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


def test_plant_modules_import_no_private_names_of_each_other():
    """No ``from plant.x import _y`` and no ``x._y`` on an imported plant module."""
    for path in ROOT.rglob("*.py"):
        tree = ast.parse(path.read_text())
        modules = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("plant"):
                for a in node.names:
                    assert not a.name.startswith("_"), (path.name, node.module, a.name)
                    modules.add(a.asname or a.name)
            elif isinstance(node, ast.Import):
                modules.update(a.asname or a.name for a in node.names
                               if a.name.startswith("plant"))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in modules and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                raise AssertionError(f"{path.name}:{node.lineno} uses {node.value.id}."
                                     f"{node.attr}")
