"""The CAN interface behind a bus profile, as iproute2 reports it.

``ip -details -statistics -json link show DEV`` (no root needed) gives, for a SocketCAN
device, ``linkinfo.info_kind`` ("can", "vcan"), ``linkinfo.info_data`` (``state``,
``berr_counter``, ``restart_ms``, ``bittiming.bitrate`` / ``sample_point``) and
``linkinfo.info_xstats`` (``bus_off``, ``error_passive``, ... since the interface came
up), and ``txqlen``. The runner is injected: tests give canned JSON.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.config.bus_profile import BusProfile
from hil.doctor.checks import FAIL, OK, WARN, Check
from hil.loop.plant_side import MAX_SEND_ERRORS_IN_ROW

IP_ARGS = ("-details", "-statistics", "-json", "link", "show")
TXQUEUELEN_MIN = 100  # frames; the kernel's default for CAN is 10
SAMPLE_POINT_RANGE = (0.70, 0.90)
# the controller's state (linux/can/netlink.h) -> verdict, and what to do
STATES = {
    "ERROR-ACTIVE": (OK, ""),
    "ERROR-WARNING": (WARN, "an error counter passed 96: the bus has trouble (see can_errors)"),
    "ERROR-PASSIVE": (FAIL, "an error counter passed 127: usually no other node acknowledges "
                            "(the DSP off, or at another bitrate) or the bus lacks its 120 Ω "
                            "terminators"),
    "BUS-OFF": (FAIL, "the controller stopped sending (transmit errors passed 255): fix the "
                      "cause (terminators, wiring, every node's bitrate), then sudo ip link set "
                      "{dev} type can restart"),
    "STOPPED": (FAIL, "the interface is down: sudo ip link set {dev} up"),
    "SLEEPING": (WARN, "the controller sleeps: sudo ip link set {dev} down && sudo ip link "
                       "set {dev} up"),
}


@dataclass(frozen=True)
class IpOutput:
    returncode: int
    stdout: str
    stderr: str


IpRunner = Callable[[str], IpOutput]


def run_ip(dev: str) -> IpOutput:
    """``ip -details -statistics -json link show DEV`` on this machine."""
    ip = shutil.which("ip") or next(
        (p for p in ("/usr/sbin/ip", "/sbin/ip", "/bin/ip") if Path(p).exists()), None)
    if ip is None:
        return IpOutput(127, "", "ip (iproute2) not found")
    try:
        p = subprocess.run([ip, *IP_ARGS, dev], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError) as exc:
        return IpOutput(126, "", str(exc))
    return IpOutput(p.returncode, p.stdout, p.stderr)


def ip_from_file(path: Path) -> IpRunner:
    """A runner that answers every device with the JSON saved in ``path``."""
    return lambda dev: IpOutput(0, Path(path).read_text(encoding="utf-8"), "")


def bring_up(dev: str, bitrate: int, sample_point: float | None = None) -> str:
    """The commands that (re)configure a CAN interface and bring it up."""
    sp = f" sample-point {sample_point:.3f}" if sample_point else ""
    return (f"sudo ip link set {dev} down && sudo ip link set {dev} type can bitrate {bitrate}"
            f"{sp} restart-ms 100 && sudo ip link set {dev} up")


def bus_checks(profile: BusProfile, ip: IpRunner = run_ip) -> list[Check]:
    """The checks of the profile's interface: one for a bus that is not SocketCAN."""
    if profile.interface != "socketcan":
        return [Check("bus", OK, f"{profile.describe()}: not SocketCAN, no interface to check")]
    dev = profile.channel
    out = ip(dev)
    if out.returncode != 0:
        why = (out.stderr.strip().splitlines() or ["no output"])[0]
        if "does not exist" in why:
            hint = ("sudo modprobe vcan && sudo ip link add dev {dev} type vcan && sudo ip link "
                    "set up {dev}" if dev.startswith("vcan") else
                    "plug in the adapter and check its driver loaded (ip link lists the "
                    "interfaces; dmesg | grep -i can says why one is missing)")
            return [Check("can_interface", FAIL, f"{dev}: no such interface",
                          hint.format(dev=dev))]
        return [Check("can_interface", WARN, f"cannot run ip for {dev}: {why}",
                      "install iproute2 (apt install iproute2)")]
    try:
        link = json.loads(out.stdout)[0]
        info = link.get("linkinfo") or {}
    except (ValueError, IndexError, KeyError, AttributeError):
        return [Check("can_interface", WARN, f"ip printed no JSON for {dev}",
                      "iproute2 too old for -json: update it")]
    kind = info.get("info_kind") or link.get("link_type") or "?"
    up = "UP" in (link.get("flags") or [])
    where = " ".join(str(link[k]) for k in ("parentbus", "parentdev") if link.get(k))
    data = {"kind": kind, "flags": link.get("flags"), "operstate": link.get("operstate")}
    found = (f"{dev} {'up' if up else 'down'} ({kind}{', ' + where if where else ''}, "
             f"operstate {link.get('operstate')})")
    if kind not in ("can", "vcan", "vxcan"):
        return [Check("can_interface", FAIL, f"{found}: not a CAN interface",
                      f"the channel in {profile.path} names the wrong interface", data)]
    hint = "" if up else (f"sudo ip link set up {dev}" if kind != "can"
                          else bring_up(dev, profile.bitrate))
    checks = [Check("can_interface", OK if up else FAIL, found, hint, data)]
    if kind != "can":
        return checks + [Check(
            "can_bitrate", OK, f"{dev} is virtual CAN ({kind}): no bitrate, sample point or "
            f"error counters to check; the profile's {profile.bitrate} bit/s only sizes the "
            "bus-load figures", data={"bitrate": None})]
    data = info.get("info_data") or {}
    return checks + [state(dev, data), bitrate(dev, data, profile), sample_point(dev, data),
                     restart_ms(dev, data), errors(dev, info.get("info_xstats") or {}),
                     txqueuelen(dev, link.get("txqlen"))]


def state(dev: str, data: dict[str, Any]) -> Check:
    name = data.get("state")
    berr = data.get("berr_counter") or {}
    counters = f", error counters tx {berr.get('tx')} rx {berr.get('rx')}" if berr else ""
    if name not in STATES:
        return Check("can_state", WARN, f"controller state {name or 'not reported'}",
                     f"iproute2 before 5.11 prints it outside its JSON: ip -details link show "
                     f"{dev}", {"state": name})
    verdict, hint = STATES[name]
    return Check("can_state", verdict, f"{name}{counters}", hint.format(dev=dev),
                 {"state": name, "berr_counter": berr})


def bitrate(dev: str, data: dict[str, Any], profile: BusProfile) -> Check:
    rate = (data.get("bittiming") or {}).get("bitrate") or data.get("bittiming_bitrate")
    fix = bring_up(dev, profile.bitrate)
    info = {"bitrate": rate, "profile_bitrate": profile.bitrate}
    if not rate:
        return Check("can_bitrate", FAIL, f"{dev} has no bitrate set", fix, info)
    if rate != profile.bitrate:
        return Check("can_bitrate", FAIL, f"{rate} bit/s, but bus profile {profile.name} says "
                     f"{profile.bitrate}", f"every node runs at the DSP's bitrate: {fix} (or "
                     f"correct bitrate in {profile.path})", info)
    return Check("can_bitrate", OK, f"{rate} bit/s, as bus profile {profile.name} says", data=info)


def sample_point(dev: str, data: dict[str, Any]) -> Check:
    bt = data.get("bittiming") or {}
    try:
        sp = float(bt["sample_point"])  # a string in iproute2 >= 6.x, a number before
    except (KeyError, TypeError, ValueError):
        return Check("can_sample_point", OK, "not reported (the adapter's bit timing is fixed)")
    rate = bt.get("bitrate") or 0
    # CiA 301's recommendation, also the kernel's default (can_calc_bittiming)
    cia = 0.75 if rate > 800_000 else 0.80 if rate > 500_000 else 0.875
    lo, hi = SAMPLE_POINT_RANGE
    info = {"sample_point": sp, "cia_301": cia}
    if lo <= sp <= hi:
        return Check("can_sample_point", OK, f"{sp:.3f}", data=info)
    return Check("can_sample_point", WARN, f"{sp:.3f}, outside {lo:.2f}-{hi:.2f}",
                 f"every node should sample at about the same point (CiA 301: {cia:.3f} at "
                 f"{rate} bit/s): {bring_up(dev, rate, cia)}",
                 info)


def restart_ms(dev: str, data: dict[str, Any]) -> Check:
    ms = data.get("restart_ms")
    if ms is None:
        return Check("can_restart_ms", WARN, "not reported")
    if ms == 0:
        return Check("can_restart_ms", WARN, "0: after a bus-off the interface stays off until "
                     "restarted by hand",
                     f"sudo ip link set {dev} down && sudo ip link set {dev} type can "
                     f"restart-ms 100 && sudo ip link set {dev} up", {"restart_ms": ms})
    return Check("can_restart_ms", OK, f"{ms} ms: the controller restarts by itself after a "
                 "bus-off", data={"restart_ms": ms})


def errors(dev: str, xstats: dict[str, Any]) -> Check:
    if not xstats:
        return Check("can_errors", OK, "the driver reports no error statistics")
    keys = ("bus_off", "error_passive", "error_warning", "bus_error", "arbitration_lost",
            "restarts")
    n = {k: int(xstats.get(k) or 0) for k in keys}
    found = (f"since {dev} came up: {n['bus_off']} bus-off, {n['error_passive']} "
             f"error-passive, {n['error_warning']} error-warning, {n['bus_error']} bus errors, "
             f"{n['restarts']} restarts")
    if n["bus_off"] or n["error_passive"]:
        return Check("can_errors", WARN, found,
                     "look for a missing 120 Ω terminator, a loose connector, a node at another "
                     "bitrate, or no node to acknowledge (the DSP off); the counts start again "
                     "when the interface goes down and up", n)
    return Check("can_errors", OK, found, data=n)


def txqueuelen(dev: str, qlen: int | None) -> Check:
    if qlen is None:
        return Check("can_txqueuelen", WARN, "not reported")
    if qlen < TXQUEUELEN_MIN:
        return Check("can_txqueuelen", WARN, f"{qlen} frames",
                     f"a tick sends 2-3 frames: a queue of {qlen} fills in a short bus "
                     f"disturbance, then every send fails (ENOBUFS: summary.json send_errors; "
                     f"{MAX_SEND_ERRORS_IN_ROW} in a row trip the safe state): sudo ip link "
                     f"set {dev} txqueuelen 1000", {"txqlen": qlen})
    return Check("can_txqueuelen", OK, f"{qlen} frames", data={"txqlen": qlen})
