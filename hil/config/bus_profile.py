"""Bus profiles (configs/buses/*.yaml): which python-can interface and channel, validated.

A profile names the python-can ``interface`` and ``channel``, optional ``options`` passed
verbatim to ``can.Bus`` and the ``bitrate`` of the physical link (used for bus-load
figures; SocketCAN takes it from ``ip link``). ``hil.bus.open_bus`` opens one. Each key
is one paramspec declaration (its check, its row in docs/parameters.md).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import can

from hil.config.files import check_keys, load_yaml, resolve
from hil.errors import ConfigError
from paramspec import param, spec_of, validate

HOST_DSP = ("inline", "process")


@dataclass(frozen=True)
class BusProfile:
    name: str
    interface: str = param(kind="text", doc="python-can interface name (can.Bus's "
                           "interface=)")
    channel: str = param(kind="text", doc="python-can channel (a number is read as text)")
    bitrate: int = param(1_000_000, kind="integer", low=0, low_strict=True, unit="bit/s",
                         doc="bitrate of the physical link (bus-load figures)")
    options: dict[str, Any] = param(default_factory=dict, kind="mapping",
                                    hint="can.Bus keyword arguments",
                                    doc="passed verbatim to can.Bus")
    path: Path | None = None
    host_dsp: str = param("process", kind="choice", choices=HOST_DSP,
                          doc="how hil loop hosts the software DSP: in the plant's thread "
                              "(in-process buses) or as a hil dsp child process")
    echoes_own: bool = param(False, kind="flag",
                             doc="the interface hands a node its own frames back "
                                 "(udp_multicast); they are dropped before the codec")
    description: str = param("", kind="text", doc="free text")

    def __post_init__(self) -> None:
        validate(self)

    def describe(self) -> str:
        return f"{self.name} ({self.interface}:{self.channel})"


#: the YAML keys: the declared fields
PROFILE_KEYS = {f.name for f in fields(BusProfile) if spec_of(f) is not None}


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
    values = {**data, "interface": interface, "channel": str(data["channel"])}
    if values.get("options") is None:
        values.pop("options", None)
    try:
        return BusProfile(name=path.stem, path=path, **values)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
