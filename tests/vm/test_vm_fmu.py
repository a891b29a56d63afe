"""An FMU as the plant over a real kernel vcan0 against the C DSP (issue 23, acceptance
"The VM test": `hil run --bus vcan0 --plant-fmu plant.fmu` against `stabilizer-dsp`
completes a lock-step step run with no safe-state entry).

The host exports the plant (`hil fmu-export`, bench snapshot) and builds the DSP kit into
the shared dir before the boot; one VM boot runs tests/vm/fmu_checks.py. Meanwhile the host
runs the same lock-step run with the same FMU and the same C (through ctypes) on the
virtual bus: the vcan0 run must equal it to 1e-9 rad. Nothing about wall-clock time is
asserted (TCG).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hil.config.preset import load_preset
from hil.dspkit.build import ensure_built
from hil.record.signals_file import read_signals
from hil.run.factory import nominal_model

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))
import fmu_checks  # noqa: E402
from test_vm_bridge import assert_recording_complete, events, snapshot_presets  # noqa: E402

pytestmark = pytest.mark.vm

VM_TIMEOUT_S = 900


def hil(*args: str) -> list[str]:
    return [sys.executable, "-m", "hil", *args]


@pytest.fixture(scope="module")
def guest(vm_run, tmp_path_factory):
    pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
    share = tmp_path_factory.mktemp("vm-fmu")
    inputs = share / "inputs"
    inputs.mkdir()
    bench, _ = snapshot_presets(inputs)
    fmu = inputs / "plant.fmu"
    subprocess.run(hil("fmu-export", str(fmu), "--preset", str(bench)), check=True, cwd=REPO,
                   stdout=subprocess.DEVNULL)
    build_dir = share / "build"
    ensure_built(nominal_model, [load_preset(str(bench))], root=build_dir)
    env = {"STABILIZER_DSPKIT_BUILD": str(build_dir)}
    ref_out = share / "host-ref"
    ref = subprocess.Popen(
        hil("loop", "--mode", "lockstep", "--dsp-impl", "c", "--controller",
            fmu_checks.CONTROLLER, "--preset", str(bench), "--duration-s",
            fmu_checks.LOCKSTEP_S, "--plant-fmu", str(fmu), "--quiet", "--out", str(ref_out)),
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO,
        env={**os.environ, **env})
    run, error = None, None
    try:
        run = vm_run([sys.executable, str(HERE / "fmu_checks.py"), str(share)], cwd=REPO,
                     timeout_s=VM_TIMEOUT_S, shares=[share], env=env)
    except Exception as e:  # noqa: BLE001 - partial results still count
        error = f"{type(e).__name__}: {e}"
    res = share / "results.json"
    results = json.loads(res.read_text()) if res.is_file() else None
    yield {"share": share, "run": run, "error": error, "results": results, "ref": ref,
           "ref_out": ref_out, "fmu": fmu}
    if ref.poll() is None:
        ref.kill()


def test_hil_run_with_an_fmu_plant_against_stabilizer_dsp_lockstep_no_safe_state(guest):
    run, results = guest["run"], guest["results"]
    said = guest["error"] or (f"exit {run.returncode}\n{run.stdout[-3000:]}\n"
                              f"{run.stderr[-3000:]}" if run is not None else "")
    assert results is not None and "fmu_lockstep" in results, said
    r = results["fmu_lockstep"]
    assert r["ok"], f"fmu_lockstep failed in the guest:\n{r['detail']}"
    detail = r["detail"]
    print(f"guest {results['_guest']}: fmu_lockstep in {r['elapsed_s']} s")
    assert detail["run_rc"] == 0 and detail["dsp_rc"] == 0, detail
    assert any("[C kit]" in line for line in detail["dsp_said"]), detail["dsp_said"]
    d = guest["share"] / "fmu_lockstep"
    s = json.loads((d / "summary.json").read_text())
    assert s["mode"] == "lockstep" and s["ended"] == "completed" and s["exit_code"] == 0
    assert s["loop"]["safe_state_entries"] == 0 and s["loop"]["rejected"] == {}
    assert "vcan0" in s["bus"] and s["plant_fmu"]["fmi_version"] == "2.0"
    assert not [e for e in events(d) if e["kind"] in ("safe_state", "plant_fmu")]
    sig = assert_recording_complete(d, s)
    assert len(sig["tick"]) == round(float(fmu_checks.LOCKSTEP_S) * 1000)
    assert float(np.abs(sig["theta_el_rad"]).max()) > 1e-3  # the step was made
    ref = guest["ref"]
    _, err = ref.communicate(timeout=600)
    assert ref.returncode == 0, err[-3000:]
    host = read_signals(guest["ref_out"] / "signals.csv")
    for col in ("theta_az_rad", "theta_el_rad"):
        np.testing.assert_allclose(sig[col], host[col], rtol=0, atol=1e-9, err_msg=col)
