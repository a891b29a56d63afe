"""``stabilizer-dsp``'s command line for a run: the C DSP as its own process on SocketCAN.

``hil dsp --impl c`` (and so ``hil loop --bus vcan0 --dsp-impl c``, whose child is ``hil
dsp``) builds the kit if needed and replaces itself with ``stabilizer-dsp``, given the run's
preset, controller, tick, reference, re-enable and fault injection in plant ticks (the
arithmetic of hil.dspkit.presets_c, done once here in Python).
"""

from __future__ import annotations

import os
from pathlib import Path

from hil.config.bus_profile import BusProfile
from hil.config.faults import FaultSpec
from hil.config.preset import Preset
from hil.controllers import registry
from hil.errors import ConfigError

from . import presets_c as pc
from .build import ensure_built
from .side import fault_ticks, kit_presets


def check_bus(profile: BusProfile) -> None:
    """stabilizer-dsp speaks SocketCAN only; one line for any other bus."""
    if profile.interface != "socketcan":
        raise ConfigError(
            f"--impl c: stabilizer-dsp runs on SocketCAN (vcan0, can0), not on bus "
            f"{profile.describe()}; on the in-process virtual bus use hil loop --dsp-impl c")


def stabilizer_dsp_argv(exe: Path, profile: BusProfile, preset: Preset, reference: object,
                        controller: str, *, faults: FaultSpec | None = None,
                        reenable_after_ms: float | None = None,
                        idle_timeout_s: float | None = None) -> list[str]:
    """The full argv of stabilizer-dsp for this run."""
    dt_s = preset.dt_s
    ref = pc.tick_reference(reference, dt_s)
    argv = [str(exe), "--interface", profile.channel, "--preset", preset.name,
            "--controller", controller, "--dt-s", repr(dt_s),
            "--status-every", str(pc.status_every_ticks(preset.bridge.status_period_ms, dt_s)),
            "--reference", ",".join([str(ref.step_tick),
                                     *map(repr, (*ref.qd_before_rad, *ref.qd_after_rad))])]
    after = pc.reenable_after_ticks(reenable_after_ms, dt_s)
    if after != pc.NEVER:
        argv += ["--reenable-after-ticks", str(after)]
    kill, (stall_from, stall_until) = fault_ticks(faults or FaultSpec(), dt_s)
    if kill != pc.NEVER:
        argv += ["--kill-at-tick", str(kill)]
    if stall_from != pc.NEVER:
        argv += ["--stall-ticks", f"{stall_from},{stall_until}"]
    if idle_timeout_s is not None:
        argv += ["--idle-timeout-s", repr(idle_timeout_s)]
    return argv


def c_dsp_argv(profile: BusProfile, preset: Preset, reference: object, controller: str,
               nominal: pc.NominalFactory, **kwargs: object) -> list[str]:
    """Check the bus and controller, build the kit for the preset, return the argv."""
    check_bus(profile)
    pc.check_controller(controller, preset)
    built = ensure_built(nominal, kit_presets(preset))
    return stabilizer_dsp_argv(built.exe, profile, preset, reference,
                               registry.c_port(controller),  # the kit's name of the law
                               **kwargs)  # type: ignore[arg-type]


def exec_c_dsp(argv: list[str]) -> int:
    """Become stabilizer-dsp (same pid: the parent's wait and kill reach the C program)."""
    os.execv(argv[0], argv)
    return 127  # pragma: no cover - execv does not return


__all__ = ["c_dsp_argv", "check_bus", "exec_c_dsp", "stabilizer_dsp_argv"]
