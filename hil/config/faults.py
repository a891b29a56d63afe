"""What to inject: the ``--faults`` specification (text or YAML), validated once.

One flag: ``--faults drop=0.01`` ; all of them:
``--faults drop=0.001,delay=0.01,delay_ticks=1-5,duplicate=0.001,corrupt=0.001,seed=7,``
``direction=rx,dsp_stall_at_s=4,dsp_stall_for_s=0.5,dsp_kill_at_s=8``

The bus faults act in ``hil.bus.faults.FaultyBus``; ``dsp_stall_*`` and ``dsp_kill_at_s``
act in the software DSP (``hil.loop.dsp_side``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from hil.config.files import check_keys, key_values, load_yaml, require_file
from hil.errors import ConfigError

DIRECTIONS = ("rx", "tx", "both")


@dataclass(frozen=True)
class FaultSpec:
    """What to inject. Probabilities in [0, 1]; delays in plant ticks."""

    drop: float = 0.0
    delay: float = 0.0
    delay_ticks: tuple[int, int] = (1, 5)
    duplicate: float = 0.0
    corrupt: float = 0.0
    direction: str = "both"
    seed: int = 0
    dsp_stall_at_s: float | None = None
    dsp_stall_for_s: float = 1.0
    dsp_kill_at_s: float | None = None

    def __post_init__(self) -> None:
        self._check_types()
        for name in ("drop", "delay", "duplicate", "corrupt"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ConfigError(f"--faults {name} is a probability in [0, 1], got {p}")
        lo, hi = self.delay_ticks
        if not 1 <= lo <= hi:
            raise ConfigError(
                f"--faults delay_ticks must be N or N-M with 1 <= N <= M, got {lo}-{hi}"
            )
        if self.direction not in DIRECTIONS:
            raise ConfigError(
                f"--faults direction must be one of {', '.join(DIRECTIONS)}, got {self.direction!r}"
            )
        if self.dsp_stall_for_s <= 0:
            raise ConfigError(f"--faults dsp_stall_for_s must be > 0, got {self.dsp_stall_for_s}")
        for name in ("dsp_stall_at_s", "dsp_kill_at_s"):
            at = getattr(self, name)
            if at is not None and not (math.isfinite(at) and at >= 0):
                raise ConfigError(f"--faults {name} is a time in the run, >= 0 s, got {at:g}")

    def _check_types(self) -> None:
        """Numbers where numbers are meant (a YAML file can hand any type: ``seed: x`` was
        taken, ``drop: x`` failed on Python's own comparison message)."""
        def real(v: Any) -> bool:
            return not isinstance(v, bool) and isinstance(v, (int, float))

        for name in ("drop", "delay", "duplicate", "corrupt", "dsp_stall_for_s"):
            if not real(getattr(self, name)):
                raise ConfigError(f"--faults {name} must be a number, got {getattr(self, name)!r}")
        for name in ("dsp_stall_at_s", "dsp_kill_at_s"):
            at = getattr(self, name)
            if at is not None and not real(at):
                raise ConfigError(f"--faults {name} must be a time in s, got {at!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ConfigError(f"--faults seed must be an integer, got {self.seed!r}")
        ticks = self.delay_ticks
        if (not isinstance(ticks, tuple) or len(ticks) != 2
                or not all(isinstance(t, int) and not isinstance(t, bool) for t in ticks)):
            raise ConfigError(f"--faults delay_ticks must be N or N-M ticks (integers), got "
                              f"{ticks!r}")

    @property
    def on_bus(self) -> bool:
        return any((self.drop, self.delay, self.duplicate, self.corrupt))

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def parse_faults(text: str | None) -> FaultSpec:
    """``key=value,key=value`` (see module docstring), or a YAML file of the same keys
    (``faults.yaml``: ``drop: 0.01`` ...) -> FaultSpec; one-line errors."""
    if not text:
        return FaultSpec()
    if text.endswith((".yaml", ".yml")):
        return _faults_from_yaml(text)
    kwargs: dict[str, Any] = {}
    known = {f.name: f for f in fields(FaultSpec)}
    for key, value in key_values(text, "--faults", known):
        try:
            if key == "delay_ticks":
                lo, sep, hi = value.partition("-")
                if sep and not hi.strip():
                    raise ValueError(value)  # "5-": the upper end is missing
                kwargs[key] = (int(lo), int(hi or lo))
            elif key == "direction":
                kwargs[key] = value.strip()
            elif key == "seed":
                kwargs[key] = int(value)
            else:
                kwargs[key] = float(value)
        except ValueError:
            raise ConfigError(f"--faults: {key} needs a number, got {value!r}") from None
    return FaultSpec(**kwargs)


def _faults_from_yaml(path_text: str) -> FaultSpec:
    path = require_file(Path(path_text), "fault")
    data = load_yaml(path)
    check_keys(data, {f.name for f in fields(FaultSpec)}, "", path)
    if "delay_ticks" in data:
        ticks = data["delay_ticks"]
        data["delay_ticks"] = tuple(ticks) if isinstance(ticks, list) else (ticks, ticks)
        if isinstance(ticks, str):  # the flag's N-M, written in the file
            try:
                lo, _, hi = ticks.partition("-")
                data["delay_ticks"] = (int(lo), int(hi or lo))
            except ValueError:
                pass  # refused, with the value, by FaultSpec
    try:
        return FaultSpec(**data)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{path}: {str(exc).removeprefix('--faults ')}") from None
