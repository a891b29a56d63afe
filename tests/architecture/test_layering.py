"""The tree reads as its architecture: imports go one way (tests/architecture/layering.py)."""

from __future__ import annotations

import textwrap
from pathlib import Path

from tests.architecture.layering import (
    RANKS,
    all_modules,
    imports_of,
    lines_over,
    package_of,
    violations,
)

ROOT = Path(__file__).resolve().parents[2]


def test_every_import_goes_down_the_layers_without_cycles_or_private_names() -> None:
    found = violations(ROOT)
    assert not found, "\n".join(found)


def test_every_hil_subpackage_has_a_rank() -> None:
    for d in sorted((ROOT / "hil").iterdir()):
        if d.is_dir() and (d / "__init__.py").exists():
            assert package_of(f"hil.{d.name}") == f"hil.{d.name}", f"hil/{d.name} has no rank"


def test_no_module_over_500_lines() -> None:
    assert not lines_over(ROOT, 500, ("paramspec", "plant", "protocol", "hil", "tools"))


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in {"plant/__init__.py": "", "protocol/__init__.py": "",
                      "hil/__init__.py": "", **files}.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text), encoding="utf-8")
    return tmp_path


def test_the_checker_catches_an_upward_import_inside_a_function(tmp_path: Path) -> None:
    root = _tree(tmp_path, {
        "hil/loop/__init__.py": "",
        "hil/loop/side.py": "def f():\n    from hil.run import bridge\n",
        "hil/run/__init__.py": "",
        "hil/run/bridge.py": "from hil.loop import side\n",
    })
    found = violations(root)
    assert any("hil/loop/side.py:2: hil.loop imports upward: hil.run.bridge" in f
               for f in found), found
    assert any(f.startswith("import cycle: hil.loop.side -> hil.run.bridge") for f in found)


def test_the_checker_catches_peers_private_names_and_plant_importing_hil(
        tmp_path: Path) -> None:
    root = _tree(tmp_path, {
        "plant/road.py": "import hil.errors\n_mode = 1\n",
        "plant/batch.py": "from plant import road\nx = road._mode\nfrom plant.road import _mode\n",
        "hil/errors.py": "",
        "hil/bus/__init__.py": "",
        "hil/bus/a.py": "from hil.record import b\n",
        "hil/record/__init__.py": "",
        "hil/record/b.py": "",
    })
    found = "\n".join(violations(root))
    assert "plant/road.py:1: plant imports upward: hil.errors" in found
    assert "plant/batch.py:2: reads private plant.road._mode" in found
    assert "plant/batch.py:3: imports private _mode from plant.road" in found
    assert "hil/bus/a.py:1: hil.bus imports a peer: hil.record.b" in found


def test_ranks_put_plant_and_protocol_at_the_bottom_and_cli_at_the_top() -> None:
    # below them only paramspec, the declarations plant/params.py and hil/ both use
    assert RANKS["paramspec"] == min(RANKS.values()) < RANKS["plant"]
    assert RANKS["plant"] == RANKS["protocol"] == min(v for k, v in RANKS.items()
                                                      if k != "paramspec")
    assert RANKS["hil.cli"] > max(v for k, v in RANKS.items() if k not in ("hil.cli",
                                                                           "hil.__main__"))


def test_the_cli_runs_through_hil_api() -> None:
    """hil sim, loop and run compose nothing themselves: they call hil.api.compose."""
    root = Path(__file__).resolve().parents[2]
    modules = set(all_modules(root))
    for cli in ("hil/cli/sim.py", "hil/cli/bridge.py"):
        imported = {i.imported for i in imports_of(root, root / cli, modules)}
        assert "hil.api.compose" in imported, cli
        assert not imported & {"hil.run.sim", "hil.run.bridge"}, cli
    assert RANKS["hil.cli"] - 1 == RANKS["hil.api"] > RANKS["hil.doctor"]


def test_the_engine_sits_below_the_campaigns_and_the_benchmarks() -> None:
    """A campaign orchestrates, the engine simulates (issue 21 item 4): hil.engine ranks
    below hil.campaign and hil.bench, and no batched twin is left under hil/campaign."""
    assert RANKS["hil.engine"] < RANKS["hil.campaign"] < RANKS["hil.bench"]
    assert not sorted(p.name for p in (ROOT / "hil" / "campaign").rglob("batched*")
                      if p.suffix in (".py", ".c", ".h"))  # the sources, not a stale cache
