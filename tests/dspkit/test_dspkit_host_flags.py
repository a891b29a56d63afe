"""The host's double build is made for this CPU, and its cache knows which CPU that was.

The double build (hil sim --dsp-impl c, the batched engine, stabilizer-dsp) is compiled
with -mavx2 where the CPU has it; a build made on one kind of CPU must not be loaded on
another (the sessions' CPU kind changes on one checkout), so the cache folder carries the
kind. The firmware's float build never gets the host's flags.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.dspkit import build
from hil.run.factory import nominal_model
from plant.batch import native


@pytest.mark.parametrize(("flags", "kind"), [(frozenset({"avx2", "fma"}), "avx2"),
                                             (frozenset({"sse2"}), "base")])
def test_the_build_folder_and_flags_follow_the_cpu(flags, kind, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(native, "cpu_flags", lambda: flags)
    made: list[Path] = []

    def fake_build(kit: Path, out: Path, *, sanitize: bool = True) -> build.Built:
        made.append(out)
        out.mkdir(parents=True, exist_ok=True)
        return build.Built.at(kit, out, sanitize=False)

    monkeypatch.setattr(build, "build", fake_build)
    built = build.ensure_built(nominal_model, root=tmp_path)
    assert build.cpu_key() == kind
    assert built.lib_double.parent.parent.name.endswith(f"-{kind}")
    assert ("-mavx2" in build.host_double()) == (kind == "avx2")
    assert set(build.HOST_DOUBLE) <= set(build.host_double())
    # the firmware's flags are the common ones: no host define, no vector ISA
    assert not {"-mavx2", "-DDSPKIT_HOST_SIMD", "-O3"} & set(build.CFLAGS)
    assert made == [built.lib_double.parent]


def test_a_build_for_another_cpu_is_not_reused(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[Path] = []

    def fake_build(kit: Path, out: Path, *, sanitize: bool = True) -> build.Built:
        made.append(out)
        out.mkdir(parents=True, exist_ok=True)
        return build.Built.at(kit, out, sanitize=False)

    monkeypatch.setattr(build, "build", fake_build)
    for flags in (frozenset({"avx2"}), frozenset(), frozenset({"avx2"})):
        monkeypatch.setattr(native, "cpu_flags", lambda flags=flags: flags)
        build.ensure_built(nominal_model, root=tmp_path)
    assert len(made) == 2 and made[0] != made[1]  # the third found the first's build
