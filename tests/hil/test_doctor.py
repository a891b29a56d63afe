"""hil doctor against fake /proc and /sys trees and canned ``ip -json`` output.

Three machines, each written into tmp_path as the files the checks read:
- a bench PC as it should be: PREEMPT_RT, CPUs 2-3 isolated, performance governor, RT
  throttling off, rtprio and memlock for the user, no swap, a healthy can0 at 1 Mbit/s;
- this VM as it is (PREEMPT_DYNAMIC, 2 CPUs, haltpoll idle, throttling on, root, no swap,
  no can0);
- a bench PC gone wrong: a server kernel, the powersave governor, deep idle states, an
  ordinary user's limits, swap in use, can0 bus-off at the wrong bitrate, restart-ms 0.
Every verdict and its hint is asserted; the floor is injected (no timing asserted). The
real machine's run is a smoke test: exit 0 or 1, never a traceback.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hil.cli.main import main
from hil.config.bus_profile import load_bus_profile
from hil.doctor import can, report
from hil.doctor.checks import cpu_list, parse_cpu_list
from hil.loop import rt

HIL = [sys.executable, "-m", "hil"]
LIMITS_HEADER = "Limit                     Soft Limit           Hard Limit           Units     \n"


def limits_file(memlock: str, rtprio: str) -> str:
    return (LIMITS_HEADER
            + "Max cpu time              unlimited            unlimited            seconds   \n"
            + f"Max locked memory         {memlock:<20} {memlock:<20} bytes     \n"
            + f"Max realtime priority     {rtprio:<20} {rtprio:<20}           \n")


def status_file(cap_eff: str, vmsize_kib: int = 180_000) -> str:
    return (f"Name:\tpython3\nVmPeak:\t  {vmsize_kib} kB\nVmSize:\t  {vmsize_kib} kB\n"
            f"VmLck:\t       0 kB\nCapInh:\t0000000000000000\nCapEff:\t{cap_eff}\n")


def meminfo(swap_total_kib: int, swap_free_kib: int) -> str:
    return (f"MemTotal:       24683520 kB\nSwapCached:            0 kB\n"
            f"SwapTotal:      {swap_total_kib} kB\nSwapFree:       {swap_free_kib} kB\n")


def cpus(n: int, governor: str | None, idle: list[tuple[str, int, int]]) -> dict[str, str]:
    """sys/devices/system/cpu/cpuN/... for n CPUs: the governor, idle states (name, exit
    latency µs, disabled)."""
    files = {}
    for c in range(n):
        base = f"sys/devices/system/cpu/cpu{c}"
        if governor:
            files[f"{base}/cpufreq/scaling_governor"] = governor
        for i, (name, latency, disabled) in enumerate(idle):
            files[f"{base}/cpuidle/state{i}/name"] = name
            files[f"{base}/cpuidle/state{i}/latency"] = str(latency)
            files[f"{base}/cpuidle/state{i}/disable"] = str(disabled)
    return files


def can_link(name: str = "can0", *, state: str = "ERROR-ACTIVE", bitrate: int = 1_000_000,
             sample_point: str = "0.750", restart_ms: int = 100, txqlen: int = 1000,
             up: bool = True, berr: tuple[int, int] = (0, 0), xstats: dict | None = None) -> list:
    """What ``ip -details -statistics -json link show can0`` prints for a USB adapter
    (iproute2 6.x: sample_point is a string)."""
    return [{
        "ifindex": 4, "ifname": name,
        "flags": ["NOARP", "UP", "LOWER_UP", "ECHO"] if up else ["NOARP", "ECHO"],
        "mtu": 16, "qdisc": "pfifo_fast", "operstate": "UP" if up else "DOWN",
        "linkmode": "DEFAULT", "group": "default", "txqlen": txqlen, "link_type": "can",
        "promiscuity": 0, "allmulti": 0, "min_mtu": 0, "max_mtu": 0,
        "linkinfo": {
            "info_kind": "can",
            "info_data": {
                "ctrlmode": [], "state": state, "berr_counter": {"tx": berr[0], "rx": berr[1]},
                "restart_ms": restart_ms,
                "bittiming": {"bitrate": bitrate, "sample_point": sample_point, "tq": 25,
                              "prop_seg": 14, "phase_seg1": 15, "phase_seg2": 10, "sjw": 1,
                              "brp": 2},
                "bittiming_const": {"name": "gs_usb", "tseg1": {"min": 1, "max": 16},
                                    "tseg2": {"min": 1, "max": 8}, "sjw": {"min": 1, "max": 4},
                                    "brp": {"min": 1, "max": 1024}, "brp_inc": 1},
                "clock": 48000000},
            "info_xstats": {"restarts": 0, "bus_error": 0, "arbitration_lost": 0,
                            "error_warning": 0, "error_passive": 0, "bus_off": 0,
                            **(xstats or {})}},
        "num_tx_queues": 1, "num_rx_queues": 1, "parentbus": "usb", "parentdev": "1-1:1.0",
        "stats64": {"rx": {"bytes": 0, "packets": 0, "errors": 0, "dropped": 0,
                           "over_errors": 0, "multicast": 0},
                    "tx": {"bytes": 0, "packets": 0, "errors": 0, "dropped": 0,
                           "carrier_errors": 0, "collisions": 0}}}]


# the guest's own vcan0 (tests/vm: ip -details -statistics -json link show vcan0)
VCAN0 = [{"ifindex": 2, "ifname": "vcan0", "flags": ["NOARP", "UP", "LOWER_UP"], "mtu": 72,
          "qdisc": "noqueue", "operstate": "UNKNOWN", "linkmode": "DEFAULT", "group": "default",
          "txqlen": 1000, "link_type": "can", "promiscuity": 0, "allmulti": 0, "min_mtu": 0,
          "max_mtu": 0, "linkinfo": {"info_kind": "vcan"}, "num_tx_queues": 1,
          "num_rx_queues": 1, "gso_max_size": 65536, "gso_max_segs": 65535,
          "tso_max_size": 65536, "tso_max_segs": 65535, "gro_max_size": 65536,
          "stats64": {"rx": {"bytes": 0, "packets": 0, "errors": 0, "dropped": 0,
                             "over_errors": 0, "multicast": 0},
                      "tx": {"bytes": 0, "packets": 0, "errors": 0, "dropped": 0,
                             "carrier_errors": 0, "collisions": 0}}}]

RT_BOX = {
    "proc/sys/kernel/version": "#1 SMP PREEMPT_RT Debian 6.1.76-1 (2024-02-01)",
    "proc/sys/kernel/osrelease": "6.1.0-18-rt-amd64",
    "sys/kernel/realtime": "1",
    "proc/cmdline": "BOOT_IMAGE=/boot/vmlinuz-6.1.0-18-rt-amd64 root=/dev/sda1 ro quiet "
                    "isolcpus=2,3 nohz_full=2,3 rcu_nocbs=2,3 intel_idle.max_cstate=1",
    "sys/devices/system/cpu/isolated": "2-3",
    "sys/devices/system/cpu/nohz_full": "2-3",
    "sys/devices/system/cpu/cpuidle/current_driver": "intel_idle",
    **cpus(4, "performance", [("POLL", 0, 0), ("C1", 2, 0), ("C1E", 10, 0), ("C6", 133, 1)]),
    "proc/sys/kernel/sched_rt_runtime_us": "-1",
    "proc/sys/kernel/sched_rt_period_us": "1000000",
    "proc/self/limits": limits_file("unlimited", "99"),
    "proc/self/status": status_file("0000000000000000"),  # an ordinary user in @realtime
    "proc/meminfo": meminfo(0, 0),
    "ip/can0.json": json.dumps(can_link()),
}

THIS_VM = {  # this 2-CPU VM's own files (the kernel command line trimmed to its kernel part)
    "proc/sys/kernel/version": "#1 SMP PREEMPT_DYNAMIC @0",
    "proc/sys/kernel/osrelease": "6.18.44-fc-v2633",
    "proc/cmdline": "mitigations=auto,no_guest_host,no_guest_guest console=ttyS0 quiet "
                    "reboot=k panic=1 nomodule random.trust_cpu=1 psi=1 "
                    "cpuidle_haltpoll.force=1 haltpoll.guest_halt_poll_ns=0",
    "sys/devices/system/cpu/isolated": "",
    "sys/devices/system/cpu/cpuidle/current_driver": "haltpoll",
    **cpus(2, None, [("POLL", 0, 0), ("haltpoll", 1, 0)]),
    "proc/sys/kernel/sched_rt_runtime_us": "950000",
    "proc/sys/kernel/sched_rt_period_us": "1000000",
    "proc/self/limits": limits_file("8388608", "0"),
    "proc/self/status": status_file("000001fffeffffff", 162_348),  # root
    "proc/meminfo": meminfo(0, 0),
}

SICK_BOX = {
    "proc/sys/kernel/version": "#1 SMP Debian 6.1.76-1 (2024-02-01)",
    "proc/sys/kernel/osrelease": "6.1.0-18-amd64",
    "proc/cmdline": "BOOT_IMAGE=/boot/vmlinuz-6.1.0-18-amd64 root=/dev/sda1 ro quiet",
    "sys/devices/system/cpu/isolated": "",
    "sys/devices/system/cpu/cpuidle/current_driver": "intel_idle",
    **cpus(4, "powersave", [("POLL", 0, 0), ("C1", 2, 0), ("C1E", 10, 0), ("C6", 133, 0)]),
    "proc/sys/kernel/sched_rt_runtime_us": "950000",
    "proc/sys/kernel/sched_rt_period_us": "1000000",
    "proc/self/limits": limits_file("65536", "0"),
    "proc/self/status": status_file("0000000000000000"),
    "proc/meminfo": meminfo(2_097_152, 1_572_864),  # 512 MiB of 2 GiB in use
    "ip/can0.json": json.dumps(can_link(state="BUS-OFF", bitrate=500_000, sample_point="0.600",
                                        restart_ms=0, txqlen=10, berr=(248, 0),
                                        xstats={"bus_off": 3, "error_passive": 5,
                                                "error_warning": 7, "bus_error": 1200})),
}


def tree(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "root"
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + ("\n" if not text.endswith("\n") else ""))
    return root


def fake_ip(root: Path) -> can.IpRunner:
    """root/ip/DEV.json as ip's output, or ip's answer for a device that does not exist."""
    def run(dev: str) -> can.IpOutput:
        path = root / "ip" / f"{dev}.json"
        if path.is_file():
            return can.IpOutput(0, path.read_text(), "")
        return can.IpOutput(1, "", f'Device "{dev}" does not exist.\n')
    return run


class FakeFloor:
    """Stands in for the 5 s measurement: records where it ran, returns given figures."""

    def __init__(self, overruns: int = 0, p999_us: float = 12.0) -> None:
        self.calls: list[tuple] = []
        self.overruns, self.p999_us = overruns, p999_us

    def __call__(self, duration_s: float, rate_hz: float, cpu: int | None) -> dict:
        self.calls.append((duration_s, rate_hz, cpu))
        return {"ticks": int(duration_s * rate_hz), "rate_hz": rate_hz, "work_us": 100.0,
                "overruns": self.overruns,
                "tick_late_us": {"count": 5000, "p50": 2.0, "p99": 6.0,
                                 "p99.9": self.p999_us, "max": 40.0 + self.p999_us},
                "os": {"steal_ms_all_cpus": 0.0, "run_delay_ms": 0.1}}


def diagnose(tmp_path, files, bus="can0", floor=None, **kw):
    root = tree(tmp_path, files)
    checks = report.diagnose(root, load_bus_profile(bus), ip=fake_ip(root),
                             floor=floor or FakeFloor(), **kw)
    return {c.name: c for c in checks}, checks


def verdicts(by_name):
    return {n: c.verdict for n, c in by_name.items()}


# -- the three machines ----------------------------------------------------------------------
def test_a_preempt_rt_box_with_isolated_cpus_and_a_healthy_can0_is_all_ok(tmp_path):
    floor = FakeFloor()
    got, checks = diagnose(tmp_path, RT_BOX, floor=floor)
    assert set(verdicts(got).values()) == {"ok"}, {n: c.found for n, c in got.items()
                                                   if c.verdict != "ok"}
    assert report.exit_code(checks) == 0
    assert list(got) == ["kernel", "isolcpus", "governor", "idle_states", "rt_throttling",
                         "rt_priority", "memlock", "swap", "can_interface", "can_state",
                         "can_bitrate", "can_sample_point", "can_restart_ms", "can_errors",
                         "can_txqueuelen", "floor"]
    assert got["kernel"].found == "PREEMPT_RT (6.1.0-18-rt-amd64)"
    assert got["isolcpus"].found == "CPUs 2-3 isolated, nohz_full 2-3"
    assert got["governor"].found == "performance on CPUs 0-3"
    assert got["idle_states"].found.startswith("no enabled state exits slower than 10 µs")
    assert got["rt_throttling"].found.startswith("off (sched_rt_runtime_us -1)")
    assert got["rt_priority"].found == "RLIMIT_RTPRIO 99: --rt-priority up to 99 allowed"
    assert got["memlock"].found == "unlimited (ulimit -l): --lock-memory allowed"
    assert got["swap"].found == "no swap"
    assert got["can_interface"].found == "can0 up (can, usb 1-1:1.0, operstate UP)"
    assert got["can_state"].found == "ERROR-ACTIVE, error counters tx 0 rx 0"
    assert got["can_bitrate"].found == "1000000 bit/s, as bus profile can0 says"
    assert got["can_sample_point"].found == "0.750"
    assert got["can_restart_ms"].found.startswith("100 ms")
    assert got["can_txqueuelen"].found == "1000 frames"
    # the floor ran on the last isolated CPU, as hil bench's floor (5 s at 1 kHz)
    assert floor.calls == [(5.0, 1000.0, 3)]
    assert got["floor"].found.startswith("CPU 3, 5 s at 1000 Hz: 0 overruns, lateness p99.9 12")
    assert all(not c.hint for c in checks)


def test_this_vm(tmp_path):
    got, checks = diagnose(tmp_path, THIS_VM)
    assert verdicts(got) == {
        "kernel": "warn", "isolcpus": "warn", "governor": "ok", "idle_states": "ok",
        "rt_throttling": "warn", "rt_priority": "ok", "memlock": "ok", "swap": "ok",
        "can_interface": "fail", "floor": "ok"}
    assert report.exit_code(checks) == 1
    k = got["kernel"]
    assert k.found == "PREEMPT_DYNAMIC (6.18.44-fc-v2633, preempt=as built): not PREEMPT_RT"
    assert "linux-image-rt-amd64" in k.hint and "preempt=full" in k.hint
    assert got["isolcpus"].found.startswith("no isolated CPU")
    assert "isolcpus=1 nohz_full=1 rcu_nocbs=1" in got["isolcpus"].hint
    assert "hil run --cpu 1" in got["isolcpus"].hint
    assert got["governor"].found.startswith("no cpufreq")
    assert got["idle_states"].found == "no enabled state exits slower than 10 µs (driver haltpoll)"
    t = got["rt_throttling"]
    assert t.found == "on: real-time tasks get 950000 of every 1000000 µs"
    assert "up to 50 ms every 1 s" in t.hint and "sched_rt_runtime_us=-1" in t.hint
    assert "--spin-ms below the period" in t.hint
    assert got["rt_priority"].found.startswith("CAP_SYS_NICE (root)")
    assert got["memlock"].found.startswith("CAP_IPC_LOCK (root)")
    assert got["can_interface"].found == "can0: no such interface"
    assert "plug in the adapter" in got["can_interface"].hint
    assert got["floor"].data["cpu"] is None  # nothing isolated: not pinned


def test_a_bus_off_can0_the_powersave_governor_and_swap_in_use(tmp_path):
    got, checks = diagnose(tmp_path, SICK_BOX, floor=FakeFloor(overruns=46, p999_us=386.0))
    assert verdicts(got) == {
        "kernel": "warn", "isolcpus": "warn", "governor": "warn", "idle_states": "warn",
        "rt_throttling": "warn", "rt_priority": "warn", "memlock": "warn", "swap": "warn",
        "can_interface": "ok", "can_state": "fail", "can_bitrate": "fail",
        "can_sample_point": "warn", "can_restart_ms": "warn", "can_errors": "warn",
        "can_txqueuelen": "warn", "floor": "warn"}
    assert report.exit_code(checks) == 1
    assert got["kernel"].found == "no preemption, a server kernel (6.1.0-18-amd64): not PREEMPT_RT"
    assert "preempt=full" not in got["kernel"].hint
    g = got["governor"]
    assert g.found == "powersave on CPUs 0-3" and "cpupower frequency-set -g performance" in g.hint
    i = got["idle_states"]
    assert i.found == "enabled: C6 (133 µs) on CPUs 0-3" and "cpupower idle-set -D 10" in i.hint
    p = got["rt_priority"]
    assert p.found == "RLIMIT_RTPRIO 0, no CAP_SYS_NICE: --rt-priority 50 will be refused"
    assert p.hint == rt.RTPRIO_HOWTO
    m = got["memlock"]
    assert m.found.startswith("0 MiB (ulimit -l), no CAP_IPC_LOCK: --lock-memory is refused")
    assert m.hint == "memlock: " + rt.MEMLOCK_HOWTO and "unlimited" in m.hint
    s = got["swap"]
    assert s.found == "512 MiB of 2048 MiB swap in use"
    assert "--lock-memory" in s.hint and "swapoff -a" in s.hint
    st = got["can_state"]
    assert st.found == "BUS-OFF, error counters tx 248 rx 0"
    assert "stopped sending" in st.hint and "ip link set can0 type can restart" in st.hint
    b = got["can_bitrate"]
    assert b.found == "500000 bit/s, but bus profile can0 says 1000000"
    assert "type can bitrate 1000000 restart-ms 100" in b.hint
    sp = got["can_sample_point"]
    assert sp.found == "0.600, outside 0.70-0.90"
    assert "CiA 301: 0.875 at 500000 bit/s" in sp.hint and "sample-point 0.875" in sp.hint
    r = got["can_restart_ms"]
    assert r.found.startswith("0: after a bus-off") and "restart-ms 100" in r.hint
    e = got["can_errors"]
    assert e.found == ("since can0 came up: 3 bus-off, 5 error-passive, 7 error-warning, "
                       "1200 bus errors, 0 restarts")
    assert "120 Ω terminator" in e.hint
    q = got["can_txqueuelen"]
    assert q.found == "10 frames" and "txqueuelen 1000" in q.hint and "ENOBUFS" in q.hint
    f = got["floor"]
    assert f.found.startswith("not pinned, 5 s at 1000 Hz: 46 overruns, lateness p99.9 386 µs")
    assert "target p99.9 <= 100 µs" in f.hint


# -- single checks --------------------------------------------------------------------------
def test_vcan_has_no_bitrate_and_the_check_says_so(tmp_path):
    got, checks = diagnose(tmp_path, {**RT_BOX, "ip/vcan0.json": json.dumps(VCAN0)},
                           bus="vcan0")
    assert got["can_interface"].verdict == "ok"
    assert got["can_interface"].found == "vcan0 up (vcan, operstate UNKNOWN)"
    assert got["can_bitrate"].verdict == "ok"
    assert got["can_bitrate"].found.startswith("vcan0 is virtual CAN (vcan): no bitrate")
    assert "can_state" not in got and report.exit_code(checks) == 0


def test_a_bus_that_is_not_socketcan_has_one_line(tmp_path):
    got, _ = diagnose(tmp_path, RT_BOX, bus="virtual")
    assert got["bus"].verdict == "ok" and "not SocketCAN" in got["bus"].found
    assert not any(n.startswith("can_") for n in got)


def test_a_can0_that_is_down(tmp_path):
    files = {**RT_BOX, "ip/can0.json": json.dumps(can_link(up=False, state="STOPPED"))}
    got, _ = diagnose(tmp_path, files)
    assert got["can_interface"].verdict == "fail"
    assert got["can_interface"].found.startswith("can0 down")
    assert got["can_interface"].hint.endswith("sudo ip link set can0 up")
    assert got["can_state"].verdict == "fail" and got["can_state"].found.startswith("STOPPED")


def test_an_interface_that_is_not_can(tmp_path):
    eth = [{"ifname": "can0", "flags": ["UP"], "operstate": "UP", "link_type": "ether",
            "linkinfo": {"info_kind": "veth"}}]
    got, _ = diagnose(tmp_path, {**RT_BOX, "ip/can0.json": json.dumps(eth)})
    assert got["can_interface"].verdict == "fail"
    assert got["can_interface"].found.endswith("not a CAN interface")


def test_no_ip_command_is_a_warning_with_what_to_install(tmp_path):
    root = tree(tmp_path, RT_BOX)
    checks = can.bus_checks(load_bus_profile("can0"),
                            lambda dev: can.IpOutput(127, "", "ip (iproute2) not found"))
    assert [(c.name, c.verdict) for c in checks] == [("can_interface", "warn")]
    assert "iproute2" in checks[0].hint and root.is_dir()


def test_an_error_warning_state_and_an_odd_sample_point_warn(tmp_path):
    link = can_link(state="ERROR-WARNING", sample_point="0.950", berr=(100, 3))
    got, _ = diagnose(tmp_path, {**RT_BOX, "ip/can0.json": json.dumps(link)})
    assert got["can_state"].verdict == "warn" and "passed 96" in got["can_state"].hint
    assert got["can_sample_point"].verdict == "warn"
    assert "CiA 301: 0.750 at 1000000 bit/s" in got["can_sample_point"].hint


def test_a_cpu_that_is_not_isolated_warns(tmp_path):
    floor = FakeFloor()
    got, _ = diagnose(tmp_path, RT_BOX, cpu=1, floor=floor)
    assert got["isolcpus"].verdict == "warn"
    assert got["isolcpus"].found.endswith("--cpu 1 is not one of them")
    assert got["isolcpus"].hint == "run the loop on an isolated CPU: --cpu 3"
    assert floor.calls[0][2] == 1  # measured where it was asked


def test_a_one_cpu_machine_has_nothing_to_isolate(tmp_path):
    files = {k: v for k, v in THIS_VM.items() if "/cpu1/" not in k}
    got, _ = diagnose(tmp_path, files)
    assert got["isolcpus"].verdict == "warn"
    assert got["isolcpus"].found.startswith("one CPU: nothing to isolate")
    assert "isolcpus=0" not in got["isolcpus"].hint


def test_the_floor_can_be_skipped(tmp_path):
    floor = FakeFloor()
    got, _ = diagnose(tmp_path, RT_BOX, floor=floor, floor_s=0)
    assert got["floor"].verdict == "ok" and got["floor"].found == "not measured (--floor-s 0)"
    assert floor.calls == []


def test_cpu_lists_the_kernel_way():
    assert parse_cpu_list("managed_irq,domain,2-3,5") == {2, 3, 5}
    assert parse_cpu_list("") == set() and parse_cpu_list(None) == set()
    assert cpu_list({0, 1, 2, 5, 7, 8}) == "0-2,5,7-8"


def test_the_screen_has_a_line_per_check_and_the_hints_under_warnings(tmp_path):
    got, checks = diagnose(tmp_path, SICK_BOX)
    text = report.render(checks, load_bus_profile("can0"))
    lines = text.splitlines()
    assert lines[0] == "hil doctor: this machine and bus can0 (socketcan:can0)"
    assert lines[-1] == "2 ok, 12 warn, 2 fail"
    for c in checks:
        assert any(ln.startswith(f"  {c.verdict:<5} {c.name:<15} ") for ln in lines), c.name
    assert text.count("-> ") == 14  # every warn and fail says what to do, no ok does
    assert max(len(ln) for ln in lines) <= report.WIDTH


# -- the command line --------------------------------------------------------------------------
def cli(capsys, *args):
    code = main(["doctor", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_json_against_a_fake_tree(tmp_path, capsys):
    root = tree(tmp_path, RT_BOX)
    code, out, _ = cli(capsys, "--root", root, "--ip-json", root / "ip" / "can0.json",
                       "--floor-s", 0, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["exit_code"] == 0 and doc["counts"] == {"ok": 16, "warn": 0,
                                                                      "fail": 0}
    assert doc["bus"] == "can0 (socketcan:can0)"
    by = {c["name"]: c for c in doc["checks"]}
    assert by["can_bitrate"]["data"] == {"bitrate": 1_000_000, "profile_bitrate": 1_000_000}
    assert by["isolcpus"]["data"]["isolated"] == [2, 3]


def test_cli_text_and_exit_1_when_a_check_fails(tmp_path, capsys):
    root = tree(tmp_path, SICK_BOX)
    code, out, _ = cli(capsys, "--root", root, "--ip-json", root / "ip" / "can0.json",
                       "--floor-s", 0)
    assert code == 1
    assert "  fail  can_state       BUS-OFF, error counters tx 248 rx 0" in out


@pytest.mark.parametrize("args,message", [
    (["--floor-s", "-1"], "hil: error: --floor-s must be >= 0 (0 skips the floor), got -1\n"),
    (["--rate-hz", "0"], "hil: error: --rate-hz must be in [1, 20000], got 0\n"),
    (["--cpu", "4096"], "hil: error: --cpu 4096: this machine has CPUs 0-"),
    (["--bus", "no-such-bus"], "hil: error: "),
    (["--root", "/no/such/dir"], "hil: error: --root /no/such/dir: no proc directory there\n"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    code, out, err = cli(capsys, *args)
    assert code == 2 and out == ""
    assert err.startswith(message) and err.count("\n") == 1, err


@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_this_real_machine_smoke(extra):
    proc = subprocess.run([*HIL, "doctor", "--floor-s", "0.5", *extra], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr
    if extra:
        doc = json.loads(proc.stdout)
        assert doc["exit_code"] == proc.returncode and doc["checks"][-1]["name"] == "floor"
    else:
        assert proc.stdout.startswith("hil doctor: this machine and bus can0")
