"""The frame catalogue as data: ``stabilizer.dbc`` loaded once, reduced to plain layouts.

The DBC is the single source of truth. Everything the fast codec needs (IDs, lengths, bit
positions, signedness, scale, offset, raw bounds, data IDs) is read from it here; nothing
about the layout is written down anywhere else in Python.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources

import cantools
from cantools.database.can import Database, Message, Signal

from .e2e import parse_data_id_list

DBC_NAME = "stabilizer.dbc"


@dataclass(frozen=True)
class SignalLayout:
    """One signal's place on the wire and its linear conversion (phys = raw*scale + offset).

    ``raw_min`` / ``raw_max`` are the DBC minimum / maximum rounded to raw counts exactly as
    the encoder rounds (``round((phys - offset) / scale)``); the codec checks raw values
    against them, both ways.
    """

    name: str
    start_bit: int
    length: int
    is_signed: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    raw_min: int
    raw_max: int

    @property
    def mask(self) -> int:
        return (1 << self.length) - 1

    @property
    def width_min(self) -> int:
        """Smallest raw value the bit width can hold."""
        return -(1 << (self.length - 1)) if self.is_signed else 0

    @property
    def width_max(self) -> int:
        """Largest raw value the bit width can hold."""
        return (1 << (self.length - 1)) - 1 if self.is_signed else self.mask

    @property
    def full_width(self) -> bool:
        """True if every raw value the bits can hold is within the DBC range."""
        return self.raw_min <= self.width_min and self.raw_max >= self.width_max


@dataclass(frozen=True)
class MessageLayout:
    """One message: ID, name, sender, cycle time, length, signals, E2E data IDs."""

    frame_id: int
    name: str
    sender: str
    cycle_time_ms: int
    length: int
    signals: tuple[SignalLayout, ...]
    e2e_profile: str
    data_ids: tuple[int, ...]

    def signal(self, name: str) -> SignalLayout:
        for sig in self.signals:
            if sig.name == name:
                return sig
        raise KeyError(f"{self.name} has no signal {name!r}")


def _raw_bounds(sig: Signal) -> tuple[int, int]:
    scale = float(sig.scale)
    offset = float(sig.offset)
    if sig.minimum is None or sig.maximum is None:
        raise ValueError(f"{DBC_NAME}: signal {sig.name} needs a minimum and a maximum")
    raw_min = round((sig.minimum - offset) / scale)
    raw_max = round((sig.maximum - offset) / scale)
    lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    if not lo <= raw_min <= raw_max <= hi:
        raise ValueError(
            f"{DBC_NAME}: signal {sig.name} range [{sig.minimum}, {sig.maximum}] does not fit "
            f"{sig.length} {'signed' if sig.is_signed else 'unsigned'} bits"
        )
    return raw_min, raw_max


def _signal_layout(msg: Message, sig: Signal) -> SignalLayout:
    if sig.byte_order != "little_endian" or sig.is_float or sig.is_multiplexer:
        raise ValueError(f"{DBC_NAME}: {msg.name}.{sig.name} must be an Intel integer signal")
    if not sig.unit:
        raise ValueError(f"{DBC_NAME}: {msg.name}.{sig.name} has no unit")
    raw_min, raw_max = _raw_bounds(sig)
    return SignalLayout(
        name=sig.name,
        start_bit=sig.start,
        length=sig.length,
        is_signed=sig.is_signed,
        scale=float(sig.scale),
        offset=float(sig.offset),
        minimum=float(sig.minimum),
        maximum=float(sig.maximum),
        unit=sig.unit,
        raw_min=raw_min,
        raw_max=raw_max,
    )


def _message_layout(msg: Message) -> MessageLayout:
    attrs = msg.dbc.attributes if msg.dbc is not None else {}
    if msg.is_extended_frame or msg.is_fd:
        raise ValueError(f"{DBC_NAME}: {msg.name} must be a classic 11-bit frame")
    if len(msg.senders) != 1 or msg.cycle_time is None:
        raise ValueError(f"{DBC_NAME}: {msg.name} needs one sender and a GenMsgCycleTime")
    profile = attrs["E2E_Profile"].value if "E2E_Profile" in attrs else ""
    if profile != "AUTOSAR_P02" or "E2E_DataIDList" not in attrs:
        raise ValueError(f"{DBC_NAME}: {msg.name} must be E2E_Profile AUTOSAR_P02 with ids")
    layout = MessageLayout(
        frame_id=msg.frame_id,
        name=msg.name,
        sender=msg.senders[0],
        cycle_time_ms=int(msg.cycle_time),
        length=msg.length,
        signals=tuple(_signal_layout(msg, sig) for sig in msg.signals),
        e2e_profile=profile,
        data_ids=parse_data_id_list(attrs["E2E_DataIDList"].value),
    )
    crc, counter = layout.signal("crc"), layout.signal("counter")
    if (crc.start_bit, crc.length, counter.start_bit, counter.length) != (0, 8, 8, 4):
        raise ValueError(f"{DBC_NAME}: {msg.name}: Profile 2 wants crc at 0|8, counter at 8|4")
    return layout


@cache
def database() -> Database:
    """The cantools database of ``protocol/stabilizer.dbc`` (loaded once, strict)."""
    text = resources.files(__package__).joinpath(DBC_NAME).read_text(encoding="utf-8")
    return cantools.database.load_string(text, database_format="dbc", strict=True)


@cache
def layouts() -> dict[str, MessageLayout]:
    """Every message of the DBC by name."""
    return {msg.name: _message_layout(msg) for msg in database().messages}


def dbc_path() -> str:
    """Filesystem path of the DBC (for ``cantools dump`` and the C generator)."""
    return str(resources.files(__package__).joinpath(DBC_NAME))


def physical_range(message: str, signal: str) -> tuple[float, float]:
    """(minimum, maximum) of a signal, in its unit, from the DBC."""
    sig = layouts()[message].signal(signal)
    return sig.minimum, sig.maximum


def resolution(message: str, signal: str) -> float:
    """One raw count of a signal, in its unit."""
    return abs(layouts()[message].signal(signal).scale)


__all__ = [
    "DBC_NAME",
    "MessageLayout",
    "SignalLayout",
    "database",
    "dbc_path",
    "layouts",
    "physical_range",
    "resolution",
]
