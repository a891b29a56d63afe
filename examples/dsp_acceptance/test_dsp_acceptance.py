"""Acceptance tests of a DSP against the plant: run them unchanged against the software DSP
(``--hil-dsp python``), the DSP kit's C (``--hil-dsp c``), stabilizer-dsp on vcan0
(``--hil-bus vcan0 --hil-dsp c``) or the bench DSP (``--hil-bus can0 --hil-dsp external``).
docs/testing-a-dsp.md says how.

Every run is in real time (what the bench runs); the run directories are attached to each
test's report (``--junitxml`` names them).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bounds import BOUNDS

from hil.api.asserts import (
    assert_commands_on_time,
    assert_mu_theta_below,
    assert_no_rejected_frames,
    assert_no_safe_state,
    assert_settles_within,
)
from hil.config.preset import load_preset

# faults only a software DSP can be told to do (the bench DSP stalls when it stalls)
SOFTWARE_DSP = pytest.mark.hil_needs(dsp=("python", "c"))


@pytest.fixture
def bridge(hil_bench):
    """The preset's rate and watchdog (the timing bounds are in its ticks)."""
    preset = load_preset(hil_bench.preset)
    return {"tick_s": 1.0 / preset.rate_hz, "watchdog_s": preset.bridge.watchdog_ms / 1e3}


@pytest.fixture
def bounds(hil_bench):
    """``bounds(key)``: bounds.py's bound for this preset, or the test skipped saying so."""
    name = Path(hil_bench.preset).stem

    def bound(key):
        if key not in BOUNDS.get(name, {}):
            pytest.skip(f"no {key} bound for preset {name!r} in bounds.py")
        return BOUNDS[name][key]

    return bound


def test_one_answer_per_measurement_pair_within_the_tick(hil_bench, bounds):
    run = hil_bench.run(duration_s=1.0)
    loop = run.loop
    assert loop["commands_missing"] == 0, f"{loop['commands_missing']} ticks unanswered; {run}"
    assert loop["commands_ahead"] == 0, f"{loop['commands_ahead']} answers ahead; {run}"
    assert_commands_on_time(run, bounds("on_time_min"))


def test_no_rejected_frame_on_a_clean_bus(hil_bench):
    run = hil_bench.run(duration_s=1.0)
    assert_no_rejected_frames(run)
    assert_no_safe_state(run)


def test_the_step_settles_within_the_bounds(hil_bench, bounds):
    settling_s = bounds("settling_s")
    run = hil_bench.run(scenario="step", duration_s=bounds("step_duration_s"))
    assert_no_safe_state(run)
    for axis, max_s in settling_s.items():
        assert_settles_within(run, max_s, axes=(axis,))


def test_a_road_run_within_the_mu_theta_bound(hil_bench, bounds):
    mu_theta_rad = bounds("road_mu_theta_rad")
    run = hil_bench.run(scenario="road", duration_s=bounds("road_duration_s"))
    assert_no_safe_state(run)
    for axis, bound_rad in mu_theta_rad.items():
        assert_mu_theta_below(run, bound_rad, axes=(axis,))


def _safe_rows(run):
    signals = run.signals
    safe = signals["safe_state"].to_numpy() > 0.5
    assert safe.any(), f"the plant never went safe; {run}"
    return signals, safe


@SOFTWARE_DSP
def test_a_stalled_dsp_trips_the_watchdog_and_the_torque_is_zero_after(hil_bench, bridge):
    stall_s = 0.3
    run = hil_bench.run(duration_s=stall_s + 3 * bridge["watchdog_s"] + 0.4,
                        faults=f"dsp_stall_at_s={stall_s},dsp_stall_for_s=5")
    assert run.ended == "fault" and run.exit_code == 1, run
    assert run.loop["first_fault"] == "watchdog", f"first fault {run.loop['first_fault']}; {run}"
    t_trip = run.loop["safe_states"][0]["t_s"]
    latest_s = stall_s + bridge["watchdog_s"] + 2 * bridge["tick_s"]
    assert stall_s < t_trip <= latest_s, f"tripped at {t_trip} s, bound {latest_s:g} s; {run}"
    signals, safe = _safe_rows(run)
    first = int(np.argmax(safe))
    assert safe[first:].all(), f"the plant left its safe state by itself; {run}"
    for axis in ("az", "el"):
        tau = signals[f"tau_cmd_{axis}_nm"].to_numpy()[first:]
        assert np.all(tau == 0.0), f"{axis} torque {np.abs(tau).max():g} N*m in safe state; {run}"


@SOFTWARE_DSP
def test_the_reenable_handshake_brings_the_plant_back(hil_bench, bridge):
    stall_for_s = 2 * bridge["watchdog_s"] + 0.1  # long enough to trip the watchdog
    run = hil_bench.run(duration_s=0.3 + stall_for_s + 1.0, reenable_after_ms=100,
                        faults=f"dsp_stall_at_s=0.3,dsp_stall_for_s={stall_for_s:g}")
    assert run.loop["reenables"] == 1, f"{run.loop['reenables']} re-enables; {run}"
    kinds = [e["kind"] for e in run.events]
    assert kinds.index("safe_state") < kinds.index("reenable"), f"events {kinds}; {run}"
    signals, safe = _safe_rows(run)
    back = int(np.argmax(safe)) + int(np.argmin(safe[np.argmax(safe):]))
    assert not safe[back:].any(), f"safe again after the re-enable; {run}"
    assert np.abs(signals["tau_cmd_el_nm"].to_numpy()[back:]).max() > 0, run


def test_a_crc_corrupted_command_burst_goes_safe_and_is_counted(hil_bench, bridge):
    # 80 % of the frames the plant receives get one bit flipped (their CRC fails): ten
    # rejected in a row (bridge.max_bad_frames_in_row) come within a few ticks. The
    # watchdog is given 50 ticks (at least 50 ms): the preset's 5 ms would trip first, on
    # the missing valid commands
    watchdog_ms = max(50.0, 50e3 * bridge["tick_s"])
    run = hil_bench.run(duration_s=1.0 + 2 * watchdog_ms / 1e3, watchdog_ms=watchdog_ms,
                        faults="corrupt=0.8,direction=rx,seed=3")
    assert run.ended == "fault", run
    assert run.loop["first_fault"] == "bad_frames", f"first fault {run.loop['first_fault']}; {run}"
    crc = run.loop["rejected"].get("bad_crc", 0)
    assert crc >= 10, f"{crc} CRC rejections counted (bound >= 10); {run}"
    assert crc <= run.loop["injected"]["corrupted"], run
    signals, safe = _safe_rows(run)
    assert np.all(signals["tau_cmd_az_nm"].to_numpy()[safe] == 0.0), run


def test_the_reenable_handshake_between_runs(hil_bench, bridge):
    """A run that ended in a safe state hands the next a plant in it: zero torque until the
    DSP sends REENABLE_REQUEST, then ENABLE (docs/dsp-kit.md), then torque again.

    The first run ends safe by a CRC burst injected on the plant's receive side (nothing
    asked of the DSP). Against the bench DSP (``--hil-dsp external``) the Bench carries that
    safe state into the second run, and the DSP must re-enable on its own. A software DSP
    starts afresh with each run, so its second run is asked to start safe
    (``start_safe=True``) and told to re-enable after 100 ms.
    """
    watchdog_ms = max(50.0, 50e3 * bridge["tick_s"])  # as in the CRC burst test above
    first = hil_bench.run(duration_s=1.0 + 2 * watchdog_ms / 1e3, watchdog_ms=watchdog_ms,
                          faults="corrupt=0.8,direction=rx,seed=3")
    assert first.loop["safe_at_end"], f"the first run ended running, not safe; {first}"
    software = hil_bench.dsp != "external"
    second = hil_bench.run(duration_s=1.0, **({"start_safe": True, "reenable_after_ms": 100}
                                              if software else {}))
    start = second.loop["start_safe"]
    assert start is not None, f"the second run did not start safe; {second}"
    assert start["reason"] == ("asked" if software else "carried"), start
    held = start["ticks_held_safe"]
    assert start["reenabled_at_s"] is not None, (
        f"the DSP never re-enabled: {held} ticks at zero torque; {second}")
    signals = second.signals
    safe = signals["safe_state"].to_numpy() > 0.5
    tau = np.abs(signals[["tau_cmd_az_nm", "tau_cmd_el_nm"]].to_numpy())
    assert held > 0 and safe[:held].all(), f"not safe from tick 0 to {held}; {second}"
    assert np.all(tau[:held] == 0.0), f"{tau[:held].max():g} N*m before the re-enable; {second}"
    assert not safe[held:].any(), f"safe again after the re-enable; {second}"
    assert tau[held:].max() > 0.0, f"no torque after the re-enable; {second}"
