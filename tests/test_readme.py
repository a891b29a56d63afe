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


def test_readme_robustness_numbers_are_the_reproduction_tables():
    text = (ROOT / "docs" / "REPRODUCTION.md").read_text(encoding="utf-8")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    row = re.search(r"^\| inertia=1\.3,friction=2,unbalance=3 \| az \| ([\d.]+) ± [\d.]+ \| "
                    r"([\d.]+) ± ", text, re.M)
    assert row and f"({row.group(1)} mrad vs {float(row.group(2)):.2g})" in readme
    step = re.search(r"inertia=1\.3,friction=2,unbalance=3: ([\d.]+ s) vs ([\d.]+ s)", text)
    assert step and f"{step.group(1)} vs PID's {step.group(2)}" in readme
    corr = re.search(r"true friction torque with correlation ([\d.]+)", text)
    assert corr and f"correlation {corr.group(1)}" in readme
