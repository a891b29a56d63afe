"""CAN buses from YAML profiles (configs/buses/): any python-can interface, no branches.

A profile names the python-can ``interface`` and ``channel``, optional ``options`` passed
verbatim to ``can.Bus`` and the ``bitrate`` of the physical link (used for bus-load
figures; SocketCAN takes it from ``ip link``). A profile that cannot be opened becomes one
:class:`~hil.errors.BusError` line: which bus, why, what to try.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from hil.config import check_keys, load_yaml, resolve
from hil.errors import BusError, ConfigError
from hil.vbus import LeanVirtualBus

PROFILE_KEYS = {
    "interface", "channel", "bitrate", "options", "host_dsp", "echoes_own", "description"
}
# frames remembered as our own: 4096 is >1 s at 1 kHz (3 frames a tick), so an echo
# delivered after a long stall of either process is still known (64 was ~10 ms at 2 kHz,
# and a 29 ms stall let 168 echoes through as `wrong_sender`). A peer's frame can never be
# taken for an echo: the key holds the CAN ID, and the DSP sends on other IDs than ours.
ECHO_MEMORY = 4096
# interfaces opened as a subclass of python-can's own class (hil/vbus.py: same bus, a
# cheaper copy per frame sent)
LEAN: dict[str, type[can.BusABC]] = {"virtual": LeanVirtualBus}
HOST_DSP = ("inline", "process")

HINTS = {
    "socketcan": "is the interface up? for vcan: modprobe vcan; ip link add dev vcan0 type vcan; "
    "ip link set up vcan0 (this kernel may have no CAN at all: use --bus virtual or --bus udp, "
    "or tools/vm)",
    "udp_multicast": "is msgpack installed and is multicast allowed on the loopback?",
    "virtual": "",
}


@dataclass(frozen=True)
class BusProfile:
    name: str
    interface: str
    channel: str
    bitrate: int = 1_000_000
    options: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    # how `hil loop` hosts the software DSP on this bus: in the plant's own thread
    # (in-process buses) or as a `hil dsp` child process (buses that cross processes)
    host_dsp: str = "process"
    # the interface hands a node its own frames back (python-can's udp_multicast does:
    # it has no receive_own_messages=False); they are dropped before the codec sees them
    echoes_own: bool = False

    def describe(self) -> str:
        return f"{self.name} ({self.interface}:{self.channel})"


def load_bus_profile(name_or_path: str) -> BusProfile:
    """Read and validate ``configs/buses/<name>.yaml`` (or a path)."""
    path = resolve("buses", name_or_path)
    data = load_yaml(path)
    check_keys(data, PROFILE_KEYS, "", path)
    for key in ("interface", "channel"):
        if not isinstance(data.get(key), (str, int)) or data.get(key) == "":
            raise ConfigError(f"{path}: {key} must be given (a python-can {key} name)")
    interface = str(data["interface"])
    if interface not in can.VALID_INTERFACES:
        raise ConfigError(
            f"{path}: interface {interface!r} is not a python-can interface "
            f"(known: {', '.join(sorted(can.VALID_INTERFACES))})"
        )
    bitrate = data.get("bitrate", 1_000_000)
    if isinstance(bitrate, bool) or not isinstance(bitrate, int) or bitrate <= 0:
        raise ConfigError(f"{path}: bitrate must be a positive integer in bit/s, got {bitrate!r}")
    options = data.get("options") or {}
    if not isinstance(options, dict):
        raise ConfigError(f"{path}: options must be a mapping of can.Bus keyword arguments")
    host_dsp = data.get("host_dsp", "process")
    if host_dsp not in HOST_DSP:
        raise ConfigError(
            f"{path}: host_dsp must be one of {', '.join(HOST_DSP)}, got {host_dsp!r}"
        )
    return BusProfile(
        name=path.stem,
        interface=interface,
        channel=str(data["channel"]),
        bitrate=bitrate,
        options=dict(options),
        path=path,
        host_dsp=host_dsp,
        echoes_own=bool(data.get("echoes_own", False)),
    )


def open_bus(profile: BusProfile, channel: str | None = None) -> can.BusABC:
    """Open the bus of ``profile`` (optionally on another channel); failure is one line."""
    try:
        lean = LEAN.get(profile.interface)
        if lean is not None:
            bus = lean(channel=channel or profile.channel, **profile.options)
        else:
            bus = can.Bus(
                interface=profile.interface, channel=channel or profile.channel,
                **profile.options
            )
    except (can.CanError, OSError, ImportError, ValueError, TypeError) as exc:
        hint = HINTS.get(profile.interface, "check the interface name, channel and driver")
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BusError(
            f"cannot open bus {profile.describe()}: {reason}" + (f"; {hint}" if hint else "")
        ) from None
    return EchoSuppressingBus(bus) if profile.echoes_own else bus


class EchoSuppressingBus(can.BusABC):
    """Drops received frames identical (ID and data) to one this node sent among its last
    ``ECHO_MEMORY``: our own frames handed back by the interface, however late.

    Every frame this node sends carries its tick or an alive counter and a CRC, so a frame
    identical to one of ours is our echo; a peer sends on other IDs.
    """

    def __init__(self, inner: can.BusABC) -> None:
        self._inner = inner
        self._recent: dict[tuple[int, bytes], int] = {}
        self._order: deque[tuple[int, bytes]] = deque()
        self.echoes_dropped = 0
        super().__init__(channel=getattr(inner, "channel_info", "echo-suppressed"))
        self.channel_info = getattr(inner, "channel_info", "")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._inner.send(msg, timeout)
        key = (msg.arbitration_id, bytes(msg.data))
        self._recent[key] = self._recent.get(key, 0) + 1
        self._order.append(key)
        if len(self._order) > ECHO_MEMORY:
            old = self._order.popleft()
            n = self._recent[old] - 1
            if n:
                self._recent[old] = n
            else:
                del self._recent[old]

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self._inner.recv(timeout)
        if msg is not None and (msg.arbitration_id, bytes(msg.data)) in self._recent:
            self.echoes_dropped += 1
            return None, False
        return msg, False

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()
