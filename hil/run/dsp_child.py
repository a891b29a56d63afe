"""The software DSP as a child process of ``hil loop``, started from a serialised config.

With the DSP in its own process (buses that cross processes: udp_multicast, SocketCAN),
``hil loop`` writes what the DSP needs to know — the preset file and the overrides in
force, the scenario, the controller, the bus profile, the faults — to ``dsp_child.json``
in the run directory and starts ``python -m hil.run.dsp_child FILE``. The child rebuilds
exactly the same objects through :mod:`hil.config`; nothing goes through the command line,
so the composition layer never depends on the CLI.

The plant/model mismatch is the plant's business: it is not written to the file, and the
child drops a ``mismatch:`` section of the preset file too, so the DSP's side never
receives it (its controller is built from the preset's ``model:`` section alone).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.config.bus_profile import BusProfile, load_bus_profile
from hil.config.faults import FaultSpec
from hil.config.mismatch import NOMINAL
from hil.config.preset import BridgeSettings, Preset, load_preset
from hil.config.scenarios import Scenario, ScenarioSpec, build
from hil.errors import HilError

CHILD_IDLE_TIMEOUT_S = 30.0  # a child whose plant never starts does not linger


@dataclass(frozen=True)
class DspChildConfig:
    """Everything the child DSP rebuilds its run from (JSON-serialisable)."""

    preset_path: str
    rate_hz: float
    bridge: dict[str, Any]
    scenario: dict[str, Any]
    controller: str
    bus: str
    faults: dict[str, Any]
    reenable_after_ms: float | None = None
    cpu: int | None = None
    rt_priority: int | None = None  # SCHED_FIFO for the child too (hil.loop.rt)
    lock_memory: bool = False  # mlockall in the Python child (not for stabilizer-dsp)
    impl: str = "python"  # "c": stabilizer-dsp (the DSP kit, SocketCAN only)
    idle_timeout_s: float = CHILD_IDLE_TIMEOUT_S

    @classmethod
    def of(cls, preset: Preset, scenario: Scenario, profile: BusProfile, controller: str,
           faults: FaultSpec, reenable_after_ms: float | None,
           cpu: int | None, impl: str = "python", rt_priority: int | None = None,
           lock_memory: bool = False) -> DspChildConfig:
        return cls(
            preset_path=str(preset.path), rate_hz=preset.rate_hz,
            bridge=dataclasses.asdict(preset.bridge),
            scenario=scenario.spec.as_dict(), controller=controller,
            bus=str(profile.path or profile.name), faults=faults.as_dict(),
            reenable_after_ms=reenable_after_ms, cpu=cpu, impl=impl,
            rt_priority=rt_priority, lock_memory=lock_memory,
        )

    def write(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(dataclasses.asdict(self), indent=1), encoding="utf-8")
        return path

    @classmethod
    def read(cls, path: Path) -> DspChildConfig:
        return cls(**json.loads(Path(path).read_text(encoding="utf-8")))

    def rebuild(self) -> tuple[Preset, Scenario, BusProfile, FaultSpec]:
        """The preset (with the parent's overrides, without any mismatch), scenario, bus and
        faults of the run."""
        # allow_implausible: the parent checked the plant (and may have allowed it); the DSP
        # uses the model and gains only
        preset = dataclasses.replace(load_preset(self.preset_path, allow_implausible=True),
                                     rate_hz=self.rate_hz,
                                     bridge=BridgeSettings(**self.bridge), mismatch=NOMINAL)
        scenario = build(ScenarioSpec(**self.scenario), preset.dt_s)
        faults = dict(self.faults)
        faults["delay_ticks"] = tuple(faults["delay_ticks"])
        return preset, scenario, load_bus_profile(self.bus), FaultSpec(**faults)


def spawn(config: DspChildConfig, out_dir: Path) -> subprocess.Popen[bytes]:
    """Start the child DSP on ``config`` (written to ``out_dir/dsp_child.json``).

    ``impl`` "c" starts ``stabilizer-dsp`` (built from the DSP kit if needed) with the
    run's arguments instead of the Python DSP.
    """
    path = config.write(Path(out_dir) / "dsp_child.json")
    if config.impl != "c":
        return subprocess.Popen([sys.executable, "-m", "hil.run.dsp_child", str(path)],
                                stdin=subprocess.DEVNULL)
    from hil.dspkit import process
    from hil.run.factory import nominal_model

    preset, scenario, profile, faults = config.rebuild()
    argv = process.c_dsp_argv(profile, preset, scenario.reference, config.controller,
                              nominal_model, faults=faults,
                              reenable_after_ms=config.reenable_after_ms,
                              idle_timeout_s=config.idle_timeout_s)
    cpu, priority = config.cpu, config.rt_priority

    def pin_child() -> None:  # runs in the child between fork and exec (both survive exec)
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
        if priority is not None:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))

    return subprocess.Popen(argv, stdin=subprocess.DEVNULL, preexec_fn=pin_child)


def main(argv: list[str] | None = None) -> int:
    from hil.loop import rt
    from hil.run.dsp import dsp_outcome, run_dsp

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m hil.run.dsp_child DSP_CHILD.json", file=sys.stderr)
        return 2
    try:
        cfg = DspChildConfig.read(Path(args[0]))
        preset, scenario, profile, faults = cfg.rebuild()
        rt.apply(cfg.rt_priority, cfg.lock_memory, cfg.cpu)
        how, dsp = run_dsp(preset, scenario, profile, cfg.controller, faults=faults,
                           reenable_after_ms=cfg.reenable_after_ms,
                           idle_timeout_s=cfg.idle_timeout_s)
    except HilError as exc:
        print(f"hil dsp (child): error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (OSError, ValueError, TypeError, KeyError) as exc:
        print(f"hil dsp (child): error: {args[0]}: {exc}", file=sys.stderr)
        return 2
    line, code = dsp_outcome(how, dsp)
    print(line, file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
