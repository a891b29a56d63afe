"""The example acceptance suite (examples/dsp_acceptance/) passes as shipped, against the
software DSP in Python and the DSP kit's C in process: what the project's CI runs. Each
run is a pytest subprocess; the JUnit XML it writes is read back, so a skipped test (a
marker that should not have applied) counts as much as a failed one."""

from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # eight tests, nine real-time runs per DSP: ~40 s each here

SUITE = Path(__file__).resolve().parents[2] / "examples" / "dsp_acceptance"
N_TESTS = 8
N_RUNS = 9  # the handshake between runs makes two


@pytest.mark.parametrize("dsp", ["python", "c"])
def test_the_example_suite_passes(dsp: str, tmp_path: Path) -> None:
    if dsp == "c" and shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("the DSP kit needs a C compiler")
    xml = tmp_path / "junit.xml"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(SUITE),
         "--hil-dsp", dsp, "--hil-out", str(tmp_path / "runs"), f"--junitxml={xml}",
         "--rootdir", str(SUITE)],
        capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    suite = next(ET.parse(xml).iter("testsuite")).attrib
    assert (int(suite["tests"]), int(suite["failures"]), int(suite["errors"]),
            int(suite["skipped"])) == (N_TESTS, 0, 0, 0), suite
    named = [p.attrib["value"] for p in ET.parse(xml).iter("property")
             if p.attrib["name"] == "hil_run_dir"]
    assert len(named) == N_RUNS and all(Path(d, "summary.json").is_file() for d in named)
