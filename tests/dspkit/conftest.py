"""Fixtures of the DSP kit tests: one build of the kit (with the sanitized unit tests),
cached by content hash under build/dspkit/ (hil.dspkit.build)."""

from __future__ import annotations

import pytest

from hil.dspkit import build, native
from hil.run.factory import nominal_model


@pytest.fixture(scope="session")
def built() -> build.Built:
    try:
        build.find_compiler()
    except build.DspKitError as exc:
        pytest.skip(str(exc))
    return build.ensure_built(nominal_model, sanitize=True)


@pytest.fixture(scope="session")
def kit(built: build.Built) -> native.Native:
    return native.load(built.lib)
