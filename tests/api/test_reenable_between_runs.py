"""The re-enable handshake between two runs of one ``Bench(dsp="external")`` (issue 24): a run
that ended in a safe state makes the next start in it, at zero torque until the DSP sends
REENABLE_REQUEST then ENABLE (docs/dsp-kit.md). The external DSP is played by the software
DSP (hil.run.dsp.run_dsp, what ``hil dsp`` runs) in a thread of its own, on a virtual bus
channel private to the test: the Bench cannot tell it from the bench DSP.

The second run is lock-step, so every tick is answered whatever the machine's load; what
is asserted is which rows are at zero torque, read from the signals and checked against
the frames on the wire (traffic.log), never how long anything took.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import protocol
from hil.api import Bench, simulate
from hil.api.bench import drain
from hil.bus.echo import EchoSuppressingBus
from hil.bus.open import open_bus
from hil.cli.main import main
from hil.config import scenarios
from hil.config.bus_profile import load_bus_profile
from hil.config.faults import parse_faults
from hil.config.preset import load_preset
from hil.errors import ConfigError
from hil.run.dsp import run_dsp

_channels = itertools.count()
CONTROLLER = "pid"
STALL = "dsp_stall_at_s=0.2,dsp_stall_for_s=60"  # the DSP stops answering for good


@pytest.fixture
def profile(tmp_path: Path) -> Path:
    """A virtual bus on a channel of this test's own."""
    path = tmp_path / "bus.yaml"
    path.write_text(f"interface: virtual\nchannel: ext2-{next(_channels)}\nhost_dsp: process\n")
    return path


@contextmanager
def external_dsp(profile: Path, duration_s: float, *, faults: str | None = None,
                 reenable_after_ms: float | None = None) -> Iterator[dict[str, Any]]:
    """The software DSP in a thread on ``profile``, for one run of ``duration_s`` (a step):
    it answers until the plant says the run is over (its IDLE status), as ``hil dsp`` does."""
    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=duration_s),
                               preset.dt_s)
    result: dict[str, Any] = {}

    def serve() -> None:
        how, dsp = run_dsp(preset, scenario, load_bus_profile(str(profile)), CONTROLLER,
                           faults=parse_faults(faults), reenable_after_ms=reenable_after_ms,
                           idle_timeout_s=30.0)
        result.update(how=how, answered=dsp.answered)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield result
    finally:
        thread.join(timeout=120.0)
    assert not thread.is_alive(), "the DSP thread did not end with the plant's run"


def trip(bench: Bench, profile: Path) -> Any:
    """Run 1: the DSP stalls, the watchdog trips, the run ends in the safe state."""
    with external_dsp(profile, 0.5, faults=STALL) as dsp:
        first = bench.run(duration_s=0.5)
    assert dsp["how"] == "plant_finished", dsp
    assert first.ended == "fault" and first.loop["safe_at_end"], first
    assert first.loop["start_safe"] is None, first  # the Bench's first run starts running
    return first


def commands(run: Any) -> list[protocol.TorqueCommand]:
    """The DSP's torque commands on the wire, as the plant received them."""
    out = []
    for msg in run.traffic:
        frame = protocol.decode(msg)
        if isinstance(frame, protocol.TorqueCommand):
            out.append(frame)
    return out


def plant_states(run: Any) -> list[protocol.State]:
    """The plant's status heartbeats on the wire, in order."""
    out = []
    for msg in run.traffic:
        frame = protocol.decode(msg)
        if isinstance(frame, protocol.Status) and frame.node == protocol.Node.PLANT:
            out.append(frame.state)
    return out


def test_a_run_after_a_trip_starts_safe_until_the_dsp_re_enables(tmp_path, profile):
    with Bench(bus=str(profile), dsp="external", out_dir=tmp_path / "runs",
               spin_ms=0.0) as bench:
        first = trip(bench, profile)
        assert bench.carried is not None and bench.carried.from_run == first.run_dir
        with external_dsp(profile, 0.6, reenable_after_ms=100) as dsp:
            second = bench.run(duration_s=0.6, mode="lockstep")
        assert dsp["how"] == "plant_finished", dsp
        assert bench.carried is None  # it ended running: nothing for a third run

    start = second.loop["start_safe"]
    assert start["reason"] == "carried" and start["from_run"] == first.run_dir.name, start
    assert start["faults"] == first.loop["faults_active_at_end"] == ["watchdog"], start
    assert second.ended == "completed" and second.exit_code == 0, second
    assert second.loop["first_fault"] is None and second.loop["safe_state_entries"] == 0

    # events.jsonl: the run starts safe at tick 0, then the DSP's re-enable
    kinds = [e["kind"] for e in second.events]
    assert kinds[0] == "start_safe" and second.events[0]["tick"] == 0, kinds
    assert "carried from run" in second.events[0]["detail"], second.events[0]
    back = [e for e in second.events if e["kind"] == "reenable"]
    assert len(back) == 1 and second.loop["reenables"] == 1, kinds
    assert start["reenabled_at_s"] == back[0]["t_s"] > 0, (start, back)

    # the wire: the DSP answered with ENABLE while the plant held zero torque, then sent
    # REENABLE_REQUEST and ENABLE; the plant's heartbeat said SAFE_STOP until then
    cmds = commands(second)
    request = next(i for i, c in enumerate(cmds) if c.mode == protocol.Mode.REENABLE_REQUEST)
    assert request > 0 and all(c.mode == protocol.Mode.ENABLE for c in cmds[:request]), request
    enable_tick = next(c.tick_echo for c in cmds[request + 1:] if c.mode == protocol.Mode.ENABLE)
    states = plant_states(second)
    running = [s for s in states if s != protocol.State.IDLE]
    assert running[0] == protocol.State.SAFE_STOP and running[-1] == protocol.State.RUNNING

    # the signals: safe and at zero torque exactly up to the tick the ENABLE answered
    signals = second.signals
    safe = signals["safe_state"].to_numpy() > 0.5
    tau = np.abs(signals[["tau_cmd_az_nm", "tau_cmd_el_nm"]].to_numpy())
    held = start["ticks_held_safe"]
    assert held == enable_tick, (held, enable_tick)
    assert safe[:held].all() and not safe[held:].any(), held
    assert np.all(tau[:held] == 0.0), tau[:held].max()
    assert tau[held:].max() > 0.0, "no torque after the re-enable"


def test_a_dsp_that_never_re_enables_keeps_the_next_run_at_zero_torque(tmp_path, profile):
    with Bench(bus=str(profile), dsp="external", out_dir=tmp_path / "runs",
               spin_ms=0.0) as bench:
        first = trip(bench, profile)
        with external_dsp(profile, 0.4) as dsp:  # no reenable_after_ms: a person decides
            second = bench.run(duration_s=0.4, mode="lockstep")
        carried = bench.carried

    loop = second.loop
    # every tick answered in time (and the last measurement, which no tick steps, too)
    assert loop["ticks"] == loop["commands_on_time"] == 400, loop
    assert dsp["answered"] >= 400, dsp
    signals = second.signals
    assert (signals["safe_state"].to_numpy() > 0.5).all()
    assert np.all(signals[["tau_cmd_az_nm", "tau_cmd_el_nm"]].to_numpy() == 0.0)
    start = loop["start_safe"]
    assert start["reenabled_at_s"] is None and start["ticks_held_safe"] == 400, start
    assert loop["reenables"] == 0 and loop["safe_at_end"], loop
    assert all(c.mode == protocol.Mode.ENABLE for c in commands(second))
    # counted and reported: a run that never left its safe state is no pass
    assert second.ended == "fault" and second.exit_code == 1, second
    assert second.summary["cause"]["kind"] == "not_reenabled", second.summary["cause"]
    assert "400 ticks at zero torque" in second.summary["cause"]["detail"]
    # and the next run would start safe too, the first run's fault still named
    assert carried is not None and carried.from_run == second.run_dir, carried
    assert carried.faults == ("watchdog",), carried
    assert first.run_dir != second.run_dir


def test_a_software_dsp_s_bench_carries_only_when_asked(tmp_path):
    stall = "dsp_stall_at_s=0.1,dsp_stall_for_s=60"
    with Bench(dsp="python", out_dir=tmp_path / "plain", controller=CONTROLLER) as bench:
        bench.run(duration_s=0.3, faults=stall)
        fresh = bench.run(duration_s=0.3, mode="lockstep")
        assert bench.carried is None
    assert fresh.loop["start_safe"] is None and not fresh.signals["safe_state"].any()

    with Bench(dsp="python", out_dir=tmp_path / "carry", controller=CONTROLLER,
               carry_safe=True) as bench:
        first = bench.run(duration_s=0.3, faults=stall)
        second = bench.run(duration_s=0.3, mode="lockstep", reenable_after_ms=50)
    assert second.loop["start_safe"]["from_run"] == first.run_dir.name
    assert second.loop["reenables"] == 1 and second.ended == "completed", second
    held = second.loop["start_safe"]["ticks_held_safe"]
    assert 0 < held < second.loop["ticks"]
    assert np.all(second.signals["tau_cmd_el_nm"].to_numpy()[:held] == 0.0)


def test_start_safe_asked_of_one_run(tmp_path):
    with Bench(dsp="python", out_dir=tmp_path, controller=CONTROLLER) as bench:
        run = bench.run(duration_s=0.3, mode="lockstep", start_safe=True, reenable_after_ms=50)
    start = run.loop["start_safe"]
    assert start == {"reason": "asked", "from_run": None, "faults": [],
                     "reenabled_at_s": start["reenabled_at_s"],
                     "ticks_held_safe": start["ticks_held_safe"]}
    assert start["reenabled_at_s"] is not None and run.ended == "completed", run


@pytest.mark.parametrize("make, words", [
    (lambda p: Bench(dsp="external", carry_safe=False, out_dir=p), "always carries"),
    (lambda p: Bench(dsp="python", carry_safe="yes", out_dir=p), "carry_safe must be True"),
    (lambda p: Bench(dsp="python", out_dir=p).run(duration_s=0.1, start_safe="yes"),
     "start_safe must be True or False"),
    (lambda p: simulate(duration_s=0.1, start_safe=True, out=str(p)), "no safety supervisor"),
])
def test_bad_carry_and_start_options_are_refused_in_one_line(tmp_path, make, words):
    with pytest.raises(ConfigError, match=words) as info:
        make(tmp_path / "runs")
    assert "\n" not in str(info.value)
    assert not (tmp_path / "runs").exists()  # refused before anything ran


def test_hil_run_start_safe_against_an_external_dsp(tmp_path, profile, capsys):
    flags = ["run", "--bus", str(profile), "--mode", "lockstep", "--duration-s", "0.3",
             "--spin-ms", "0", "--quiet", "--start-safe"]
    with external_dsp(profile, 0.3, reenable_after_ms=50):
        assert main([*flags, "--out", str(tmp_path / "back")]) == 0
    assert "STARTED SAFE (asked): zero torque for" in capsys.readouterr().out
    with external_dsp(profile, 0.3):
        assert main([*flags, "--out", str(tmp_path / "held")]) == 1
    said = capsys.readouterr().out
    assert "ended=fault (exit 1): never re-enabled" in said, said
    assert "300 ticks at zero torque" in said, said


@pytest.mark.slow  # two `hil dsp` processes, each importing the package: ~6 s here
def test_the_handshake_between_runs_with_hil_dsp_in_another_process(tmp_path):
    """As above, the external DSP being ``hil dsp`` in a process of its own on a
    udp_multicast bus (a group and port of this test's own, as configs/buses/udp.yaml)."""
    port = 43200 + os.getpid() % 500
    profile = tmp_path / "udp.yaml"
    profile.write_text(f"interface: udp_multicast\nchannel: 239.74.163.9\noptions:\n"
                       f"  port: {port}\n  hop_limit: 1\n  fd: false\nechoes_own: true\n")

    def hil_dsp(*flags: str) -> subprocess.Popen:
        return subprocess.Popen(
            [sys.executable, "-m", "hil", "dsp", "--bus", str(profile), "--controller",
             CONTROLLER, "--quiet", "--idle-timeout-s", "60", *flags],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def heard() -> None:
        """Until the new DSP process's heartbeat is heard: a lock-step run's tick 0 must
        not go out before it listens (a bench DSP is up all along)."""
        bus = open_bus(load_bus_profile(str(profile)))
        try:
            for _ in range(240):
                msg = bus.recv(0.25)
                if msg is not None and isinstance(frame := protocol.decode(msg),
                                                  protocol.Status):
                    if frame.node == protocol.Node.DSP:
                        return
            raise AssertionError("the hil dsp process was never heard")
        finally:
            bus.shutdown()

    with Bench(bus=str(profile), dsp="external", out_dir=tmp_path / "runs", spin_ms=0.0,
               wait_dsp_s=60.0) as bench:
        dsp = hil_dsp("--faults", STALL, "--duration-s", "0.5")
        first = bench.run(duration_s=0.5)
        assert dsp.wait(timeout=60) == 0, dsp.communicate()
        dsp = hil_dsp("--reenable-after-ms", "100", "--duration-s", "0.6")
        heard()
        second = bench.run(duration_s=0.6, mode="lockstep")
        assert dsp.wait(timeout=60) == 0, dsp.communicate()
    assert first.loop["safe_at_end"], first
    start = second.loop["start_safe"]
    assert start["reason"] == "carried" and start["reenabled_at_s"] is not None, start
    held = start["ticks_held_safe"]
    signals = second.signals
    tau = np.abs(signals[["tau_cmd_az_nm", "tau_cmd_el_nm"]].to_numpy())
    assert held > 0 and np.all(tau[:held] == 0.0) and tau[held:].max() > 0.0, held
    assert second.ended == "completed", second


def test_drain_goes_past_our_own_echoes() -> None:
    """On a bus that hands back our own frames (udp_multicast), a DSP frame queued after
    our echo is drained too, not left to answer the next run's wait for the DSP."""
    import can

    channel = f"ext2-echo-{next(_channels)}"
    plant = EchoSuppressingBus(can.Bus(interface="virtual", channel=channel,
                                       receive_own_messages=True))
    dsp = can.Bus(interface="virtual", channel=channel)
    try:
        plant.send(protocol.encode(protocol.Status(
            node=protocol.Node.PLANT, state=protocol.State.IDLE,
            fault_flags=protocol.FaultFlags.NONE, tick=0, counter=0)))
        dsp.send(protocol.encode(protocol.Status(
            node=protocol.Node.DSP, state=protocol.State.RUNNING,
            fault_flags=protocol.FaultFlags.NONE, tick=500, counter=1)))
        assert drain(plant) == 1 and plant.echoes_dropped == 1
        assert plant.recv(0.0) is None
    finally:
        plant.shutdown()
        dsp.shutdown()
