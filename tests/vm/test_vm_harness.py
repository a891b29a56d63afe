"""The VM harness itself (tools/vm): real kernel SocketCAN inside a QEMU guest.

One boot runs tests/vm/guest_checks.py, which does every in-guest check and
writes the results as JSON into a shared tmp dir; the tests below read them.
A second boot checks that a timeout kills QEMU.  The bridge tests of issue 5
build on the same fixtures (conftest.py).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))
import guest_checks  # noqa: E402

pytestmark = pytest.mark.vm

TOKEN = "spaces 'quotes' \"double\" $dollar `tick` \\ ;end"


@pytest.fixture(scope="module")
def guest(vm_run, tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("vm-guest")
    out = out_dir / "results.json"
    run = vm_run(
        [sys.executable, str(HERE / "guest_checks.py"), str(out)],
        cwd=REPO,
        timeout_s=300,
        env={"STABILIZER_TEST_TOKEN": TOKEN},
        shares=[out_dir],
    )
    results = json.loads(out.read_text()) if out.is_file() else None
    return run, results


def _check(guest, name):
    run, results = guest
    assert results is not None, (
        f"guest wrote no results (exit {run.returncode})\nstdout:\n{run.stdout}\n"
        f"stderr:\n{run.stderr}\nconsole:\n{run.console[-3000:]}"
    )
    r = results[name]
    assert r["ok"], f"{name} failed in the guest:\n{r['detail']}"
    return r["detail"]


def test_exit_code_and_streams_come_back(guest):
    run, _ = guest
    assert run.returncode == guest_checks.EXIT_CODE, (run.returncode, run.stderr, run.console)
    assert guest_checks.STDOUT_MARK in run.stdout
    assert guest_checks.STDERR_MARK in run.stderr
    assert guest_checks.STDERR_MARK not in run.stdout
    assert run.boot_s is not None and run.boot_s <= run.total_s


def test_guest_sees_host_view_env_and_cwd(guest, vm_mode):
    env = _check(guest, "environment")
    assert env["cwd"] == str(REPO)
    assert env["executable"] == sys.executable  # the venv's python, over the 9p root
    assert env["prefix"] == sys.prefix
    assert env["path"].split(":")[0] == str(Path(sys.executable).parent)
    assert env["pythonpath"] == str(REPO)
    assert env["token"] == TOKEN
    # host mode passes the host's own value through (set when run inside the VM)
    assert env["in_vm"] == ("1" if vm_mode == "vm" else os.environ.get("STABILIZER_IN_VM"))


def test_af_can_works_in_guest(guest):
    _check(guest, "af_can")


def test_vcan0_is_up(guest):
    detail = _check(guest, "ip_link")
    assert "vcan0" in detail


def test_python_can_socketcan_two_buses(guest):
    _check(guest, "python_can")


def test_candump_captures_cansend(guest):
    line = _check(guest, "can_utils")
    assert line.endswith("vcan0 1F334455#1122334455667788")


def test_failing_command_exit_code(vm_run):
    run = vm_run(["sh", "-c", "echo to-stderr >&2; exit 3"], timeout_s=120)
    assert run.returncode == 3
    assert "to-stderr" in run.stderr


@pytest.mark.slow
def test_timeout_kills_qemu(vm_run, vm_tool):
    t0 = time.monotonic()
    with pytest.raises(vm_tool.VMTimeout) as exc:
        vm_run(["sh", "-c", "echo started; sleep 600"], timeout_s=20)
    assert time.monotonic() - t0 < 45
    assert "timeout" in str(exc.value)
