"""The README's summary of the reproduction quotes docs/REPRODUCTION.md, not memory."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def claim_row(cid: str) -> str:
    table = (ROOT / "docs" / "REPRODUCTION.md").read_text(encoding="utf-8")
    for line in table.splitlines():
        if line.startswith(f"| {cid} |"):
            return line
    raise AssertionError(f"claim {cid} not in docs/REPRODUCTION.md")


def test_readme_numbers_are_the_reproduction_tables():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    b1 = re.search(r"(\d+\.\d+) s vs (\d+\.\d+) s", claim_row("B1").split("|")[5])
    assert b1 and f"({b1.group(1)} s vs {b1.group(2)} s)" in readme
    l1 = re.search(r"(\d+\.\d+) s vs", claim_row("L1").split("|")[5]).group(1)
    assert f"settles the step in {l1} s" in readme
    b8 = re.search(r"mean μθ ([+-]\d+)\.\d %", claim_row("B8")).group(1)
    assert f"mu_theta {b8} %" in readme
    for cid, verdict in (("L2", "does not hold"), ("B2", "does not hold"),
                         ("B8", "does not hold")):
        assert claim_row(cid).rstrip(" |").endswith(verdict)
