"""hil doctor inside the throwaway VM, against the kernel's own vcan0 (issue 15).

One boot runs ``hil doctor --bus vcan0`` twice (``--json`` with a short floor, then the
screen without one) and writes both into a shared tmp dir. vcan has no bitrate, sample
point or error counters: the bitrate check must say so and pass, not fail. The guest's
kernel checks (a Debian kernel under TCG, one vCPU) are whatever they are: each must be a
verdict, none a traceback. The floor's figures are printed and attached to the report, never
judged (TCG runs Python ~10x slower).
"""

from __future__ import annotations

import json
import shlex
import sys

import pytest

pytestmark = pytest.mark.vm

VERDICTS = {"ok", "warn", "fail"}


@pytest.fixture(scope="module")
def doctor(vm_run, tmp_path_factory):
    share = tmp_path_factory.mktemp("vm-doctor")
    hil = f"{shlex.quote(sys.executable)} -m hil doctor --bus vcan0"
    script = (f"{hil} --json --floor-s 1 > {share}/doctor.json 2> {share}/json.err; "
              f"echo $? > {share}/json.rc; "
              f"{hil} --floor-s 0 > {share}/doctor.txt 2> {share}/txt.err; "
              f"echo $? > {share}/txt.rc")
    run = vm_run(["sh", "-c", script], timeout_s=600, shares=[share])
    assert run.returncode == 0, f"stdout:\n{run.stdout}\nstderr:\n{run.stderr}"

    def text(name: str) -> str:
        path = share / name
        assert path.is_file(), f"the guest wrote no {name}\nconsole:\n{run.console[-2000:]}"
        return path.read_text()

    return text


def test_doctor_in_the_vm_exits_with_a_verdict_not_a_traceback(doctor):
    for mode in ("json", "txt"):
        assert doctor(f"{mode}.rc").strip() in ("0", "1"), doctor(f"{mode}.err")
        assert "Traceback" not in doctor(f"{mode}.err")


def test_doctor_in_the_vm_reports_vcan0_up_and_no_bitrate(doctor, record_property):
    doc = json.loads(doctor("doctor.json"))
    by = {c["name"]: c for c in doc["checks"]}
    assert doc["bus"] == "vcan0 (socketcan:vcan0)"
    assert by["can_interface"]["verdict"] == "ok", by["can_interface"]
    assert by["can_interface"]["found"].startswith("vcan0 up (vcan"), by["can_interface"]
    assert by["can_bitrate"]["verdict"] == "ok", by["can_bitrate"]
    assert "no bitrate" in by["can_bitrate"]["found"]
    assert not any(c["verdict"] == "fail" and c["name"].startswith("can_")
                   for c in doc["checks"])
    assert {c["verdict"] for c in doc["checks"]} <= VERDICTS
    assert doc["exit_code"] == int(doctor("json.rc"))
    floor = by["floor"]
    assert floor["data"]["ticks"] == 1000  # measured: 1 s at 1 kHz, the figure not judged
    record_property("vm_doctor_floor", floor["found"])
    print(f"\nVM doctor: {doc['counts']}; floor: {floor['found']}")


def test_doctor_screen_in_the_vm(doctor):
    text = doctor("doctor.txt")
    assert text.startswith("hil doctor: this machine and bus vcan0 (socketcan:vcan0)")
    assert "  ok    can_interface   vcan0 up (vcan" in text
    assert "  ok    floor           not measured (--floor-s 0)" in text
