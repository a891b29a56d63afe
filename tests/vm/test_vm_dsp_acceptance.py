"""The example acceptance suite (examples/dsp_acceptance/) against stabilizer-dsp on a real
kernel vcan0, in one VM boot (issue 24, acceptance "with stabilizer-dsp on vcan0 in the VM
tests"): `pytest examples/dsp_acceptance --hil-bus vcan0 --hil-dsp c` runs in the guest,
each run starting stabilizer-dsp (the DSP kit's C, built here on the host into the shared
dir) on vcan0, as `hil loop --bus vcan0 --dsp-impl c` does.

Under TCG a 1 kHz loop cannot keep its deadlines (tests/vm/bridge_checks.py), and at 50 Hz
with a 200 ms watchdog (what tests/vm runs) this suite measured 4 of 50 commands late and a
watchdog trip on a clean bus (the guest is woken up to ~150 ms late): it runs a snapshot
of bench.yaml at 20 Hz with a 1 s watchdog and the PID (the controller
tests/vm/dspkit_checks.py runs at a low rate). bounds.py names that preset (bench-20hz)
with an on-time bound only, so the step and road tests skip with that reason; the other
six must pass (the handshake between runs among them: stabilizer-dsp started for each run,
re-enabling a plant that starts safe). The JUnit XML the
guest writes is read back here. Nothing about wall-clock time is asserted.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from hil.config.preset import load_preset
from hil.dspkit.build import ensure_built
from hil.run.factory import nominal_model

pytestmark = [pytest.mark.vm, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
SUITE = REPO / "examples" / "dsp_acceptance"
VM_TIMEOUT_S = 1800
NEEDS_BOUNDS = {"test_the_step_settles_within_the_bounds",
                "test_a_road_run_within_the_mu_theta_bound"}


def low_rate_preset(dest: Path) -> Path:
    data = yaml.safe_load((REPO / "configs" / "presets" / "bench.yaml").read_text())
    data["rate_hz"] = 20
    data["bridge"]["watchdog_ms"] = 1000
    data["description"] = "bench at 20 Hz, 1 s watchdog (tests/vm/test_vm_dsp_acceptance.py)"
    path = dest / "bench-20hz.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_example_suite_passes_against_stabilizer_dsp_on_vcan0(vm_run, tmp_path):
    share = tmp_path
    preset = low_rate_preset(share)
    build_dir = share / "build"
    ensure_built(nominal_model, [load_preset(str(preset))], root=build_dir)
    xml = share / "junit.xml"
    run = vm_run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", str(SUITE),
                  "--rootdir", str(SUITE), "--hil-bus", "vcan0", "--hil-dsp", "c",
                  "--hil-preset", str(preset), "--hil-controller", "pid",
                  "--hil-out", str(share / "runs"), f"--junitxml={xml}"],
                 timeout_s=VM_TIMEOUT_S, shares=[share],
                 env={"STABILIZER_DSPKIT_BUILD": str(build_dir)})
    said = f"exit {run.returncode}\n{run.stdout[-4000:]}\n{run.stderr[-2000:]}"
    assert xml.is_file(), said
    cases = {c.attrib["name"]: c for c in ET.parse(xml).iter("testcase")}
    assert len(cases) == 8, said
    failed = [n for n, c in cases.items() if c.find("failure") is not None
              or c.find("error") is not None]
    assert not failed, said
    skipped = {n for n, c in cases.items() if c.find("skipped") is not None}
    assert skipped == NEEDS_BOUNDS, said
    for name in skipped:
        assert "bound for preset 'bench-20hz'" in cases[name].find("skipped").attrib["message"]
    runs = [p.attrib["value"] for p in ET.parse(xml).iter("property")
            if p.attrib["name"] == "hil_run_dir"]
    assert all("vcan0" in (Path(d) / "summary.json").read_text() for d in runs), runs
