"""Bus profiles (configs/buses/*.yaml): which python-can interface and channel, validated.

A profile names the python-can ``interface`` and ``channel``, optional ``options`` passed
verbatim to ``can.Bus`` and the ``bitrate`` of the physical link (used for bus-load
figures; SocketCAN takes it from ``ip link``). ``hil.bus.open_bus`` opens one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from hil.config.files import check_keys, load_yaml, resolve
from hil.errors import ConfigError

PROFILE_KEYS = {
    "interface", "channel", "bitrate", "options", "host_dsp", "echoes_own", "description"
}
HOST_DSP = ("inline", "process")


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
    data = load_yaml(path, empty="the bus profile is empty (it needs interface: and channel:)")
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
    if not isinstance(options, dict) or not all(isinstance(k, str) for k in options):
        raise ConfigError(f"{path}: options must be a mapping of can.Bus keyword arguments")
    host_dsp = data.get("host_dsp", "process")
    if host_dsp not in HOST_DSP:
        raise ConfigError(
            f"{path}: host_dsp must be one of {', '.join(HOST_DSP)}, got {host_dsp!r}"
        )
    echoes_own = data.get("echoes_own", False)
    if not isinstance(echoes_own, bool):
        raise ConfigError(f"{path}: echoes_own must be true or false, got {echoes_own!r}")
    return BusProfile(
        name=path.stem,
        interface=interface,
        channel=str(data["channel"]),
        bitrate=bitrate,
        options=dict(options),
        path=path,
        host_dsp=host_dsp,
        echoes_own=echoes_own,
    )
