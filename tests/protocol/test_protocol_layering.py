"""protocol/ never imports plant/ or hil/ (checked on the source, with ast)."""

from __future__ import annotations

import ast
from pathlib import Path

import protocol

FORBIDDEN = {"plant", "hil"}


def test_protocol_imports_neither_plant_nor_hil() -> None:
    root = Path(protocol.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                if name.split(".")[0] in FORBIDDEN:
                    offenders.append(f"{path.name}:{node.lineno} imports {name}")
    assert not offenders, offenders
    assert list(root.rglob("*.py")), "no sources scanned"
