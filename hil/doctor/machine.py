"""The machine's checks: what the kernel and its settings will cost a realtime loop.

Each is a pure function of ``root`` (``/`` or a fake tree) and reads only /proc and /sys.
"""

from __future__ import annotations

from pathlib import Path

from hil.doctor.checks import (
    OK,
    WARN,
    Check,
    cmdline_params,
    cpu_dirs,
    cpu_list,
    cpus_label,
    limits,
    meminfo,
    parse_cpu_list,
    read,
)
from hil.loop.rt import (
    CAP_IPC_LOCK,
    CAP_SYS_NICE,
    MEMLOCK_HOWTO,
    RTPRIO_HOWTO,
    has_capability,
    kib_field,
    mib,
)

# idle states slower than this to leave are worth disabling (cpupower idle-set -D takes the
# same figure): a tick that starts after such a wake-up starts that late
IDLE_EXIT_LIMIT_US = 10
RT_PRIORITY_SUGGESTED = 50  # ros2_control's default, the one docs/bench-pc.md uses


def kernel(root: Path) -> Check:
    """The preemption model: PREEMPT_RT or not (``uname -v``, /sys/kernel/realtime)."""
    version = read(root, "proc/sys/kernel/version") or read(root, "proc/version") or ""
    release = read(root, "proc/sys/kernel/osrelease") or "?"
    realtime = read(root, "sys/kernel/realtime") == "1"
    words = version.split()
    data = {"release": release, "version": version, "sys_kernel_realtime": realtime}
    if realtime or "PREEMPT_RT" in words:
        return Check("kernel", OK, f"PREEMPT_RT ({release})", data=data)
    hint = ("boot a PREEMPT_RT kernel (Debian: apt install linux-image-rt-amd64): the worst "
            "wake-up latency drops from milliseconds to tens of µs")
    if "PREEMPT_DYNAMIC" in words:
        mode = cmdline_params(root).get("preempt")
        found = f"PREEMPT_DYNAMIC ({release}, preempt={mode or 'as built'}): not PREEMPT_RT"
        if mode != "full":
            hint += "; until then boot with preempt=full"
    elif "PREEMPT" in words:
        found = f"PREEMPT, a low-latency desktop kernel ({release}): not PREEMPT_RT"
    elif version:
        found = f"no preemption, a server kernel ({release}): not PREEMPT_RT"
    else:
        return Check("kernel", WARN, "cannot read /proc/sys/kernel/version", data=data)
    return Check("kernel", WARN, found, hint, data)


def isolated_cpus(root: Path, cpu: int | None = None) -> Check:
    """CPUs kept free of other tasks (isolcpus) and of the scheduler tick (nohz_full)."""
    params = cmdline_params(root)
    isolated = (parse_cpu_list(read(root, "sys/devices/system/cpu/isolated"))
                or parse_cpu_list(params.get("isolcpus")))
    nohz = (parse_cpu_list(read(root, "sys/devices/system/cpu/nohz_full"))
            or parse_cpu_list(params.get("nohz_full")))
    data = {"isolated": sorted(isolated), "nohz_full": sorted(nohz), "cpu": cpu,
            "isolcpus_param": params.get("isolcpus"), "nohz_full_param": params.get("nohz_full")}
    if not isolated:
        last = max((n for n, _ in cpu_dirs(root)), default=0)
        if last == 0:
            return Check("isolcpus", WARN, "one CPU: nothing to isolate, the loop shares it "
                         "with every other task", "a bench PC needs 2 CPUs or more, one of them "
                         "kept for the loop (isolcpus)", data)
        return Check("isolcpus", WARN, "no isolated CPU: the loop shares its CPU with every "
                     "other task and interrupt",
                     f"keep one for the loop: add isolcpus={last} nohz_full={last} "
                     f"rcu_nocbs={last} to GRUB_CMDLINE_LINUX in /etc/default/grub, "
                     f"update-grub, reboot; then hil run --cpu {last}", data)
    found = f"{cpus_label(isolated)} isolated" + (
        f", nohz_full {cpu_list(nohz)}" if nohz
        else ", no nohz_full (the scheduler tick still interrupts them)")
    if cpu is not None and cpu not in isolated:
        return Check("isolcpus", WARN, f"{found}; --cpu {cpu} is not one of them",
                     f"run the loop on an isolated CPU: --cpu {max(isolated)}", data)
    return Check("isolcpus", OK, found, data=data)


def governor(root: Path) -> Check:
    """The CPU frequency governor of each CPU (performance, or a clock that drops)."""
    govs: dict[str, set[int]] = {}
    for n, d in cpu_dirs(root):
        g = read(d, "cpufreq/scaling_governor")
        if g:
            govs.setdefault(g, set()).add(n)
    data = {g: sorted(c) for g, c in govs.items()}
    if not govs:
        return Check("governor", OK, "no cpufreq: the OS does not scale the clock (a virtual "
                     "machine, or fixed in the firmware)", data=data)
    found = "; ".join(f"{g} on {cpus_label(c)}" for g, c in sorted(govs.items()))
    if set(govs) == {"performance"}:
        return Check("governor", OK, found, data=data)
    return Check("governor", WARN, found,
                 "a CPU that clocks down between ticks runs the next one slowly: sudo "
                 "cpupower frequency-set -g performance (package linux-cpupower), or echo "
                 "performance | sudo tee /sys/devices/system/cpu/cpu*/cpufreq/scaling_governor",
                 data)


def idle_states(root: Path) -> Check:
    """Enabled CPU idle states whose exit latency exceeds IDLE_EXIT_LIMIT_US."""
    slow: dict[tuple[str, int], set[int]] = {}
    n_states = 0
    for n, d in cpu_dirs(root):
        for state in sorted((d / "cpuidle").glob("state*")):
            n_states += 1
            latency = read(state, "latency") or "0"
            if read(state, "disable") != "1" and latency.isdigit() and (
                    int(latency) > IDLE_EXIT_LIMIT_US):
                slow.setdefault((read(state, "name") or state.name, int(latency)),
                                set()).add(n)
    driver = read(root, "sys/devices/system/cpu/cpuidle/current_driver") or "none"
    data = {"driver": driver, "states": n_states, "limit_us": IDLE_EXIT_LIMIT_US,
            "slow_enabled": [{"name": k[0], "exit_latency_us": k[1], "cpus": sorted(c)}
                             for k, c in sorted(slow.items())]}
    if not n_states:
        return Check("idle_states", OK, f"no cpuidle states exposed (driver {driver})",
                     data=data)
    if not slow:
        return Check("idle_states", OK, "no enabled state exits slower than "
                     f"{IDLE_EXIT_LIMIT_US} µs (driver {driver})", data=data)
    found = ", ".join(f"{name} ({lat} µs) on {cpus_label(c)}"
                      for (name, lat), c in sorted(slow.items(), key=lambda x: x[0][1]))
    return Check("idle_states", WARN, f"enabled: {found}",
                 "a tick that wakes the CPU from a deep state starts that late (the loop "
                 "sleeps when --spin-ms is below the period, and in lock-step): sudo cpupower "
                 f"idle-set -D {IDLE_EXIT_LIMIT_US} disables them until reboot; for good, "
                 "intel_idle.max_cstate=1 processor.max_cstate=1 on the kernel command line",
                 data)


def rt_throttling(root: Path) -> Check:
    """sched_rt_runtime_us: how much of each period real-time tasks may take."""
    runtime = read(root, "proc/sys/kernel/sched_rt_runtime_us")
    period = read(root, "proc/sys/kernel/sched_rt_period_us") or "1000000"
    if runtime is None or not runtime.lstrip("-").isdigit() or not period.isdigit():
        return Check("rt_throttling", WARN, "cannot read /proc/sys/kernel/sched_rt_runtime_us")
    rt_us, period_us = int(runtime), int(period)
    data = {"sched_rt_runtime_us": rt_us, "sched_rt_period_us": period_us}
    if rt_us < 0:
        return Check("rt_throttling", OK, "off (sched_rt_runtime_us -1): a SCHED_FIFO loop "
                     "keeps its CPU for as long as it runs", data=data)
    left_ms = (period_us - rt_us) / 1e3
    return Check("rt_throttling", WARN,
                 f"on: real-time tasks get {rt_us} of every {period_us} µs",
                 f"with --rt-priority, a loop that busy-waits its whole period (--spin-ms >= "
                 f"the period) can be stopped for up to {left_ms:g} ms every "
                 f"{period_us / 1e6:g} s: with the loop alone on an isolated CPU, sudo sysctl "
                 "-w kernel.sched_rt_runtime_us=-1 (a file in /etc/sysctl.d/ keeps it); "
                 "otherwise keep --spin-ms below the period", data)


def rt_priority_limit(root: Path) -> Check:
    """Whether ``--rt-priority`` will be allowed (CAP_SYS_NICE, RLIMIT_RTPRIO)."""
    status = read(root, "proc/self/status") or ""
    limit = limits(root).get("Max realtime priority")
    data = {"rlimit_rtprio": limit, "cap_sys_nice": has_capability(status, CAP_SYS_NICE)}
    if data["cap_sys_nice"]:
        return Check("rt_priority", OK, "CAP_SYS_NICE (root): --rt-priority 1-99 allowed",
                     data=data)
    if limit is None:
        return Check("rt_priority", WARN, "cannot read /proc/self/limits", data=data)
    n = 99 if limit == "unlimited" else int(limit)
    if n >= RT_PRIORITY_SUGGESTED:
        return Check("rt_priority", OK, f"RLIMIT_RTPRIO {n}: --rt-priority up to {n} allowed",
                     data=data)
    return Check("rt_priority", WARN, f"RLIMIT_RTPRIO {n}, no CAP_SYS_NICE: --rt-priority "
                 f"{RT_PRIORITY_SUGGESTED} will be refused", RTPRIO_HOWTO, data)


def memlock_limit(root: Path) -> Check:
    """Whether ``--lock-memory`` will be allowed (CAP_IPC_LOCK, RLIMIT_MEMLOCK)."""
    status = read(root, "proc/self/status") or ""
    limit = limits(root).get("Max locked memory")
    mapped_kib = kib_field(status, "VmSize")
    data = {"rlimit_memlock": limit, "cap_ipc_lock": has_capability(status, CAP_IPC_LOCK),
            "doctor_vmsize_kib": mapped_kib}
    if data["cap_ipc_lock"]:
        return Check("memlock", OK, "CAP_IPC_LOCK (root): --lock-memory allowed whatever the "
                     "limit", data=data)
    if limit == "unlimited":
        return Check("memlock", OK, "unlimited (ulimit -l): --lock-memory allowed", data=data)
    if limit is None:
        return Check("memlock", WARN, "cannot read /proc/self/limits", data=data)
    mapped = f" (this process alone maps {mib((mapped_kib or 0) * 1024)})" if mapped_kib else ""
    return Check("memlock", WARN,
                 f"{mib(int(limit))} (ulimit -l), no CAP_IPC_LOCK: --lock-memory is refused "
                 f"where a run maps more{mapped}, and allocations past it fail mid-run",
                 "memlock: " + MEMLOCK_HOWTO, data)


def swap(root: Path) -> Check:
    """Swap in use: a swapped-out page of the loop costs milliseconds to fault back."""
    info = meminfo(root)
    total, free = info.get("SwapTotal"), info.get("SwapFree")
    if total is None or free is None:
        return Check("swap", WARN, "cannot read /proc/meminfo")
    used = total - free
    data = {"swap_total_kib": total, "swap_used_kib": used}
    if total == 0:
        return Check("swap", OK, "no swap", data=data)
    if used == 0:
        return Check("swap", OK, f"{mib(total * 1024)} of swap, none in use", data=data)
    return Check("swap", WARN, f"{mib(used * 1024)} of {mib(total * 1024)} swap in use",
                 "a page of the run that was swapped out costs milliseconds to fault back in: "
                 "--lock-memory keeps the run's pages in RAM; sudo swapoff -a (and its line "
                 "out of /etc/fstab) stops swapping altogether", data)


def all_checks(root: Path, cpu: int | None = None) -> list[Check]:
    return [kernel(root), isolated_cpus(root, cpu), governor(root), idle_states(root),
            rt_throttling(root), rt_priority_limit(root), memlock_limit(root), swap(root)]
