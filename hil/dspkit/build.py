"""Compile the DSP kit with the machine's C compiler (gcc or cc; ``CC`` overrides).

One gcc command per target, no build system: ``libdspkit.so`` (the kit plus the host
layer, for ctypes), ``stabilizer-dsp`` (the Linux DSP on SocketCAN), ``test_dspkit`` (the C
unit tests), all with ``-std=c99 -Wall -Wextra -Werror -pedantic -O2``; the unit tests
also with ``-fsanitize=address,undefined``.

Builds are cached by the kit's content hash under ``build/dspkit/<hash>/`` of the checkout
(gitignored; ``STABILIZER_DSPKIT_BUILD`` overrides the folder), so a changed preset, DBC
or C file builds anew and an unchanged one costs nothing.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from hil.config.preset import Preset
from hil.errors import HilError
from plant.batch import native

from .kit import builtin_presets, content_hash, kit_files, write_kit
from .presets_c import NominalFactory

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
SANITIZE = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g",
            "-fno-sanitize-recover=all")
FIRMWARE = ("generated/stabilizer.c", "generated/dspkit_proto.c", "generated/dspkit_presets.c",
            "src/dspkit_node.c", "src/dspkit_units.c", "src/dspkit_control.c",
            "src/ctrl_common.c", "src/ctrl_pid.c", "src/ctrl_smc.c", "src/ctrl_smc_rbf_paper.c",
            "src/ctrl_smc_rbf.c", "src/ctrl_registry.c")
HOST = ("host/dspkit_host.c",)


class DspKitError(HilError):
    """The kit cannot be built here (no compiler, or the compiler failed)."""

    exit_code = 2


@dataclass(frozen=True)
class Built:
    """Where one build of the kit lives."""

    kit_dir: Path
    lib: Path
    exe: Path
    test: Path
    test_sanitized: Path | None


def find_compiler() -> str:
    """The C compiler: $CC, else gcc, else cc (plant.batch.native's search); one line when
    there is none."""
    cc = native.find_compiler()
    if cc is not None:
        return cc
    raise DspKitError("no C compiler found (gcc or cc, or set CC): the DSP kit is C; "
                      "install one, e.g. apt-get install gcc")


def build_root() -> Path:
    """The kit's build cache (STABILIZER_DSPKIT_BUILD overrides it)."""
    return native.build_dir("dspkit", "STABILIZER_DSPKIT_BUILD")


def _compile(cc: str, kit: Path, out: Path, sources: Sequence[str], extra: Sequence[str]) -> None:
    # written beside and renamed into place: a process that loads or runs ``out`` meanwhile
    # (the cache's fast path takes no lock) sees the old file or the new one, never half
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    argv = [*cc.split(), *CFLAGS, *extra, f"-I{kit / 'generated'}", f"-I{kit / 'src'}",
            f"-I{kit / 'host'}", *(str(kit / s) for s in sources), "-o", str(tmp), "-lm"]
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise DspKitError(f"{cc} failed building {out.name}:\n{p.stderr.strip()}")
    os.replace(tmp, out)


def build(kit: Path, out: Path, *, sanitize: bool = True) -> Built:
    """Compile the kit in ``kit`` into ``out`` (every target, in parallel)."""
    cc = find_compiler()
    out.mkdir(parents=True, exist_ok=True)
    built = Built(kit, out / "libdspkit.so", out / "stabilizer-dsp", out / "test_dspkit",
                  out / "test_dspkit-asan" if sanitize else None)
    jobs = [
        (built.lib, (*FIRMWARE, *HOST), ("-fPIC", "-shared")),
        (built.exe, (*FIRMWARE, *HOST, "host/stabilizer_dsp.c"), ()),
        (built.test, (*FIRMWARE, *HOST, "host/test_dspkit.c"), ()),
    ]
    if built.test_sanitized is not None:
        jobs.append((built.test_sanitized, (*FIRMWARE, *HOST, "host/test_dspkit.c"), SANITIZE))
    with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
        for f in [pool.submit(_compile, cc, kit, *job) for job in jobs]:
            f.result()
    return built


def ensure_built(nominal: NominalFactory, presets: Sequence[Preset] | None = None, *,
                 root: Path | None = None, sanitize: bool = False) -> Built:
    """The build of the kit for ``presets`` (default: every preset in configs/presets/),
    compiled once per content hash."""
    files = kit_files(presets if presets is not None else builtin_presets(), nominal)
    base = (root or build_root()) / content_hash(files)
    kit, out = base / "kit", base / "bin"
    built = Built(kit, out / "libdspkit.so", out / "stabilizer-dsp", out / "test_dspkit",
                  out / "test_dspkit-asan" if sanitize else None)
    stamp = out / (".built-asan" if sanitize else ".built")
    if stamp.is_file():
        return built
    with _locked(base / ".lock"):  # another process (a pytest-xdist worker) may be building
        if not stamp.is_file():
            write_kit(kit, files)
            built = build(kit, out, sanitize=sanitize)
            stamp.write_text("ok\n")
    return built


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive flock on ``path`` (created) for the block: two processes building one
    hash would rewrite each other's sources and binaries while the other compiles or loads."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the last descriptor releases the lock


__all__ = ["Built", "CFLAGS", "DspKitError", "SANITIZE", "build", "build_root",
           "ensure_built", "find_compiler"]
