"""The plant end of the bridge: the real-time (or lock-step) loop around the plant model.

Each tick k -> k+1 (ros2_control's read -> update -> write, on absolute deadlines):

1. wait for the deadline ``t0 + (k+1)*period`` (realtime) or for the command answering
   tick k (lock-step), taking every frame as it arrives;
2. take the newest valid torque command (zero-order hold; its age ``k - tick_echo`` is
   known and recorded), let the safety supervisor decide what reaches the actuators;
3. step the plant over [k, k+1] with it, record row k;
4. send the measurement frames of tick k+1; the status heartbeat, when due, goes out once
   the command answering k+1 is in (or at the next deadline if it never comes): nothing is
   sent between a measurement and its command (a cold code path there cost 40-80 us of
   round trip every 50th tick, measured here).

A command that answers tick k within the period is therefore applied over [k, k+1] of
plant time, exactly as in the offline simulation: a realtime run with every command on
time, a lock-step run and ``hil sim --quantize-wire`` give the same trajectory.

The loop only touches the bus through ``can.BusABC`` (send / recv), the clock through
``Clock``; an ``idle`` callable lets a software DSP living in the same thread answer
(hil loop on the virtual bus) without any thread switch.
"""

from __future__ import annotations

import gc
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import can

import protocol
from hil.config.preset import BridgeSettings
from hil.controllers import MeasurementLike, Reference
from hil.loop import osstat, wire
from hil.loop.clock import Clock, wait_until
from hil.loop.closed_loop import PlantTick
from hil.loop.safety import Supervisor
from hil.loop.timing import Histogram
from hil.record.recorder import Recorder
from plant import Plant

# Rejections are all counted; the first few of each reason are also logged one by one,
# then one in every LOG_EVERY (a fuzzing run must not fill the disk with events).
LOG_FIRST = 20
LOG_EVERY = 1000
MAX_SEND_ERRORS_IN_ROW = 50
STALE_TICKS = 64  # a command answering a tick this far back counts as missing
# Rows waiting in memory are lost if the process is killed: the slack writes them once this
# much run is waiting even before the command is in, the tick itself at twice it.
PENDING_ROWS_S = 0.1
# The live status (hil.live) in the slack: at most every STATUS_EVERY_S, once the command
# is in and the recording written, with STATUS_MARGIN_S (or 0.3 period) left: a snapshot and
# a non-blocking write (88-95 us p50, BENCHMARKS.md), drawn in another process (hil.live.view)
STATUS_EVERY_S = 0.25
STATUS_MARGIN_S = 200e-6


@dataclass
class LoopStats:
    """What the loop counts; goes into summary.json's ``loop`` section."""

    ticks: int = 0
    overruns: int = 0
    # Each stepped tick k counts once, in exactly one of on time / late / missing, so the
    # three add up to ``ticks`` once the run is over (pending ones are decided later):
    commands_on_time: int = 0  # the command answering tick k arrived before k was stepped
    commands_late: int = 0  # it arrived after k was stepped (within STALE_TICKS)
    commands_missing: int = 0  # it never arrived (or over STALE_TICKS late)
    commands_ahead: int = 0  # tick_echo beyond the plant's tick (replayed traffic)
    loop_s: float = 0.0  # wall time from tick 0 to the end of the last tick
    send_errors: int = 0
    recv_errors: int = 0
    rejected: Counter = field(default_factory=Counter)
    tick_late_us: Histogram = field(default_factory=Histogram)
    rtt_us: Histogram = field(default_factory=Histogram)
    work_us: Histogram = field(default_factory=Histogram)
    os: dict = field(default_factory=dict)  # hil.loop.osstat.delta over the realtime ticks
    end_stop_hits_safe: int = 0  # end-stop hits while the supervisor held zero torque
    first_end_stop_safe_s: float | None = None  # plant time of the first of them


class PlantSide:
    """Plant model + receiver + safety supervisor + recorder, speaking the PLANT side."""

    def __init__(
        self,
        bus: can.BusABC,
        plant: Plant,
        reference: Reference,
        bridge: BridgeSettings,
        recorder: Recorder,
        clock: Clock,
        *,
        idle: Callable[[], None] | None = None,
        on_tick: Callable[[int], None] | None = None,
        refresh: Callable[[int], None] | None = None,
        refresh_every_s: float = 0.5,
    ) -> None:
        self.bus = bus
        self.bridge = bridge
        self.rec = recorder
        self.clock = clock
        self.idle = idle
        self.on_tick = on_tick
        self.dt_s = plant.dt_s
        self.plant = plant
        # refresh(k): the running summary.json (hil.run.progress), in the slack, at most
        # every refresh_every_s of run
        self._refresh = refresh
        self._refresh_every = max(1, round(refresh_every_s / plant.dt_s))
        self._refresh_next_k = self._refresh_every
        self._rows_bound = max(1, round(PENDING_ROWS_S / plant.dt_s))
        self._tick = PlantTick(plant, reference, plant.dt_s)
        self.receiver = protocol.Receiver(max_delta_counter=bridge.max_delta_counter)
        self.stats = LoopStats()
        self.k = 0
        self.cmd: protocol.TorqueCommand | None = None
        self.cmd_rx_s = math.nan
        self._sent_s: dict[int, float] = {}
        self._answered: set[int] = set()
        self._rtt_this_tick = math.nan
        self.supervisor = Supervisor(
            watchdog_s=bridge.watchdog_s,
            max_bad_in_row=bridge.max_bad_frames_in_row,
            on_event=self.event,
            start_s=0.0,
            reenable_mode=int(protocol.Mode.REENABLE_REQUEST),
            enable_mode=int(protocol.Mode.ENABLE),
        )
        self._status_every = max(1, round(bridge.status_period_s / self.dt_s))
        self._status_counter = 0
        self._status_due = False
        self._send_errors_in_row = 0
        self.stop_reason: str | None = None  # set by a signal handler or a fatal error
        self.ended = "completed"
        self.dsp_seen = False
        self._meas: MeasurementLike | None = None
        self.saturation_flag = False
        self._status_line: Callable[[PlantSide], None] | None = None  # the live status hook
        self._next_status_s = 0.0
        self._next_tenth_k = self._tenth_ticks = 1
        self._status_margin_s = STATUS_MARGIN_S

    # -- events and frames ---------------------------------------------------------------
    def event(self, kind: str, detail: str) -> None:
        self.rec.event(self.k * self.dt_s, self.k, kind, detail)

    def _now_s(self) -> float:
        """Time for the watchdog: plant time, k * dt_s, in both modes.

        In realtime the ticks follow the wall clock, so a DSP that stops answering trips
        the watchdog after watchdog_ms as measured on the wall; but a stall of this process
        (measured here: the host deschedules it for 5-20 ms a few times a minute) freezes
        the plant too and must not count as the DSP's silence: the commands are waiting
        in the queue when it resumes.
        """
        return self.k * self.dt_s

    def send(self, frame: Any) -> None:
        msg = protocol.encode(frame)
        try:
            self.bus.send(msg)
        except (can.CanError, OSError) as exc:
            self.stats.send_errors += 1
            self._send_errors_in_row += 1
            if self._send_errors_in_row == 1 or self._send_errors_in_row % 100 == 0:
                self.event("send_error", f"{type(exc).__name__}: {exc}")
            if self._send_errors_in_row >= MAX_SEND_ERRORS_IN_ROW:
                self.supervisor.trip(self.k * self.dt_s, "bus_error",
                                     f"{self._send_errors_in_row} send errors in a row: {exc}")
                self.stop_reason = self.stop_reason or "bus_error"
            return
        self._send_errors_in_row = 0
        self.rec.sent(msg)

    def poll(self, timeout_s: float) -> None:
        """Take every frame waiting (blocking up to ``timeout_s`` for the first)."""
        if self.idle is not None:
            self.idle()
        try:
            msg = self.bus.recv(timeout_s)
            while msg is not None:
                self._on_msg(msg)
                msg = self.bus.recv(0.0)
        except (can.CanError, OSError, ValueError) as exc:
            # a bus that fails to receive is gone: one event, safe state, end of the run
            self.stats.recv_errors += 1
            if self.stats.recv_errors == 1:
                self.event("recv_error", f"{type(exc).__name__}: {exc}")
            self.supervisor.trip(self.k * self.dt_s, "bus_error", f"receive failed: {exc}")
            self.stop_reason = self.stop_reason or "bus_error"

    def _on_msg(self, msg: can.Message) -> None:
        rx_s = self.clock.now()
        self.rec.frame(msg)
        now_s = self._now_s()
        try:
            frame = self.receiver.accept(msg)
        except protocol.ProtocolError as exc:
            self._reject(exc.reason, str(exc), now_s)
            return
        if isinstance(frame, protocol.TorqueCommand):
            if frame.tick_echo > self.k:
                # not an answer to anything sent yet: a replayed session (canplayer) or a
                # DSP counting on its own. Applied like any command (its age is negative
                # in signals.csv) and counted; lock-step never takes it as the answer.
                self.stats.commands_ahead += 1
            self.supervisor.on_valid_command(now_s, int(frame.mode))
            self.dsp_seen = True
            if self.cmd is None or frame.tick_echo >= self.cmd.tick_echo:
                self.cmd = frame
            sent = self._sent_s.pop(frame.tick_echo, None)
            if sent is not None:
                self._answered.add(frame.tick_echo)
                if frame.tick_echo < self.k:  # its tick was stepped without it
                    self.stats.commands_late += 1
                rtt = (rx_s - sent) * 1e6
                self.stats.rtt_us.add(rtt)
                if frame.tick_echo == self.k:
                    self._rtt_this_tick = rtt
        elif isinstance(frame, protocol.Status) and frame.node == protocol.Node.DSP:
            self.dsp_seen = True
            if frame.state == protocol.State.FAULT:
                self.supervisor.trip(now_s, "dsp_fault",
                                     f"DSP reports fault flags {int(frame.fault_flags):#06x}")
        else:
            self._reject("wrong_sender", f"{type(frame).__name__} is sent by the PLANT, "
                         "not the DSP: is a second plant on this bus?", now_s)

    def _reject(self, reason: str, detail: str, now_s: float) -> None:
        n = self.stats.rejected[reason] + 1
        self.stats.rejected[reason] = n
        if n <= LOG_FIRST or n % LOG_EVERY == 0:
            self.event("rejected", f"{reason} (#{n}): {detail}")
        self.supervisor.on_bad_frame(now_s, reason)

    # -- one tick -------------------------------------------------------------------------
    def send_measurement(self) -> None:
        meas = self.plant.measure()
        self._meas = meas
        angles, rates = wire.measurement_frames(meas)
        self._sent_s[meas.tick] = self.clock.now()
        self.send(angles)
        self.send(rates)
        if meas.tick % self._status_every == 0:
            self._status_due = True  # sent by send_due_status, after the command

    def send_due_status(self) -> None:
        if self._status_due:
            self._status_due = False
            self.send_status()

    def send_status(self, state: protocol.State | None = None) -> None:
        if state is None:
            state = protocol.State.SAFE_STOP if self.supervisor.safe else protocol.State.RUNNING
        self.send(protocol.Status(node=protocol.Node.PLANT, state=state,
                                  fault_flags=self.fault_flags(), tick=self.k,
                                  counter=self._status_counter))
        self._status_counter = protocol.next_counter(self._status_counter)

    def fault_flags(self) -> protocol.FaultFlags:
        names = {
            "watchdog": protocol.FaultFlags.WATCHDOG,
            "lockstep_timeout": protocol.FaultFlags.CONTROLLER_DEAD,
            "bad_frames": protocol.FaultFlags.BAD_FRAMES,
            "bus_error": protocol.FaultFlags.BUS_ERROR,
            "dsp_fault": protocol.FaultFlags.CONTROLLER_DEAD,
            "interrupted": protocol.FaultFlags.EMERGENCY_STOP,
        }
        flags = protocol.FaultFlags.NONE
        for f in self.supervisor.faults:
            flags |= names.get(f, protocol.FaultFlags.NONE)
        if self.saturation_flag:
            flags |= protocol.FaultFlags.TORQUE_SATURATED
        return flags

    def advance(self, tick_late_us: float) -> None:
        """Step the plant over [k, k+1] with the newest valid command and record row k."""
        k = self.k
        cmd = self.cmd
        if cmd is None:
            tau, mode, age = (0.0, 0.0), int(protocol.Mode.DISABLED), math.nan  # none yet
        else:
            tau, mode, age = (cmd.tau_az_nm, cmd.tau_el_nm), int(cmd.mode), k - cmd.tick_echo
        if k in self._answered:
            self.stats.commands_on_time += 1
        # else: late or missing, decided when its answer comes (_on_msg) or never does
        applied = self.supervisor.torque(tau, mode)
        truth = self.plant.truth()
        # the actuator saturates a demand beyond its limit (counted by the plant); the
        # status frame carries the flag while it lasts
        self.saturation_flag = truth.saturated_az or truth.saturated_el
        assert self._meas is not None  # send_measurement ran before the first tick
        self.rec.row(self._tick.record(
            k, self._meas, applied, truth=truth, cmd_age_ticks=age, safe=self.supervisor.safe,
            tick_late_us=tick_late_us, rtt_us=self._rtt_this_tick,
        ))
        hits = self.plant.end_stop_hits
        self._tick.step(applied)
        if self.supervisor.safe and self.plant.end_stop_hits > hits:
            # at zero torque nothing holds the gun: it falls onto its stop (said on the console)
            self.stats.end_stop_hits_safe += self.plant.end_stop_hits - hits
            if self.stats.first_end_stop_safe_s is None:
                self.stats.first_end_stop_safe_s = (k + 1) * self.dt_s
        self._rtt_this_tick = math.nan
        self.k = k + 1
        self.stats.ticks += 1
        # forget send times of ticks that will never be answered in time
        stale = k - STALE_TICKS
        if stale in self._sent_s:
            del self._sent_s[stale]
            if stale not in self._answered:
                self.stats.commands_missing += 1
        self._answered.discard(stale)
        if self.on_tick is not None:
            self.on_tick(self.k)

    # -- the two loops --------------------------------------------------------------------
    def run_realtime(self, n_ticks: int, spin_s: float,
                     status_line: Callable[[PlantSide], None] | None = None) -> None:
        # The cyclic GC stops the loop for 1-5 ms (gen 0/1) to 50 ms (gen 2) at random
        # ticks (measured here). What the loop allocates per tick (frames, rows, floats) is
        # acyclic and freed by reference counting, so the collector is off for the run:
        # everything allocated so far is collected once and frozen, and collection resumes
        # after the last tick. The soak benchmark watches RSS for growth.
        gc_was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        os_before = osstat.sample()
        self._t0 = self.clock.now()
        try:
            self._realtime_ticks(n_ticks, spin_s, status_line)
        finally:
            self.stats.loop_s = self.clock.now() - self._t0
            self.stats.os = osstat.delta(os_before, osstat.sample())
            gc.unfreeze()
            if gc_was_enabled:
                gc.enable()

    def _slack_poll(self, timeout_s: float) -> None:
        """The wait between ticks: write the recording once this tick's command is in
        (or when too much has piled up), one item per call while slack remains, then
        refresh the running summary when due and the slack is ample; otherwise take frames
        (and let an inline DSP answer)."""
        rec = self.rec
        answered = self.cmd is not None and self.cmd.tick_echo == self.k
        if answered and self._status_due:
            self.send_due_status()
            return
        remaining = self._deadline - self.clock.now()
        if rec.pending and remaining > self._flush_margin_s and (
            answered or rec.pending > 1000 or rec.signals.pending >= self._rows_bound
        ):
            rec.flush(1)
            return
        if (self._refresh is not None and self.k >= self._refresh_next_k
                and remaining > self._refresh_margin_s
                and ((answered and not rec.pending)
                     or self.k >= self._refresh_next_k + self._refresh_every)):
            self._refresh_now()
            return
        if answered and self._slack_status():
            return
        self.poll(timeout_s)

    def _refresh_now(self) -> None:
        assert self._refresh is not None
        self._refresh_next_k = self.k + self._refresh_every
        self._refresh(self.k)

    def _slack_status(self) -> bool:
        """Call the live status hook if it is due and the slack left is large; True if so."""
        hook = self._status_line
        if hook is None:
            return False
        now = self.clock.now()
        if (now < self._next_status_s and self.k < self._next_tenth_k) or (
                self._deadline - now <= self._status_margin_s):
            return False
        self._next_status_s = now + STATUS_EVERY_S
        while self._next_tenth_k <= self.k:
            self._next_tenth_k += self._tenth_ticks
        hook(self)
        return True

    def _stop_requested(self) -> bool:
        return bool(self.stop_reason)

    def _realtime_ticks(self, n_ticks: int, spin_s: float,
                        status_line: Callable[[PlantSide], None] | None) -> None:
        clock = self.clock
        period = self.dt_s
        self._flush_margin_s = max(0.2 * period, 150e-6)
        self._refresh_margin_s = max(0.5 * period, 400e-6)  # a refresh: ~0.2 ms measured
        self._status_margin_s = max(0.3 * period, STATUS_MARGIN_S)
        self._status_line = status_line
        self._next_status_s = self._t0
        self._tenth_ticks = max(1, n_ticks // 10)  # and at each tenth (a log's plain lines)
        self._next_tenth_k = self._tenth_ticks
        self.send_measurement()
        self._deadline = self._t0
        for _ in range(n_ticks):
            if self.stop_reason:
                break
            self._deadline += period  # absolute deadlines: next += period
            deadline = self._deadline
            wait_until(clock, deadline, self._slack_poll, spin_s, stop=self._stop_requested)
            if self.stop_reason:
                break
            start = clock.now()
            late_us = (start - deadline) * 1e6
            self.stats.tick_late_us.add(late_us)
            self.send_due_status()  # the command never came: the heartbeat goes anyway
            self.poll(0.0)
            self.supervisor.check(self._now_s())
            self.advance(late_us)
            self.send_measurement()
            if self.rec.pending > 4000 or self.rec.signals.pending >= 2 * self._rows_bound:
                # no slack for many ticks (a loop that is behind): write anyway, the
                # recording must stream to disk, memory stay bounded and a kill lose little
                self.rec.flush(400)
            end = clock.now()
            self.stats.work_us.add((end - start) * 1e6)
            if end > deadline + period:
                self.stats.overruns += 1

    def run_lockstep(self, n_ticks: int, timeout_s: float, spin_s: float = 0.0,
                     status_line: Callable[[PlantSide], None] | None = None) -> None:
        """Wait for the command answering each tick; poll without blocking for the first
        ``spin_s`` of each wait (a blocked process is woken late here, see run_realtime),
        then block in steps of at most 50 ms until ``timeout_s``. No deadline here: the
        live status is called between ticks, at most every STATUS_EVERY_S."""
        self._t0 = self.clock.now()
        next_status_s = self._t0
        self.send_measurement()
        for _ in range(n_ticks):
            if self.stop_reason:
                break
            k = self.k
            wait_start = self.clock.now()
            wait_end = wait_start + timeout_s
            spin_end = wait_start + spin_s
            while (self.cmd is None or self.cmd.tick_echo != k) and not self.stop_reason:
                remaining = wait_end - self.clock.now()
                if remaining <= 0:
                    self.supervisor.trip(k * self.dt_s, "lockstep_timeout",
                                         f"no command answering tick {k} within "
                                         f"{timeout_s * 1e3:g} ms")
                    self.stop_reason = "lockstep_timeout"
                    break
                self.poll(0.0 if self.clock.now() < spin_end else min(remaining, 0.05))
            if self.stop_reason:
                break
            self.send_due_status()
            self.supervisor.check(k * self.dt_s)
            self.advance(0.0)
            self.send_measurement()
            if self.rec.pending >= 512 or self.rec.signals.pending >= self._rows_bound:
                self.rec.flush()
            if self._refresh is not None and self.k >= self._refresh_next_k:
                self.rec.flush()
                self._refresh_now()
            if status_line is not None and self.clock.now() >= next_status_s:
                next_status_s = self.clock.now() + STATUS_EVERY_S
                status_line(self)
        self.stats.loop_s = self.clock.now() - self._t0

    def finish(self) -> None:
        """Leave the actuators safe and tell the DSP the run is over (state idle)."""
        self.cmd = None
        self._status_due = False  # the IDLE status below replaces it
        # measurements sent (all but the last, which nobody had to answer) never answered
        self.stats.commands_missing += sum(
            1 for tick in self._sent_s if tick < self.k and tick not in self._answered
        )
        self._sent_s.clear()
        self.send_status(protocol.State.IDLE)


def wait_for_dsp(side: PlantSide, timeout_s: float) -> bool:
    """Before tick 0: send idle heartbeats until the DSP is heard (status or command)."""
    end = side.clock.now() + timeout_s
    next_hb = side.clock.now()
    while not side.dsp_seen:
        now = side.clock.now()
        if now >= end:
            return False
        if now >= next_hb:
            side.send_status(protocol.State.IDLE)
            next_hb = now + side.bridge.status_period_s
        side.poll(min(0.01, max(0.0, end - now)))
    # frames heard while waiting (the DSP's heartbeats) must not count as rejections
    side.supervisor.bad_in_row = 0
    return True
