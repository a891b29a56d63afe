"""The plant side's safety supervisor: watchdog, bad-frame trip, safe state, re-enable.

States follow the status frame: RUNNING (commands applied) and SAFE_STOP (zero torque).
- No valid command for ``watchdog_s`` -> SAFE_STOP, fault ``watchdog``.
- ``max_bad_in_row`` rejected frames in a row -> SAFE_STOP, fault ``bad_frames``.
- The DSP reports a fault in its status -> SAFE_STOP, fault ``dsp_fault``.
- A bus error, a lock-step timeout, a signal: the loop calls :meth:`trip` itself.
Leaving SAFE_STOP needs an explicit re-enable from the DSP (protocol.Mode): a valid command
with mode REENABLE_REQUEST, then the first valid ENABLE after it. It never resumes by
itself; ENABLE commands alone while safe keep it safe (and at zero torque).

A run may also *start* in SAFE_STOP (:meth:`Supervisor.start_safe`: the safe state a
previous run ended in, carried into this one, or asked for): the same state, left the same
way, but not a fault of this run (``first_fault`` and ``safe_entries`` stay untouched; the
fault set holds ``start_safe`` until the re-enable clears it).
"""

from __future__ import annotations

from collections.abc import Callable

RUNNING = "running"
SAFE_STOP = "safe_stop"
START_SAFE = "start_safe"  # the fault a run that starts in SAFE_STOP holds until re-enabled


class Supervisor:
    """Decides, per tick, whether the commanded torque may reach the actuators."""

    def __init__(
        self,
        watchdog_s: float,
        max_bad_in_row: int,
        on_event: Callable[[str, str], None],
        start_s: float,
        reenable_mode: int,
        enable_mode: int,
    ) -> None:
        self.watchdog_s = watchdog_s
        self.max_bad_in_row = max_bad_in_row
        self._on_event = on_event
        self._reenable_mode = reenable_mode
        self._enable_mode = enable_mode
        self.state = RUNNING
        self.faults: set[str] = set()
        self.last_valid_s = start_s
        self.bad_in_row = 0
        self.safe_entries = 0
        self.reenables = 0
        self.first_fault: str | None = None
        self.safe_since_s: float | None = None  # when the current safe state began
        self._reenable_seen = False
        self.started_safe = False
        self.start_left_s: float | None = None  # when the starting safe state was left

    def start_safe(self, now_s: float, detail: str) -> None:
        """Begin the run in SAFE_STOP (zero torque), left only by the DSP's re-enable
        (REENABLE_REQUEST, then ENABLE); an event ``start_safe`` says why (``detail``)."""
        self.state = SAFE_STOP
        self.safe_since_s = now_s
        self.faults.add(START_SAFE)
        self.started_safe = True
        self._reenable_seen = False
        self._on_event(START_SAFE, detail)

    @property
    def safe(self) -> bool:
        return self.state == SAFE_STOP

    def on_valid_command(self, now_s: float, mode: int) -> None:
        self.last_valid_s = now_s
        self.bad_in_row = 0
        if not self.safe:
            return
        if mode == self._reenable_mode:
            self._reenable_seen = True
        elif mode == self._enable_mode and self._reenable_seen:
            self._reenable_seen = False
            self.state = RUNNING
            self.reenables += 1
            self.safe_since_s = None
            if self.started_safe and self.start_left_s is None:
                self.start_left_s = now_s
            self._on_event("reenable", f"re-enabled by the DSP; faults cleared: "
                                       f"{','.join(sorted(self.faults)) or 'none'}")
            self.faults.clear()

    def on_bad_frame(self, now_s: float, reason: str) -> None:
        self.bad_in_row += 1
        if self.bad_in_row >= self.max_bad_in_row:
            self.trip(now_s, "bad_frames", f"{self.bad_in_row} rejected frames in a row "
                                           f"(last: {reason})")

    def check(self, now_s: float) -> None:
        """Call once per tick: trips the watchdog when commands stopped coming."""
        if not self.safe and now_s - self.last_valid_s > self.watchdog_s:
            self.trip(now_s, "watchdog",
                      f"no valid command for {1e3 * (now_s - self.last_valid_s):.1f} ms, "
                      f"over the watchdog's {1e3 * self.watchdog_s:g} ms")

    def trip(self, now_s: float, fault: str, detail: str) -> None:
        """Enter SAFE_STOP (zero torque) with ``fault``; repeated trips only add the fault."""
        if self.first_fault is None:
            self.first_fault = fault
        new = fault not in self.faults
        self.faults.add(fault)
        self._reenable_seen = False
        if not self.safe:
            self.state = SAFE_STOP
            self.safe_since_s = now_s
            self.safe_entries += 1
            self._on_event("safe_state", f"{fault}: {detail}")
        elif new:
            self._on_event("fault", f"{fault}: {detail}")

    def torque(self, tau: tuple[float, float], mode: int) -> tuple[float, float]:
        """The torque allowed to the actuators this tick."""
        if self.safe or mode != self._enable_mode:
            return (0.0, 0.0)
        return tau
