"""CAN buses from YAML profiles (configs/buses/): any python-can interface, no branches.

A profile names the python-can ``interface`` and ``channel``, optional ``options`` passed
verbatim to ``can.Bus`` and the ``bitrate`` of the physical link (used for bus-load
figures; SocketCAN takes it from ``ip link``). A profile that cannot be opened becomes one
:class:`~hil.errors.BusError` line: which bus, why, what to try.
"""

from __future__ import annotations

import can

from hil.bus.echo import EchoSuppressingBus
from hil.bus.lean_virtual import LeanVirtualBus
from hil.config.bus_profile import BusProfile
from hil.errors import BusError

# interfaces opened as a subclass of python-can's own class (hil/bus/lean_virtual.py: same bus, a
# cheaper copy per frame sent)
LEAN: dict[str, type[can.BusABC]] = {"virtual": LeanVirtualBus}

HINTS = {
    "socketcan": "is the interface up? for vcan: modprobe vcan; ip link add dev vcan0 type vcan; "
    "ip link set up vcan0 (this kernel may have no CAN at all: use --bus virtual or --bus udp, "
    "or tools/vm)",
    "udp_multicast": "is msgpack installed and is multicast allowed on the loopback?",
    "virtual": "",
}
# a physical SocketCAN interface is brought up, not created (README: the bench at 1 Mbit/s)
CAN_HINT = ("is the interface up? sudo ip link set {channel} type can bitrate 1000000 "
            "restart-ms 100 && sudo ip link set up {channel} (this kernel may have no CAN at "
            "all: use --bus virtual or --bus udp, or tools/vm)")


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
        if profile.interface == "socketcan" and not str(profile.channel).startswith("vcan"):
            hint = CAN_HINT.format(channel=profile.channel)
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BusError(
            f"cannot open bus {profile.describe()}: {reason}" + (f"; {hint}" if hint else "")
        ) from None
    return EchoSuppressingBus(bus) if profile.echoes_own else bus
