"""``hil sim --dsp-impl c`` from the command line: the compiled path's run directory, the
one-line refusal of a law the preset cannot build, and SIGINT between blocks leaving a
complete recording (exit 130, every row up to the last tick run)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.record.signals_file import read_signals

REPO = Path(__file__).resolve().parents[2]
HIL = [sys.executable, "-m", "hil"]


def hil(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*HIL, *args], capture_output=True, text=True, cwd=REPO, timeout=300)


@pytest.mark.usefixtures("built")
def test_sim_dsp_impl_c_writes_the_run(tmp_path: Path) -> None:
    p = hil("sim", "--dsp-impl", "c", "--controller", "pid", "--duration-s", "2", "--out",
            str(tmp_path / "run"))
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["dsp_impl"] == "c" and s["plant_impl"] == "c" and s["ended"] == "completed"
    sig = read_signals(tmp_path / "run" / "signals.csv")
    assert len(sig["tick"]) == s["ticks"] == 2000 and sig["tick"][-1] == 1999


@pytest.mark.usefixtures("built")
def test_sim_dsp_impl_c_refuses_in_one_line(tmp_path: Path) -> None:
    p = hil("sim", "--dsp-impl", "c", "--preset", "paper-literal", "--controller", "smc_rbf",
            "--duration-s", "1", "--out", str(tmp_path / "run"))
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hil: error:"), p.stderr


@pytest.mark.usefixtures("built")
def test_sigint_between_blocks_leaves_a_complete_recording(tmp_path: Path) -> None:
    out = tmp_path / "int"
    proc = subprocess.Popen([*HIL, "sim", "--dsp-impl", "c", "--controller", "pid",
                             "--duration-s", "3000", "--out", str(out)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    signals_csv = out / "signals.csv"
    while time.monotonic() < deadline:
        if signals_csv.exists() and signals_csv.stat().st_size > 200_000:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    s = json.loads((out / "summary.json").read_text())
    assert s["ended"] == "interrupted" and 0 < s["ticks"] < 3_000_000
    sig = read_signals(signals_csv)
    assert len(sig["tick"]) == s["ticks"] and sig["tick"][-1] == s["ticks"] - 1
