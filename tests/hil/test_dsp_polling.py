"""hil dsp's receive: blocking by default, polling while measurements flow with busy_poll."""

from __future__ import annotations

import can
import pytest

import protocol
from hil.loop import wire
from hil.loop.clock import FakeClock
from hil.loop.dsp_side import BUSY_POLL_HOLD_S, DspSide


class ScriptedBus(can.BusABC):
    """Hands out the frames of one measurement pair at the 3rd receive; logs each timeout."""

    def __init__(self, clock: FakeClock, frames: list[can.Message]) -> None:
        super().__init__(channel="scripted")
        self.clock = clock
        self.frames = frames
        self.timeouts: list[float | None] = []
        self.sent: list[can.Message] = []

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append(msg)

    def _recv_internal(self, timeout):
        return None, False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if timeout:  # a non-zero timeout is "blocked until it ran out" in fake time
            self.timeouts.append(timeout)
            self.clock.advance(timeout)
        else:
            self.timeouts.append(0.0)
            self.clock.advance(1e-4)
        if len(self.timeouts) == 3 and self.frames:
            out, self.frames = self.frames, []
            self._queued = out[1:]
            return out[0]
        queued = getattr(self, "_queued", [])
        if queued:
            return queued.pop(0)
        return None


def _measurement_pair() -> list[can.Message]:
    meas = wire.WireMeasurement(tick=0, q_az_rad=0.0, q_el_rad=0.0, omega_az_rad_s=0.0,
                                omega_el_rad_s=0.0)
    angles, rates = wire.measurement_frames(meas)
    return [protocol.encode(angles), protocol.encode(rates)]


@pytest.mark.parametrize("busy_poll", [False, True])
def test_receive_blocks_unless_busy_polling_while_measurements_flow(busy_poll):
    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.run import factory

    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=1.0), preset.dt_s)
    controller = factory.make_controller(preset, scenario, "pid")
    clock = FakeClock()
    bus = ScriptedBus(clock, _measurement_pair())
    dsp = DspSide(bus, controller, preset.dt_s, clock)
    service_timeouts: list[float] = []
    service = dsp.service

    def logged_service(timeout_s: float = 0.0) -> None:
        service_timeouts.append(timeout_s)
        service(timeout_s)

    dsp.service = logged_service  # type: ignore[method-assign]
    calls = 0

    def stop() -> bool:
        nonlocal calls
        calls += 1
        return calls > 2000

    dsp.serve(stop, idle_timeout_s=None, busy_poll=busy_poll)
    bus.shutdown()
    assert dsp.answered == 1
    # the pair arrives during the 3rd service pass; before it: blocking receives
    assert service_timeouts[:3] == [0.01, 0.01, 0.01]
    after = service_timeouts[3:]
    if busy_poll:
        # polling (timeout 0, 0.1 ms per pass in fake time) for BUSY_POLL_HOLD_S after the
        # answer, then blocking again
        n_poll = sum(1 for t in after if t == 0.0)
        assert abs(n_poll - BUSY_POLL_HOLD_S / 1e-4) <= 2
        assert after[n_poll:] and set(after[n_poll:]) == {0.01}
    else:
        assert set(after) == {0.01}
