"""Broken configuration files through the command line (configs/broken/).

Each case runs ``python -m hil ...`` in a child process and checks what a user sees: exit
code 2, exactly one line on stderr, no traceback, the file and the key named in it.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
BROKEN = "configs/broken"

# (case, argv after `python -m hil`, the key (or what) the line must name)
CASES: tuple[tuple[str, list[str], str], ...] = (
    ("bad YAML syntax", ["sim", "--preset", f"{BROKEN}/bad_yaml_syntax.yaml"], "line 4"),
    ("unknown key", ["sim", "--preset", f"{BROKEN}/unknown_key.yaml"], "bridge.watchdog_msec"),
    ("wrong type", ["sim", "--preset", f"{BROKEN}/wrong_type.yaml"], "rate_hz"),
    ("negative gain", ["sim", "--preset", f"{BROKEN}/negative_gain.yaml"],
     "controllers.pid.Kp"),
    ("negative mass", ["sim", "--preset", f"{BROKEN}/negative_mass.yaml"], "plant.body.m1_kg"),
    ("negative watchdog", ["sim", "--preset", f"{BROKEN}/negative_watchdog.yaml"],
     "bridge.watchdog_ms"),
    ("missing preset file", ["sim", "--preset", f"{BROKEN}/no_such_preset.yaml"],
     "no such preset file"),
    ("bus profile: unknown interface",
     ["loop", "--bus", f"{BROKEN}/bus_bad_interface.yaml", "--quiet"], "interface"),
    ("bus profile: bad bitrate", ["loop", "--bus", f"{BROKEN}/bus_bad_bitrate.yaml", "--quiet"],
     "bitrate"),
    ("excitation CSV: not a number",
     ["sim", "--scenario", "replay", "--excitation", f"{BROKEN}/excitation_bad_column.csv"],
     "pitch_acc_rad_s2"),
    ("missing excitation file",
     ["sim", "--scenario", "replay", "--excitation", f"{BROKEN}/no_such_excitation.csv"],
     "cannot read"),
)


def _file_of(argv: list[str]) -> str:
    return next(a for a in argv if a.startswith(BROKEN))


def run_case(name: str, argv: list[str], key: str, out_dir: Path) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "hil", *argv, "--duration-s", "0.01", "--out", str(out_dir)]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120,
                          check=False)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    line = lines[0] if lines else ""
    path = _file_of(argv)
    checks = {
        "exit_code_2": proc.returncode == 2,
        "one_line": len(lines) == 1,
        "no_traceback": "Traceback" not in proc.stderr,
        "names_file": path in line,
        "names_key": key in line,
    }
    return {"case": name, "command": "hil " + " ".join(argv), "exit_code": proc.returncode,
            "stderr_lines": len(lines), "message": line, "expected_key": key, **checks,
            "ok": all(checks.values())}


def campaign(cases: tuple[tuple[str, list[str], str], ...] = CASES) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="hil-bench-badcfg-") as tmp:
        rows = [run_case(n, a, k, Path(tmp) / f"case{i}") for i, (n, a, k) in enumerate(cases)]
    return {"what": f"{len(rows)} broken configurations ({BROKEN}/ and two missing files) "
                    "through `python -m hil`: exit 2, one stderr line, no traceback, file and "
                    "key named", "cases": rows, "all_ok": all(r["ok"] for r in rows)}
