"""hil.loop.rt: the real-time knobs, refused with one line where the machine does not allow
them, applied and recorded in summary.json where it does.

The refusals are checked twice: against a fake kernel (every branch, no root needed) and for
real in a child process whose limits are lowered (RLIMIT_RTPRIO and RLIMIT_MEMLOCK to 0, and,
where the tests run as root, every capability dropped from the bounding set so the exec'd
child has none). The knobs themselves run where this test process may use them (root in CI)
and are skipped with the reason elsewhere. Nothing about timing is asserted.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import subprocess
import sys

import pytest

from hil.errors import ConfigError
from hil.loop import rt

HIL = [sys.executable, "-m", "hil"]
NO_CAPS = "CapEff:\t0000000000000000\nVmSize:\t  204800 kB\nVmLck:\t       0 kB\n"
ALL_CAPS = "CapEff:\t000001ffffffffff\nVmSize:\t  204800 kB\nVmLck:\t       0 kB\n"


class FakeKernel(rt.LinuxRt):
    """Limits and capabilities as given; records every change instead of making it."""

    def __init__(self, status: str = NO_CAPS, rtprio: int = 0, memlock: int = 64 * 1024,
                 mlock_errno: int = 0, refuse_fifo: bool = False) -> None:
        self._status, self._mlock_errno, self._refuse = status, mlock_errno, refuse_fifo
        self._limits = {resource.RLIMIT_RTPRIO: rtprio, resource.RLIMIT_MEMLOCK: memlock}
        self.calls: list[tuple] = []

    def fifo_priorities(self) -> tuple[int, int]:
        return 1, 99

    def scheduler(self) -> tuple[int, int]:
        return os.SCHED_OTHER, 0

    def set_scheduler(self, policy: int, priority: int) -> None:
        if self._refuse and policy & os.SCHED_FIFO:
            raise PermissionError(1, "Operation not permitted")
        self.calls.append(("set_scheduler", policy, priority))

    def soft_limit(self, which: int) -> int:
        return self._limits[which]

    def status(self) -> str:
        return self._status

    def mlockall(self, flags: int) -> int:
        self.calls.append(("mlockall", flags))
        return self._mlock_errno

    def munlockall(self) -> None:
        self.calls.append(("munlockall",))


# -- refusals against a fake kernel: one line, nothing changed ------------------------------
def test_priority_beyond_rlimit_rtprio_without_cap_sys_nice_is_refused_before_any_change():
    k = FakeKernel(rtprio=0)
    with pytest.raises(ConfigError) as e:
        rt.apply(priority=50, lock_memory=True, kernel=k)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("--rt-priority 50: this process may not use")
    assert "RLIMIT_RTPRIO is 0, no CAP_SYS_NICE" in msg and "rtprio" in msg
    assert k.calls == []  # checked before the memory was locked
    assert e.value.exit_code == 2


def test_priority_within_rlimit_rtprio_or_with_cap_sys_nice_is_allowed():
    for k in (FakeKernel(rtprio=60), FakeKernel(status=ALL_CAPS, rtprio=0)):
        done = rt.apply(priority=50, kernel=k)
        assert k.calls == [("set_scheduler", os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, 50)]
        done.restore()
        assert k.calls[-1] == ("set_scheduler", os.SCHED_OTHER, 0)


@pytest.mark.parametrize("priority", [0, 100, -3])
def test_priority_outside_the_fifo_range_is_refused(priority):
    with pytest.raises(ConfigError, match=rf"--rt-priority must be a SCHED_FIFO priority "
                                          rf"1-99, got {priority}$"):
        rt.apply(priority=priority, kernel=FakeKernel(status=ALL_CAPS))


def test_lock_memory_below_the_mapped_size_without_cap_ipc_lock_is_refused():
    k = FakeKernel(memlock=8 * 2**20)  # 8 MiB limit, 200 MiB mapped
    with pytest.raises(ConfigError) as e:
        rt.apply(lock_memory=True, kernel=k)
    assert str(e.value) == ("--lock-memory: RLIMIT_MEMLOCK is 8 MiB and this process maps "
                            "200 MiB (no CAP_IPC_LOCK): " + rt.MEMLOCK_HOWTO)
    assert k.calls == []


def test_lock_memory_with_room_unlimited_or_cap_ipc_lock_locks_current_and_future():
    for k in (FakeKernel(memlock=2**30), FakeKernel(memlock=rt.UNLIMITED),
              FakeKernel(status=ALL_CAPS, memlock=0)):
        done = rt.apply(lock_memory=True, kernel=k)
        assert k.calls == [("mlockall", rt.MCL_CURRENT | rt.MCL_FUTURE)]
        done.restore()
        assert k.calls[-1] == ("munlockall",)


def test_a_failing_mlockall_is_one_line():
    k = FakeKernel(status=ALL_CAPS, mlock_errno=12)
    with pytest.raises(ConfigError, match=r"^--lock-memory: mlockall failed \(Cannot allocate "
                                          r"memory\): raise it"):
        rt.apply(lock_memory=True, kernel=k)


def test_a_kernel_refusing_fifo_despite_the_limits_undoes_the_lock_and_says_why():
    k = FakeKernel(status=ALL_CAPS, refuse_fifo=True)
    with pytest.raises(ConfigError) as e:
        rt.apply(priority=50, lock_memory=True, kernel=k)
    assert str(e.value).startswith("--rt-priority 50: the kernel refused SCHED_FIFO (EPERM)")
    assert "\n" not in str(e.value)
    assert k.calls == [("mlockall", 3), ("munlockall",)]  # locked first, then undone


def test_no_knob_changes_nothing():
    k = FakeKernel()
    rt.apply(kernel=k).restore()
    assert k.calls == []


def test_in_force_reads_policy_lock_and_cpus_back():
    k = FakeKernel(status=NO_CAPS.replace("VmLck:\t       0", "VmLck:\t  170612"))
    got = rt.in_force(kernel=k)
    assert got["policy"] == "SCHED_OTHER" and got["priority"] == 0
    assert got["memory_locked"] is True and got["locked_kib"] == 170612
    assert set(got) == {"policy", "priority", "memory_locked", "locked_kib", "cpu",
                        "cpus_allowed"}


def test_hil_loop_passes_the_knobs_to_its_dsp_process(tmp_path):
    # hil loop's DSP child is started from dsp_child.json (hil/run/dsp_child.py)
    from hil.config import scenarios
    from hil.config.bus_profile import load_bus_profile
    from hil.config.faults import FaultSpec
    from hil.config.preset import load_preset
    from hil.run.dsp_child import DspChildConfig

    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec(duration_s=1.0), preset.dt_s)
    profile = load_bus_profile("udp")

    def written(**knobs):
        cfg = DspChildConfig.of(preset, scenario, profile, "smc_rbf", FaultSpec(), None, None,
                                **knobs)
        return DspChildConfig.read(cfg.write(tmp_path / "dsp_child.json"))

    got = written(rt_priority=50, lock_memory=True)
    assert got.rt_priority == 50 and got.lock_memory is True
    got = written()
    assert got.rt_priority is None and got.lock_memory is False


# -- for real: refused in a child without the limits, applied where allowed -----------------
def _without_rt_limits() -> None:
    """preexec_fn: RLIMIT_RTPRIO and RLIMIT_MEMLOCK 0; as root also an empty bounding set,
    so the exec'd child has no capability (CAP_SYS_NICE, CAP_IPC_LOCK) either."""
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (0, 0))
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        for cap in range(64):
            libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP


@pytest.mark.parametrize("command", ["loop", "run", "dsp"])
@pytest.mark.parametrize("knob,start", [
    (["--rt-priority", "50"], "hil: error: --rt-priority 50: this process may not use "
                              "SCHED_FIFO 50 (RLIMIT_RTPRIO is 0, no CAP_SYS_NICE): "),
    (["--lock-memory"], "hil: error: --lock-memory: RLIMIT_MEMLOCK is 0 MiB and this "
                        "process maps "),
])
def test_every_realtime_command_refuses_a_knob_the_limits_forbid_in_one_line(
        tmp_path, command, knob, start):
    out = [] if command == "dsp" else ["--out", str(tmp_path / "run")]  # hil dsp writes none
    proc = subprocess.run([*HIL, command, "--bus", "virtual", "--duration-s", "0.1", *out,
                           *knob],
                          capture_output=True, text=True, timeout=120,
                          preexec_fn=_without_rt_limits)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(start), proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "run").exists()  # refused before the run started


def _may_use_knobs() -> str | None:
    """None where this process may use SCHED_FIFO 50 and mlockall, else why not."""
    try:
        rt.check_priority(50)
        rt.check_lock_memory()
    except ConfigError as exc:
        return str(exc)
    return None


def test_loop_runs_with_fifo_and_locked_memory_and_summary_says_so(tmp_path):
    why = _may_use_knobs()
    if why:
        pytest.skip(f"this test process may not use the knobs: {why}")
    out = tmp_path / "rt"
    proc = subprocess.run([*HIL, "loop", "--duration-s", "0.2", "--rt-priority", "50",
                           "--lock-memory", "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode in (0, 1), proc.stderr  # 1: a fault (timing), not a refusal
    got = json.loads((out / "summary.json").read_text())["loop"]["rt"]
    assert got["policy"] == "SCHED_FIFO" and got["priority"] == 50
    assert got["memory_locked"] is True and got["locked_kib"] > 0
    plain = tmp_path / "plain"
    subprocess.run([*HIL, "loop", "--duration-s", "0.2", "--out", str(plain), "--quiet"],
                   capture_output=True, text=True, timeout=120)
    got = json.loads((plain / "summary.json").read_text())["loop"]["rt"]
    assert got["policy"] == "SCHED_OTHER" and got["memory_locked"] is False


def test_a_child_of_the_fifo_loop_starts_as_an_ordinary_task():
    why = _may_use_knobs()
    if why:
        pytest.skip(f"this test process may not use the knobs: {why}")
    code = ("import os, subprocess, sys\n"
            "from hil.loop import rt\n"
            "rt.apply(priority=50)\n"
            "child = subprocess.run([sys.executable, '-c', 'import os; "
            "print(os.sched_getscheduler(0))'], capture_output=True, text=True)\n"
            "print(os.sched_getscheduler(0) & 0xff, child.stdout.strip())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [str(os.SCHED_FIFO), str(os.SCHED_OTHER)]
