"""The kit as files and programs: generated from the DBC and protocol/ (no hand-copied
wire constants), built with -std=c99 -Wall -Wextra -Werror -pedantic -O2 (the fixture),
its C unit tests passing plain and under -fsanitize=address,undefined, `hil dsp-kit`
writing exactly the generated files, one line without a compiler, the C DSP in the loop."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import protocol
from hil.dspkit import build, kit, proto_c
from hil.run.factory import nominal_model
from protocol import e2e

REPO = Path(__file__).resolve().parents[2]


def hil(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True,
                          text=True, cwd=REPO, timeout=300, **kw)


@pytest.mark.parametrize("which", ["test", "test_sanitized", "test_double"])
def test_c_unit_tests_pass(built: build.Built, which: str) -> None:
    p = subprocess.run([str(getattr(built, which))], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert re.search(r"\d+ checks, 0 failed", p.stdout), p.stdout


def test_generated_from_the_dbc_and_protocol(built: build.Built) -> None:
    gen = (built.kit_dir / "generated" / "dspkit_proto.c").read_text()
    for layout in protocol.layouts().values():
        ids = ", ".join(f"0x{v:02X}" for v in layout.data_ids)
        assert ids in gen, layout.name  # E2E_DataIDList of the DBC
    assert ", ".join(f"0x{v:02X}" for v in e2e.TABLE[:12]) in gen
    bits = {s.layout.name: s.tick_bits for s in proto_c.message_specs()}
    assert bits == {"DSP_TorqueCmd": 16, "PLANT_Angles": 8, "PLANT_Rates": 12,
                    "PLANT_Status": 16, "DSP_Status": 16}
    rules = {s.layout.name: s.counter_rule for s in proto_c.message_specs()}
    assert rules["PLANT_Angles"] == rules["PLANT_Rates"] == proto_c.COUNTER_TICK
    assert rules["DSP_TorqueCmd"] == rules["DSP_Status"] == proto_c.COUNTER_SEQUENCE


def test_hand_written_c_has_no_wire_constants_and_no_float_in_the_wire_code(
        built: build.Built) -> None:
    for path in sorted((built.kit_dir / "src").glob("*.[ch]")):
        text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
        for layout in protocol.layouts().values():
            assert f"0x{layout.frame_id:X}" not in text.upper(), (path.name, layout.name)
            assert f"0x{layout.data_ids[0]:02X}" not in text.upper(), (path.name, layout.name)
    wire = [built.kit_dir / "src" / "dspkit_node.c",
            built.kit_dir / "generated" / "dspkit_proto.c"]
    for path in wire:
        text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
        assert not re.search(r"\b(float|double)\b", text), path.name


def test_kit_is_deterministic_and_hil_dsp_kit_writes_it(tmp_path: Path) -> None:
    files = kit.kit_files(kit.builtin_presets(), nominal_model)
    assert files == kit.kit_files(kit.builtin_presets(), nominal_model)
    p = hil("dsp-kit", str(tmp_path / "kit"))
    assert p.returncode == 0, p.stderr
    written = {str(f.relative_to(tmp_path / "kit")): f.read_text()
               for f in (tmp_path / "kit").rglob("*") if f.is_file()}
    assert written == files
    assert "bench" in files["generated/dspkit_presets.c"]
    assert "paper-literal" in files["generated/dspkit_presets.c"]


def test_no_compiler_is_one_line(tmp_path: Path) -> None:
    p = hil("dsp-kit", "--build", env={"PATH": str(tmp_path), "CC": "no-such-cc",
                                       "STABILIZER_DSPKIT_BUILD": str(tmp_path / "b"),
                                       "HOME": str(tmp_path)})
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "no C compiler" in lines[0], p.stderr


def test_c_dsp_refuses_udp_in_one_line() -> None:
    p = hil("loop", "--bus", "udp", "--dsp-impl", "c", "--duration-s", "0.1")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "SocketCAN" in p.stderr


def test_hil_loop_dsp_impl_c_realtime_and_killed(built: build.Built, tmp_path: Path) -> None:
    p = hil("loop", "--dsp-impl", "c", "--controller", "pid", "--duration-s", "1", "--quiet",
            "--out",
            str(tmp_path / "rt"))
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "rt" / "summary.json").read_text())
    assert s["dsp"]["answered"] >= 990 and s["loop"]["safe_state_entries"] == 0
    p = hil("loop", "--dsp-impl", "c", "--controller", "pid", "--duration-s", "1", "--quiet",
            "--faults",
            "dsp_kill_at_s=0.5", "--out", str(tmp_path / "kill"))
    s = json.loads((tmp_path / "kill" / "summary.json").read_text())
    assert p.returncode == 1 and s["loop"]["first_fault"] == "watchdog", s["loop"]
    assert s["dsp"]["killed"] and s["dsp"]["answered"] == 500
