"""The loop thread's real-time knobs: SCHED_FIFO, locked memory, one CPU.

ros2_control's controller manager offers the same three (SCHED_FIFO at priority 50,
``lock_memory``, ``cpu_affinity``). Each is off by default and refused with one line
(:class:`~hil.errors.ConfigError`, exit code 2) where this machine does not allow it. The
limits are checked the way the kernel checks them, before anything changes, so a refused
knob leaves the process as it was:

- ``--rt-priority N``: ``sched_setscheduler(SCHED_FIFO, N)`` on the calling thread (the loop
  runs in the main thread), with ``SCHED_RESET_ON_FORK`` so that a child (``hil loop``'s
  DSP process) starts as an ordinary task and applies its own flags. Allowed with
  CAP_SYS_NICE (root) or up to RLIMIT_RTPRIO.
- ``--lock-memory``: ``mlockall(MCL_CURRENT | MCL_FUTURE)``: no page of the process is
  swapped out or faulted in lazily during the run. Allowed with CAP_IPC_LOCK (root) or when
  RLIMIT_MEMLOCK covers everything the process maps (the kernel compares the limit with
  VmSize); with MCL_FUTURE an allocation beyond a finite limit fails later, mid-run, which
  is why ``hil doctor`` asks for ``memlock unlimited``.
- ``--cpu N``: :func:`hil.loop.affinity.pin`.

The OS calls go through :class:`LinuxRt`, the seam tests replace to simulate refusal
without root. :func:`in_force` reads back what holds for the calling thread, for
summary.json's ``loop.rt``.
"""

from __future__ import annotations

import ctypes
import errno
import os
import resource
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.errors import ConfigError
from hil.loop import affinity

CAP_IPC_LOCK = 14  # linux/capability.h
CAP_SYS_NICE = 23
MCL_CURRENT, MCL_FUTURE = 1, 2  # sys/mman.h
UNLIMITED = resource.RLIM_INFINITY
POLICY_NAMES = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_BATCH", "SCHED_IDLE",
                                            "SCHED_FIFO", "SCHED_RR") if hasattr(os, n)}
# what to do when a limit refuses a knob (the refusal and hil doctor's hint say the same)
RTPRIO_HOWTO = ("run as root, or give the user an rtprio limit ('@realtime - rtprio 99' in "
                "/etc/security/limits.conf, the user in group realtime, log in again)")
MEMLOCK_HOWTO = ("raise it to unlimited ('@realtime - memlock unlimited' in "
                 "/etc/security/limits.conf, the user in group realtime, log in again) "
                 "or run as root")


def status_field(status_text: str, key: str) -> str | None:
    """The value of ``key:`` in a /proc/<pid>/status text, or None."""
    for line in status_text.splitlines():
        name, _, value = line.partition(":")
        if name == key:
            return value.strip()
    return None


def has_capability(status_text: str, cap: int) -> bool:
    """Whether the effective capability set (CapEff in /proc/<pid>/status) holds ``cap``."""
    eff = status_field(status_text, "CapEff")
    try:
        return eff is not None and bool(int(eff, 16) >> cap & 1)
    except ValueError:
        return False


def kib_field(status_text: str, key: str) -> int | None:
    """A ``kB`` figure of /proc/<pid>/status (VmSize, VmLck, ...), KiB."""
    value = status_field(status_text, key)
    return int(value.split()[0]) if value and value.split()[0].isdigit() else None


def mib(n_bytes: float) -> str:
    return f"{n_bytes / 2**20:.0f} MiB"


class LinuxRt:
    """The OS calls behind the knobs (Linux). Tests subclass it to refuse or record."""

    def fifo_priorities(self) -> tuple[int, int]:
        return os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)

    def scheduler(self) -> tuple[int, int]:
        """(policy without SCHED_RESET_ON_FORK, priority) of the calling thread."""
        policy = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
        return policy, os.sched_getparam(0).sched_priority

    def set_scheduler(self, policy: int, priority: int) -> None:
        os.sched_setscheduler(0, policy, os.sched_param(priority))

    def soft_limit(self, which: int) -> int:
        return resource.getrlimit(which)[0]

    def status(self) -> str:
        """/proc/self/status ("" where there is none: no capability, nothing mapped)."""
        try:
            return Path("/proc/self/status").read_text()
        except OSError:
            return ""

    def mlockall(self, flags: int) -> int:
        """0, or the errno of a failed mlockall."""
        libc = ctypes.CDLL(None, use_errno=True)
        return 0 if libc.mlockall(flags) == 0 else ctypes.get_errno()

    def munlockall(self) -> None:
        ctypes.CDLL(None, use_errno=True).munlockall()


LINUX = LinuxRt()


@dataclass
class Applied:
    """What :func:`apply` changed, and how to put it back (``hil bench`` runs with and
    without the knobs in one process)."""

    kernel: LinuxRt
    previous_scheduler: tuple[int, int] | None = None
    previous_cpus: set[int] | None = None
    memory_locked: bool = False

    def restore(self) -> None:
        if self.previous_scheduler is not None:
            self.kernel.set_scheduler(*self.previous_scheduler)
        if self.memory_locked:
            self.kernel.munlockall()
        if self.previous_cpus:
            os.sched_setaffinity(0, self.previous_cpus)


def check_priority(priority: int, kernel: LinuxRt = LINUX) -> None:
    """Refuse ``--rt-priority`` (one line) where the kernel would; changes nothing."""
    if not hasattr(os, "sched_setscheduler"):
        raise ConfigError(f"--rt-priority {priority}: SCHED_FIFO needs Linux "
                          "(os.sched_setscheduler)")
    lo, hi = kernel.fifo_priorities()
    if not lo <= priority <= hi:
        raise ConfigError(f"--rt-priority must be a SCHED_FIFO priority {lo}-{hi}, got {priority}")
    limit = kernel.soft_limit(resource.RLIMIT_RTPRIO)
    allowed = limit == UNLIMITED or limit >= priority
    if not allowed and not has_capability(kernel.status(), CAP_SYS_NICE):
        raise ConfigError(f"--rt-priority {priority}: this process may not use SCHED_FIFO "
                          f"{priority} (RLIMIT_RTPRIO is {limit}, no CAP_SYS_NICE): "
                          + RTPRIO_HOWTO)


def check_lock_memory(kernel: LinuxRt = LINUX) -> None:
    """Refuse ``--lock-memory`` (one line) where mlockall would fail; changes nothing."""
    limit = kernel.soft_limit(resource.RLIMIT_MEMLOCK)
    status = kernel.status()
    mapped_kib = kib_field(status, "VmSize") or 0
    if (limit != UNLIMITED and limit < mapped_kib * 1024
            and not has_capability(status, CAP_IPC_LOCK)):
        raise ConfigError(f"--lock-memory: RLIMIT_MEMLOCK is {mib(limit)} and this process "
                          f"maps {mib(mapped_kib * 1024)} (no CAP_IPC_LOCK): " + MEMLOCK_HOWTO)


def apply(priority: int | None = None, lock_memory: bool = False, cpu: int | None = None,
          kernel: LinuxRt = LINUX) -> Applied:
    """Pin, lock, then raise the calling thread to SCHED_FIFO, each only if asked.

    Raises ConfigError with one line for a knob this machine refuses; every check runs
    before the first change. mlockall comes before SCHED_FIFO: faulting every page in
    takes a while, and a FIFO thread doing it would hold its CPU meanwhile.
    """
    if priority is not None:
        check_priority(priority, kernel)
    if lock_memory:
        check_lock_memory(kernel)
    done = Applied(kernel)
    if cpu is not None:
        done.previous_cpus = affinity.allowed_cpus()
        affinity.pin(cpu)
    if lock_memory:
        err = kernel.mlockall(MCL_CURRENT | MCL_FUTURE)
        if err:
            done.restore()
            raise ConfigError(f"--lock-memory: mlockall failed ({os.strerror(err)}): "
                              + MEMLOCK_HOWTO)
        done.memory_locked = True
    if priority is not None:
        previous = kernel.scheduler()
        try:
            fifo = os.SCHED_FIFO | getattr(os, "SCHED_RESET_ON_FORK", 0)
            kernel.set_scheduler(fifo, priority)
        except OSError as exc:
            done.restore()
            why = errno.errorcode.get(exc.errno or 0, str(exc.errno))
            raise ConfigError(
                f"--rt-priority {priority}: the kernel refused SCHED_FIFO ({why}) although "
                "the limits allow it: in a container or a cgroup without real-time time "
                "(cpu.rt_runtime_us 0) the host must grant it") from None
        done.previous_scheduler = previous
    return done


def in_force(kernel: LinuxRt = LINUX) -> dict[str, Any]:
    """What holds for the calling thread now (summary.json ``loop.rt``)."""
    try:
        policy, priority = kernel.scheduler()
        status = kernel.status()
    except (OSError, AttributeError):
        return {}
    cpus = affinity.allowed_cpus()
    locked_kib = kib_field(status, "VmLck")
    return {"policy": POLICY_NAMES.get(policy, str(policy)), "priority": priority,
            "memory_locked": bool(locked_kib), "locked_kib": locked_kib,
            "cpu": next(iter(cpus)) if cpus and len(cpus) == 1 else None,
            "cpus_allowed": sorted(cpus) if cpus else None}
