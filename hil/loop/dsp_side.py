"""The software DSP: a controller that speaks exactly the DSP's side of the protocol.

Like canopen's LocalNode standing in for a RemoteNode, it answers on the same kind of bus
through the same codec as the bench DSP is specified to (protocol/README.md):

- for each tick k whose PLANT_Angles and PLANT_Rates both arrived valid, compute the
  controller at t = k*dt_s and send one DSP_TorqueCmd echoing tick k, its alive counter +1
  per command sent;
- a rejected frame is dropped and counted, never answered; a tick with a frame missing is
  not answered (the plant holds the last command and its watchdog watches);
- DSP_Status every ``status_period_s`` (of plant ticks while running, of wall time while
  waiting): IDLE before the first measurement, RUNNING, FAULT once the controller failed;
- when the plant reports SAFE_STOP, it re-enables only if told to (``reenable_after_s``):
  then it resets the controller, sends one REENABLE_REQUEST and ENABLE after it.

Fault injection: ``stall`` (stop answering for a while, at a given plant time) and ``kill``
(stop for good; in its own process the process exits at once, as a crash would).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import Any

import can

import protocol
from hil.config.faults import FaultSpec
from hil.controllers import Controller
from hil.loop import wire
from hil.loop.clock import Clock

BUSY_POLL_HOLD_S = 0.1  # keep polling this long after the last answered measurement
STATUS_EVERY_S = 0.25  # the live status, at most this often (hil.live)


class DspSide:
    """Controller + receiver + sender, one call of :meth:`service` drains the bus."""

    def __init__(
        self,
        bus: can.BusABC,
        controller: Controller,
        dt_s: float,
        clock: Clock,
        *,
        faults: FaultSpec | None = None,
        status_period_s: float = 0.05,
        reenable_after_s: float | None = None,
        max_delta_counter: int = 3,
        on_kill: Callable[[], None] | None = None,
    ) -> None:
        self.bus = bus
        self.controller = controller
        self.dt_s = dt_s
        self.clock = clock
        self.faults = faults or FaultSpec()
        self.reenable_after_s = reenable_after_s
        self.on_kill = on_kill
        self.receiver = protocol.Receiver(max_delta_counter=max_delta_counter)
        self._status_every = max(1, round(status_period_s / dt_s))
        self.status_period_s = status_period_s
        self._angles: dict[int, protocol.MeasurementAngles] = {}
        self._rates: dict[int, protocol.MeasurementRates] = {}
        self.counter = 0
        self._status_counter = 0
        self.state = protocol.State.IDLE
        self.flags = protocol.FaultFlags.NONE
        self.last_tick = -1
        self.answered = 0
        self.clipped = 0
        self.rejected: Counter = Counter()
        self.dead = False
        self.plant_state: protocol.State | None = None
        self.plant_finished = False
        self._safe_since_tick: int | None = None
        self._reenable_step = 0  # 1: send REENABLE_REQUEST next, then ENABLE
        self._next_wall_status = clock.now()
        self.error: str | None = None

    # -- receiving ------------------------------------------------------------------------
    def service(self, timeout_s: float = 0.0) -> None:
        """Handle every frame waiting (blocking up to ``timeout_s`` for the first)."""
        if self.dead:
            return
        msg = self.bus.recv(timeout_s)
        while msg is not None and not self.dead:
            self._on_msg(msg)
            msg = self.bus.recv(0.0)

    def _on_msg(self, msg: can.Message) -> None:
        try:
            frame = self.receiver.accept(msg)
        except protocol.ProtocolError as exc:
            self.rejected[exc.reason] += 1
            return
        if isinstance(frame, protocol.MeasurementAngles):
            self._angles[frame.tick] = frame
            self._pair(frame.tick)
        elif isinstance(frame, protocol.MeasurementRates):
            self._rates[frame.tick] = frame
            self._pair(frame.tick)
        elif isinstance(frame, protocol.Status) and frame.node == protocol.Node.PLANT:
            self._on_plant_status(frame)
        else:
            self.rejected["wrong_sender"] += 1

    def _pair(self, tick: int) -> None:
        angles = self._angles.get(tick)
        rates = self._rates.get(tick)
        if angles is None or rates is None:
            return
        # older unpaired halves will never be completed
        for store in (self._angles, self._rates):
            for old in [t for t in store if t <= tick]:
                del store[old]
        if tick <= self.last_tick:
            return
        self.last_tick = tick
        self._answer(tick, wire.from_frames(angles, rates))

    def _on_plant_status(self, frame: protocol.Status) -> None:
        if (
            self.plant_state not in (None, protocol.State.IDLE)
            and frame.state == protocol.State.IDLE
        ):
            self.plant_finished = True
        self.plant_state = frame.state
        if frame.state != protocol.State.SAFE_STOP:
            self._safe_since_tick = None
            return
        if self._safe_since_tick is None:
            self._safe_since_tick = frame.tick
        if (
            self.reenable_after_s is not None
            and self._reenable_step == 0
            and (frame.tick - self._safe_since_tick) * self.dt_s >= self.reenable_after_s
        ):
            self._reenable_step = 1
            self.controller.reset()

    # -- answering ------------------------------------------------------------------------
    def _answer(self, tick: int, meas: wire.WireMeasurement) -> None:
        t_s = tick * self.dt_s
        f = self.faults
        if f.dsp_kill_at_s is not None and t_s >= f.dsp_kill_at_s:
            self.dead = True
            if self.on_kill is not None:
                self.on_kill()
            return
        if (
            f.dsp_stall_at_s is not None
            and f.dsp_stall_at_s <= t_s < f.dsp_stall_at_s + f.dsp_stall_for_s
        ):
            return
        if self.state == protocol.State.FAULT:
            return
        try:
            tau = self.controller.update(t_s, meas)  # raises on a non-finite torque
        except Exception as exc:  # noqa: BLE001 - a dying controller must not kill the node
            self.error = f"controller failed at tick {tick}: {type(exc).__name__}: {exc}"
            self.state = protocol.State.FAULT
            self.flags |= protocol.FaultFlags.CONTROLLER_DEAD
            self._send_status(tick)
            return
        self.state = protocol.State.RUNNING
        mode = protocol.Mode.ENABLE
        if self._reenable_step == 1:
            mode = protocol.Mode.REENABLE_REQUEST
            self._reenable_step = 2
        elif self._reenable_step == 2:
            self._reenable_step = 0
        frame, clipped = wire.command_frame(tau, tick, int(mode), self.counter)
        self.clipped += clipped
        self._send(frame)
        self.counter = protocol.next_counter(self.counter)
        self.answered += 1
        if tick % self._status_every == 0:
            self._send_status(tick)

    def _send(self, frame: Any) -> None:
        try:
            self.bus.send(protocol.encode(frame))
        except (can.CanError, OSError) as exc:
            self.error = f"send failed: {exc}"

    def _send_status(self, tick: int) -> None:
        self._send(
            protocol.Status(
                node=protocol.Node.DSP,
                state=self.state,
                fault_flags=self.flags,
                tick=max(tick, 0),
                counter=self._status_counter,
            )
        )
        self._status_counter = protocol.next_counter(self._status_counter)

    def heartbeat(self) -> None:
        """Wall-clock heartbeat while no measurements drive the tick-time one."""
        if self.dead:
            return
        now = self.clock.now()
        if now >= self._next_wall_status:
            self._next_wall_status = now + self.status_period_s
            self._send_status(self.last_tick)

    def serve(self, should_stop: Callable[[], bool], idle_timeout_s: float | None,
              busy_poll: bool = False,
              status_line: Callable[[DspSide], None] | None = None) -> str:
        """Run as its own process: answer until the plant finishes, a stop or idleness.

        The bus is read with a 10 ms blocking receive. With ``busy_poll`` it is polled
        without blocking while measurements flow (one came within ``BUSY_POLL_HOLD_S``):
        the usual cure for a process woken late, but it needs a core of its own. Measured
        on this 2-core VM (10 s, udp_multicast, plant spinning on the other core), it made
        things worse: 509 overruns and 570 ms of steal time against 5-11 overruns and
        0-30 ms blocking, so it is off by default.

        ``status_line(self)`` (the live status, hil.live) is called at most every
        ``STATUS_EVERY_S``, right after the bus was drained: a measurement just answered,
        the next not due for most of a tick.
        """
        last_activity = self.clock.now()
        next_status_s = last_activity
        last_answer_s = -math.inf
        answered = self.answered
        while True:
            if should_stop():
                return "interrupted"
            if self.dead:
                return "killed"
            if self.plant_finished:
                return "plant_finished"
            spin = busy_poll and self.clock.now() - last_answer_s < BUSY_POLL_HOLD_S
            self.service(0.0 if spin else 0.01)
            if status_line is not None and self.clock.now() >= next_status_s:
                next_status_s = self.clock.now() + STATUS_EVERY_S
                status_line(self)
            if self.answered == answered:
                self.heartbeat()
                if idle_timeout_s is not None and self.clock.now() - last_activity > idle_timeout_s:
                    return "idle_timeout"
            else:
                answered = self.answered
                last_activity = last_answer_s = self.clock.now()
