"""Test helpers: the bridge in fake time (hil.testing.faketime) and a bus that goes away."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import can

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.testing.faketime import run_fake


def run_fake_loop(
    out: Path,
    *,
    preset: str = "bench",
    scenario: scenarios.ScenarioSpec | None = None,
    duration_s: float = 1.0,
    preset_changes: dict[str, Any] | None = None,
    **kwargs: Any,
) -> tuple[dict[str, Any], Any]:
    """hil.testing.faketime.run_fake on a preset by name and a ScenarioSpec (default: a step)."""
    p = load_preset(preset)
    if preset_changes:
        p = dataclasses.replace(p, **preset_changes)
    spec = scenario or scenarios.ScenarioSpec(name="step", duration_s=duration_s)
    return run_fake(p, scenarios.build(spec, p.dt_s), out, seed=spec.seed, **kwargs)


class DyingBus(can.BusABC):
    """A bus that works until ``fail_after`` sends, then raises like a bus that went away."""

    def __init__(self, inner: can.BusABC, fail_after: int) -> None:
        self._inner = inner
        self._left = fail_after
        super().__init__(channel="dying")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._left <= 0:
            raise can.CanOperationError("Network is down [Error Code 100]")
        self._left -= 1
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._left <= 0:
            raise can.CanOperationError("Network is down [Error Code 100]")
        return self._inner.recv(timeout), False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        msg, _ = self._recv_internal(timeout)
        return msg
