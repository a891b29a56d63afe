"""A supervisor that starts in the safe state (hil.loop.safety.Supervisor.start_safe) and what
a run hands the next (hil.run.start_safe): the handshake of docs/dsp-kit.md, REENABLE_REQUEST
then ENABLE, is the only way out; the carried state is not a fault of the new run."""

from __future__ import annotations

from pathlib import Path

import pytest

import protocol
from hil.loop.safety import START_SAFE, Supervisor
from hil.run.outcome import CAUSE_KINDS
from hil.run.start_safe import StartSafe, carried_from, not_reenabled, section

ENABLE, REQUEST = int(protocol.Mode.ENABLE), int(protocol.Mode.REENABLE_REQUEST)
TAU = (100.0, -50.0)


def supervisor(events: list[tuple[str, str]]) -> Supervisor:
    return Supervisor(watchdog_s=0.005, max_bad_in_row=10, on_event=lambda k, d:
                      events.append((k, d)), start_s=0.0, reenable_mode=REQUEST,
                      enable_mode=ENABLE)


def test_a_run_started_safe_holds_zero_torque_until_request_then_enable() -> None:
    events: list[tuple[str, str]] = []
    sup = supervisor(events)
    sup.start_safe(0.0, "why")
    assert events == [(START_SAFE, "why")] and sup.safe
    for k in range(1, 20):  # ENABLE alone, for as long as it comes, keeps it safe
        sup.on_valid_command(k * 1e-3, ENABLE)
        sup.check(k * 1e-3)
        assert sup.safe and sup.torque(TAU, ENABLE) == (0.0, 0.0)
    sup.on_valid_command(0.020, REQUEST)
    assert sup.safe and sup.torque(TAU, REQUEST) == (0.0, 0.0)
    sup.on_valid_command(0.021, ENABLE)
    assert not sup.safe and sup.torque(TAU, ENABLE) == TAU
    assert sup.start_left_s == 0.021 and sup.reenables == 1
    # the carried state was no fault of this run
    assert sup.first_fault is None and sup.safe_entries == 0 and not sup.faults
    assert [k for k, _ in events] == [START_SAFE, "reenable"]


def test_a_trip_while_held_is_said_and_needs_the_same_handshake() -> None:
    events: list[tuple[str, str]] = []
    sup = supervisor(events)
    sup.start_safe(0.0, "why")
    sup.on_valid_command(0.001, REQUEST)
    sup.check(0.010)  # safe already: the watchdog does not trip it again
    sup.trip(0.010, "bad_frames", "ten in a row")  # a trip forgets the request seen
    sup.on_valid_command(0.011, ENABLE)
    assert sup.safe and sup.safe_entries == 0 and sup.faults == {START_SAFE, "bad_frames"}
    assert events[-1][0] == "fault"
    sup.on_valid_command(0.012, REQUEST)
    sup.on_valid_command(0.013, ENABLE)
    assert not sup.safe and sup.start_left_s == 0.013
    # a later trip and re-enable are this run's own: start_left_s stays the first
    sup.trip(0.1, "watchdog", "silent")
    sup.on_valid_command(0.2, REQUEST)
    sup.on_valid_command(0.201, ENABLE)
    assert sup.start_left_s == 0.013 and sup.reenables == 2 and sup.safe_entries == 1


def test_the_summary_section_counts_the_ticks_held() -> None:
    sup = supervisor([])
    assert section(None, sup, 1e-3, 100) is None
    start = StartSafe("carried", Path("/runs/001-step"), ("watchdog",))
    sup.start_safe(0.0, start.detail())
    held = section(start, sup, 1e-3, 100)
    assert held == {"reason": "carried", "from_run": "001-step", "faults": ["watchdog"],
                    "reenabled_at_s": None, "ticks_held_safe": 100}
    found = not_reenabled({"start_safe": held, "faults_active_at_end": [START_SAFE]})
    assert found is not None and found["kind"] == "not_reenabled" in CAUSE_KINDS
    assert "100 ticks at zero torque" in found["detail"]
    sup.on_valid_command(0.037, REQUEST)
    sup.on_valid_command(0.038, ENABLE)
    left = section(start, sup, 1e-3, 100)
    assert left is not None and left["ticks_held_safe"] == 38
    assert not_reenabled({"start_safe": left}) is None
    assert not_reenabled({"start_safe": None}) is None


@pytest.mark.parametrize("loop, faults", [
    ({"safe_at_end": False, "faults_active_at_end": []}, None),
    ({"safe_at_end": True, "faults_active_at_end": ["watchdog"]}, ("watchdog",)),
    # never re-enabled: the faults it was carried with go on, with any of its own
    ({"safe_at_end": True, "faults_active_at_end": ["lockstep_timeout", START_SAFE],
      "start_safe": {"faults": ["bad_frames"]}}, ("bad_frames", "lockstep_timeout")),
])
def test_what_a_run_hands_the_next(loop, faults) -> None:
    got = carried_from({"loop": loop}, Path("/runs/007-road"))
    if faults is None:
        assert got is None
    else:
        assert got == StartSafe("carried", Path("/runs/007-road"), faults)
        assert "carried from run /runs/007-road" in got.detail()
    assert carried_from({}, Path("x")) is None  # no loop section: no supervisor ran


def test_the_live_status_names_a_starting_safe_state() -> None:
    from types import SimpleNamespace

    from hil.live import snapshot
    from hil.live.text import safe_text
    from hil.loop.plant_side import LoopStats

    sup = supervisor([])
    sup.start_safe(0.0, "why")
    side = SimpleNamespace(stats=LoopStats(), supervisor=sup, k=0, dt_s=1e-3)
    said = safe_text(snapshot.plant(side, None, 1.0))  # type: ignore[arg-type]
    assert said.startswith("SAFE STATE: started safe, waiting for the DSP's re-enable"), said
    assert "?" not in said and said.endswith("zero torque")
