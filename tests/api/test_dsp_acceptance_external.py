"""The example suite's handshake between runs (examples/dsp_acceptance/) against an external
DSP, as it runs at the bench (``--hil-dsp external``): the session's Bench carries the
first run's safe state into the second, which the DSP must bring back on its own.

The bench DSP is played by the software DSP in a thread of the pytest process (a plugin
loaded with ``-p``), on a virtual bus channel of the test's own, restarted after each run
as a DSP that stays up between runs would be, and re-enabling 100 ms after the plant goes
safe. A thread shares the GIL with the plant's loop (hil.run.bridge runs an in-process DSP
inline for that reason): at the bench preset's 1 kHz and 5 ms watchdog it tripped the
watchdog 18 times in the second run here, so the suite runs a copy of bench.yaml at 100 Hz
with a 200 ms watchdog (bounds.py names no bounds for it: only the handshake is run). The
JUnit XML the suite writes is read back; the run directories it names say why
the second run started safe."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.slow  # a pytest subprocess, two real-time runs: ~10 s here

ROOT = Path(__file__).resolve().parents[2]
SUITE = ROOT / "examples" / "dsp_acceptance"

ALWAYS_ON_DSP = '''
import threading

from hil.config import scenarios
from hil.config.bus_profile import load_bus_profile
from hil.config.preset import load_preset
from hil.run.dsp import run_dsp

_stop = threading.Event()
_thread = None


def _serve(profile, preset_path):
    preset = load_preset(preset_path)
    scenario = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=1.0),
                               preset.dt_s)
    while not _stop.is_set():  # one DSP per plant run: it ends when the plant says so
        run_dsp(preset, scenario, load_bus_profile(profile), "pid",
                reenable_after_ms=100.0, idle_timeout_s=0.5)


def pytest_configure(config):
    global _thread
    _thread = threading.Thread(target=_serve, args=(config.getoption("--hil-bus"),
                                                    config.getoption("--hil-preset")),
                               daemon=True)
    _thread.start()


def pytest_unconfigure(config):
    _stop.set()
    _thread.join(timeout=30.0)
'''


def test_the_handshake_between_runs_passes_against_an_external_dsp(tmp_path: Path) -> None:
    profile = tmp_path / "bus.yaml"
    profile.write_text("interface: virtual\nchannel: ext2-acceptance\nhost_dsp: process\n")
    (tmp_path / "always_on_dsp.py").write_text(ALWAYS_ON_DSP)
    data = yaml.safe_load((ROOT / "configs" / "presets" / "bench.yaml").read_text())
    data["rate_hz"], data["bridge"]["watchdog_ms"] = 100, 200
    preset = tmp_path / "bench-100hz.yaml"
    preset.write_text(yaml.safe_dump(data, sort_keys=False))
    xml = tmp_path / "junit.xml"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "always_on_dsp",
         str(SUITE), "-k", "between", "--hil-dsp", "external", "--hil-bus", str(profile),
         "--hil-preset", str(preset),
         "--hil-out", str(tmp_path / "runs"), f"--junitxml={xml}", "--rootdir", str(SUITE)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    suite = next(ET.parse(xml).iter("testsuite")).attrib
    assert (int(suite["tests"]), int(suite["failures"]), int(suite["skipped"])) == (1, 0, 0)
    runs = [Path(p.attrib["value"]) for p in ET.parse(xml).iter("property")
            if p.attrib["name"] == "hil_run_dir"]
    assert len(runs) == 2, runs
    first, second = (json.loads((d / "summary.json").read_text()) for d in runs)
    assert first["controller"] == second["controller"] == "external DSP"
    assert first["loop"]["safe_at_end"] and first["loop"]["first_fault"] == "bad_frames"
    start = second["loop"]["start_safe"]
    assert start["reason"] == "carried" and start["from_run"] == runs[0].name, start
    assert start["reenabled_at_s"] is not None and second["ended"] == "completed", second
