"""The kit's build cache with two builders at once (pytest-xdist workers, two ``hil loop
--dsp-impl c`` on a cold cache): one builds, the other waits for it and builds nothing."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from hil.dspkit import build
from hil.run.factory import nominal_model


def test_a_second_builder_waits_for_the_first_and_takes_its_build(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    builders: list[str] = []
    second: dict[str, build.Built] = {}

    def ensure() -> build.Built:
        return build.ensure_built(nominal_model, root=tmp_path)

    def run_second() -> None:
        second["built"] = ensure()

    other = threading.Thread(target=run_second, name="second")

    def fake_build(kit: Path, out: Path, *, sanitize: bool = True) -> build.Built:
        builders.append(threading.current_thread().name)
        if len(builders) == 1:
            # the second builder starts while the first compiles; unlocked, it would find
            # no stamp and compile the same folder too (within this second)
            other.start()
            other.join(timeout=1.0)
        out.mkdir(parents=True, exist_ok=True)
        return build.Built.at(kit, out, sanitize=False)

    monkeypatch.setattr(build, "build", fake_build)
    first = ensure()
    other.join(timeout=60.0)
    assert not other.is_alive()
    assert builders == ["MainThread"]
    assert second["built"] == first
    assert (first.exe.parent / ".built").is_file()
