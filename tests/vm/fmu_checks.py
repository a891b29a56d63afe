"""Runs INSIDE the VM (tools/vm.py): an FMU as the plant over a real kernel vcan0 (issue 23,
acceptance "The VM test").

Usage: python tests/vm/fmu_checks.py SHARE [CHECK ...]

The plant is `hil run --bus vcan0 --plant-fmu SHARE/inputs/plant.fmu` (our plant, exported
by the host before the boot: tests/vm/test_vm_fmu.py); the DSP is `hil dsp --impl c`, which
replaces itself with `stabilizer-dsp` (built on the host, found by its content hash:
STABILIZER_DSPKIT_BUILD). The harness of bridge_checks.py runs it, so this imports the
standard library only. Check:

  fmu_lockstep  a step run (4 s, the step at 2 s) in lock-step, candump -L capturing it
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bridge_checks as bc  # noqa: E402

CONTROLLER = "smc_rbf"
LOCKSTEP_S = "4"


def check_fmu_lockstep(work: Path, dest: Path, inputs: Path) -> dict:
    return bc.two_process_run(work, dest, str(inputs / "bench.yaml"), LOCKSTEP_S,
                              ["--mode", "lockstep", "--plant-fmu", str(inputs / "plant.fmu")],
                              ["--impl", "c", "--controller", CONTROLLER])


if __name__ == "__main__":
    bc.CHECKS.clear()
    bc.CHECKS.update(fmu_lockstep=check_fmu_lockstep)
    sys.exit(bc.main())
