"""hil.bench.floor: the empty realtime loop, on a fake clock (no wall-clock timing)."""

from __future__ import annotations

from hil.bench.floor import spin_floor


class SteppingClock:
    """Advances 1 µs per reading; once past ``stall_at_s`` it jumps ``stall_s`` (a stall)."""

    def __init__(self, stall_at_s: float | None = None, stall_s: float = 0.0) -> None:
        self.t = 0.0
        self.stall_at_s = stall_at_s
        self.stall_s = stall_s

    def __call__(self) -> float:
        self.t += 1e-6
        if self.stall_at_s is not None and self.t > self.stall_at_s:
            self.t += self.stall_s
            self.stall_at_s = None
        return self.t


def test_a_quiet_machine_gives_no_overrun():
    r = spin_floor(1.0, 1000.0, work_us=100.0, now=SteppingClock())
    assert r["ticks"] == 1000 and r["overruns"] == 0
    assert r["tick_late_us"]["max"] < 5.0


def test_a_stall_makes_the_ticks_after_it_overrun_until_caught_up():
    # 5 ms stall inside the work of the tick due at 0.500 s: that tick ends at ~0.5051 s;
    # the ticks due at 0.501..0.504 start at once and end after their next deadline
    # (0.502..0.505), the one due at 0.505 ends at ~0.5056 < 0.506: 5 overruns by hand.
    r = spin_floor(1.0, 1000.0, work_us=100.0, now=SteppingClock(stall_at_s=0.50005,
                                                                   stall_s=5e-3))
    assert r["overruns"] == 5
    # the tick due at 0.501 s starts at ~0.5051 s: 4.1 ms late
    assert 4000.0 < r["tick_late_us"]["max"] < 4200.0
