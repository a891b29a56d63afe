"""What to inject: the ``--faults`` specification (text or YAML), validated once.

One flag: ``--faults drop=0.01`` ; all of them:
``--faults drop=0.001,delay=0.01,delay_ticks=1-5,duplicate=0.001,corrupt=0.001,seed=7,``
``direction=rx,dsp_stall_at_s=4,dsp_stall_for_s=0.5,dsp_kill_at_s=8``

The bus faults act in ``hil.bus.faults.FaultyBus``; ``dsp_stall_*`` and ``dsp_kill_at_s``
act in the software DSP (``hil.loop.dsp_side``). Each key is one paramspec declaration
(its check, its row in docs/parameters.md's faults table); an error names the flag or the
file and the key: ``--faults drop must be in [0, 1] (a probability), got 1.5``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from hil.config.files import check_keys, key_values, load_yaml, require_file
from hil.errors import ConfigError
from paramspec import SpecError, from_text, param, specs, validate

DIRECTIONS = ("rx", "tx", "both")
FLAG = "--faults"


def _probability(doc: str) -> Any:
    return param(0.0, low=0.0, high=1.0, hint="a probability", doc=doc)


@dataclass(frozen=True)
class FaultSpec:
    """What to inject, each field one paramspec declaration (its check, its row in
    docs/parameters.md). Probabilities per frame; delays in plant ticks; times in the run's
    plant time."""

    drop: float = _probability("probability that a frame is dropped")
    delay: float = _probability("probability that a frame is held back delay_ticks ticks")
    delay_ticks: tuple[int, ...] = param((1, 5), kind="integer", shape="list", min_len=2,
                                         low=1, unit="ticks", hint="N or N-M ticks",
                                         doc="a delayed frame's delay, drawn uniformly from "
                                             "N..M plant ticks, 1 <= N <= M ([N, M], N-M, "
                                             "or N alone)")
    duplicate: float = _probability("probability that a frame is sent twice")
    corrupt: float = _probability("probability that one bit of a frame's payload is flipped")
    direction: str = param("both", kind="choice", choices=DIRECTIONS,
                           doc="the frames the bus faults act on: received by the bridge "
                               "(rx), sent by it (tx) or both")
    seed: int = param(0, kind="integer", doc="seed of the one RNG every fault draws from "
                                             "(a faulty run is reproducible)")
    dsp_stall_at_s: float | None = param(None, low=0.0, optional=True, none_doc="no stall",
                                         unit="s", doc="the software DSP stops answering "
                                                       "at this plant time")
    dsp_stall_for_s: float = param(1.0, low=0.0, low_strict=True, unit="s",
                                   doc="how long the stall lasts")
    dsp_kill_at_s: float | None = param(None, low=0.0, optional=True, none_doc="never",
                                        unit="s", doc="the software DSP dies (its process "
                                                      "is killed) at this plant time")

    def __post_init__(self) -> None:
        validate(self)
        ticks = self.delay_ticks
        if len(ticks) != 2 or ticks[0] > ticks[1]:
            raise SpecError("delay_ticks", f"must be N or N-M ticks with 1 <= N <= M, got "
                                           f"{_ticks_text(ticks)}")

    @property
    def on_bus(self) -> bool:
        return any((self.drop, self.delay, self.duplicate, self.corrupt))

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: the flag's and the file's keys: the declared fields
FAULT_KEYS = tuple(specs(FaultSpec))


def _ticks_text(ticks: Any) -> str:
    return "-".join(map(str, ticks)) if isinstance(ticks, tuple) else repr(ticks)


def _ticks(v: Any) -> Any:
    """``delay_ticks`` as given (N, [N, M], or the flag's text N-M) -> (N, M); anything
    else as it is, for the declaration to refuse."""
    if isinstance(v, str):
        lo, sep, hi = v.partition("-")
        try:
            return (int(lo), int(hi)) if sep else (int(lo), int(lo))
        except ValueError:
            return v.strip()
    if isinstance(v, int) and not isinstance(v, bool):
        return (v, v)
    return v


def _build(values: dict[str, Any], where: str) -> FaultSpec:
    """FaultSpec from checked keys; a bad value is one line after ``where``."""
    if "delay_ticks" in values:
        values["delay_ticks"] = _ticks(values["delay_ticks"])
    try:
        return FaultSpec(**values)
    except SpecError as exc:
        raise ConfigError(f"{where}{exc}") from None


def parse_faults(text: str | None) -> FaultSpec:
    """``key=value,key=value`` (see module docstring), or a YAML file of the same keys
    (``faults.yaml``: ``drop: 0.01`` ...) -> FaultSpec; one-line errors naming the flag
    (or the file) and the key, in paramspec's form (``--faults drop must be in [0, 1] (a
    probability), got 1.5``)."""
    if not text:
        return FaultSpec()
    if text.endswith((".yaml", ".yml")):
        path = require_file(Path(text), "fault")
        data = load_yaml(path)
        check_keys(data, FAULT_KEYS, "", path)
        return _build(dict(data), f"{path}: ")
    declared = specs(FaultSpec)
    values: dict[str, Any] = {}
    for key, value in key_values(text, FLAG, FAULT_KEYS):
        values[key] = value if key == "delay_ticks" else from_text(declared[key], value)
    return _build(values, f"{FLAG} ")
