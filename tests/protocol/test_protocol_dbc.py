"""The DBC itself: loads, dumps, generates C for the DSP, and says what the brief decided."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import cantools
import pytest

import protocol

IDS = {
    "DSP_TorqueCmd": (0x100, "DSP", 1),
    "PLANT_Angles": (0x200, "PLANT", 1),
    "PLANT_Rates": (0x201, "PLANT", 1),
    "PLANT_Status": (0x300, "PLANT", 50),
    "DSP_Status": (0x310, "DSP", 50),
}


def test_catalogue_ids_senders_cycles(db) -> None:
    assert {m.name: (m.frame_id, m.senders[0], m.cycle_time) for m in db.messages} == IDS
    assert set(db.nodes[i].name for i in range(len(db.nodes))) == {"PLANT", "DSP"}


def test_priorities_commands_then_measurements_then_status() -> None:
    ids = {name: v[0] for name, v in IDS.items()}
    assert ids["DSP_TorqueCmd"] < min(ids["PLANT_Angles"], ids["PLANT_Rates"])
    measurements = max(ids["PLANT_Angles"], ids["PLANT_Rates"])
    assert measurements < min(ids["PLANT_Status"], ids["DSP_Status"])


def test_at_most_three_frames_per_tick(db) -> None:
    assert sum(1 for m in db.messages if m.cycle_time == 1) <= 3


def test_every_signal_has_unit_scale_offset_min_max(db) -> None:
    for msg in db.messages:
        assert msg.length == 8 and not msg.is_extended_frame
        for sig in msg.signals:
            assert sig.unit, f"{msg.name}.{sig.name}"
            assert sig.minimum is not None and sig.maximum is not None
            assert sig.scale is not None and sig.offset is not None
            assert sig.receivers, f"{msg.name}.{sig.name}"


def test_resolutions_meet_the_issue() -> None:
    assert protocol.ANGLE_RESOLUTION_RAD <= 1e-6
    assert protocol.ANGLE_RESOLUTION_RAD * 2**24 == pytest.approx(2 * math.pi)
    assert protocol.RATE_RESOLUTION_RAD_S <= 10e-6 and protocol.RATE_RANGE_RAD_S[1] >= 1.0
    assert protocol.TORQUE_RESOLUTION_NM <= 0.001 * 40_000
    assert protocol.TORQUE_RANGE_NM == (-65000.0, 65000.0)


def test_cantools_dump_succeeds() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "cantools", "dump", protocol.dbc_path()],
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    for name in IDS:
        assert name in result.stdout


def test_generate_c_source_for_dsp_compiles(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "cantools", "generate_c_source", "--node", "DSP",
         "--output-directory", str(tmp_path), protocol.dbc_path()],
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    sources = list(tmp_path.glob("*.c"))
    assert sources and list(tmp_path.glob("*.h"))
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not installed: generated C not compiled")
    for source in sources:
        compiled = subprocess.run(
            [gcc, "-std=c99", "-Wall", "-Werror", "-c", str(source), "-o", str(tmp_path / "x.o")],
            capture_output=True, text=True, timeout=60,
        )
        assert compiled.returncode == 0, compiled.stderr


def test_enums_match_value_tables(db) -> None:
    mode = db.get_message_by_name("DSP_TorqueCmd").get_signal_by_name("mode")
    expected = {m.value: m.name for m in protocol.Mode}
    assert {int(k): str(v) for k, v in mode.choices.items()} == expected
    for name in ("PLANT_Status", "DSP_Status"):
        state = db.get_message_by_name(name).get_signal_by_name("state")
        assert {int(k): str(v) for k, v in state.choices.items()} == {
            s.value: s.name for s in protocol.State
        }
        comment = db.get_message_by_name(name).get_signal_by_name("fault_flags").comment
        for flag in protocol.FaultFlags:
            if flag.value:
                bit = flag.value.bit_length() - 1
                assert f"b{bit} {flag.name.lower()}" in comment


def test_dbc_round_trips_through_cantools(tmp_path: Path, db) -> None:
    out = tmp_path / "again.dbc"
    cantools.database.dump_file(db, str(out))
    again = cantools.database.load_file(str(out))
    for msg in db.messages:
        other = again.get_message_by_name(msg.name)
        assert [(s.name, s.start, s.length, s.scale) for s in msg.signals] == [
            (s.name, s.start, s.length, s.scale) for s in other.signals
        ]
