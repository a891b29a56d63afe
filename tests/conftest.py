"""Fixtures shared by more than one test folder."""

from __future__ import annotations

import pytest


@pytest.fixture
def cap_lanes(monkeypatch):
    """``cap_lanes(n)``: the C kernels' builds capped at n lanes (STABILIZER_NATIVE_LANES)
    for this test, or the test skipped where this CPU cannot run that build."""
    from plant.batch import native

    def cap(lanes: int) -> None:
        need = native.BUILDS[lanes][0]
        if need is not None and need not in native.cpu_flags():
            pytest.skip(f"this CPU has no {need}")
        monkeypatch.setenv("STABILIZER_NATIVE_LANES", str(lanes))
        native.best_lanes.cache_clear()

    yield cap
    monkeypatch.delenv("STABILIZER_NATIVE_LANES", raising=False)
    native.best_lanes.cache_clear()
