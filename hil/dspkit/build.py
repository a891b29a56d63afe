"""Compile the DSP kit with the machine's C compiler (gcc or cc; ``CC`` overrides).

One gcc command per target, no build system, each source compiled two ways (dspkit_real.h):
the firmware's ``float`` and the host's ``double`` (``-DDSPKIT_REAL_DOUBLE``). Every C part
of the tree is compiled by one builder, :func:`plant.batch.native.compile_c` (the lowest
layer: plant cannot import hil): the kit here (its targets, flags and cache below), the
plant kernel plant/batch/c and the gyro noise hil/engine/c/gauss.c through
:func:`plant.batch.native.load_library` (each one file, cached by content and flags under
``build/native/``). The batched engine's laws are the kit's: nothing else in the tree
compiles a controller. The firmware's sources are the node's (:data:`NODE`) and every
``src/ctrl_*.c`` of the kit (:func:`firmware`): a new law's file is compiled for being there,
and generated/dspkit_laws.c (hil/dspkit/laws_c.py) lists it from the registry.

- ``libdspkit.so`` (float) and ``libdspkit_double.so`` (double): the kit plus the host
  layer, loaded by hil.dspkit.native; ``hil sim`` / ``hil loop --dsp-impl c`` and the
  batched engine (hil/engine/kit_law.py: N contexts per call) run the double build, the
  float one is what the tests hold against the firmware's tolerances;
- ``stabilizer-dsp`` (the Linux DSP on SocketCAN), the double build: it is the host's
  program in the loop, the same code as the in-process ``hil loop --dsp-impl c`` (the VM
  test holds the two equal to 1e-9 rad); the firmware's float is what ``hil dsp-kit DIR``
  exports and what the float library is tested for (tests/dspkit);
- ``test_dspkit`` (the C unit tests, float) and ``test_dspkit_double``,

and beside each library its bindings' source (``<lib>.cdef.h``: the headers preprocessed as
that library was compiled, for hil.dspkit.native's cffi), all with ``-std=c99 -Wall -Wextra
-Werror -pedantic -O2 -ffp-contract=off`` (no contraction
into FMA: the double build must round as Python does); the unit tests also with
``-fsanitize=address,undefined``. The host's double builds (library, stabilizer-dsp, its
unit tests; never the firmware's float) are made for speed, the batched engine's law being
most of a campaign: ``-O3``, ``-mavx2`` where the CPU has it, and the RBF nodes' exps as
glibc's vector exp (``-DDSPKIT_HOST_SIMD -fopenmp-simd``: dspkit_real.h DSPKIT_SIMD_LOOP;
within 4 ulp of libm's, the only departure from Python's rounding, far inside the 1e-6 rad
bound of tests/dspkit/test_dspkit_host_double.py).

Builds are cached by the kit's content hash and the CPU kind (:func:`cpu_key`) under
``build/dspkit/<hash>-<cpu>/`` of the checkout (gitignored; ``STABILIZER_DSPKIT_BUILD``
overrides the folder), so a changed preset, DBC or C file, or a session on a CPU of
another kind, builds anew and an unchanged one costs nothing.
"""

from __future__ import annotations

import fcntl
import os
import re
import subprocess
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from hil.config.preset import Preset
from hil.errors import HilError
from plant.batch import native

from .kit import builtin_presets, content_hash, kit_files, write_kit
from .native import cdef_path
from .presets_c import NominalFactory

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-ffp-contract=off")
DOUBLE = ("-DDSPKIT_REAL_DOUBLE",)
#: the host's double build (never the firmware's): DOUBLE at -O3 with the vectorised node
#: loops (dspkit_real.h DSPKIT_SIMD_LOOP: libmvec's exp there; every other operation rounds
#: as without, -ffp-contract=off stays), for AVX2 where the CPU has it (host_double)
HOST_DOUBLE = (*DOUBLE, "-DDSPKIT_HOST_SIMD", "-fopenmp-simd", "-O3")
AVX2 = ("-mavx2",)


def host_double() -> tuple[str, ...]:
    """The host double build's flags on this CPU (with AVX2 if it has it: the build cache
    is keyed by that, :func:`cpu_key`)."""
    return (*HOST_DOUBLE, *AVX2) if cpu_key() == "avx2" else HOST_DOUBLE


def cpu_key() -> str:
    """What of this CPU the host build is compiled for: "avx2" or "base" (the CPU kind
    changes between sessions on one checkout; a build for another is not reused)."""
    return "avx2" if "avx2" in native.cpu_flags() else "base"
SANITIZE = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g",
            "-fno-sanitize-recover=all")
#: the firmware's sources besides the controllers' (every src/ctrl_*.c: :func:`firmware`)
NODE = ("generated/stabilizer.c", "generated/dspkit_proto.c", "generated/dspkit_presets.c",
        "generated/dspkit_laws.c", "src/dspkit_node.c", "src/dspkit_units.c",
        "src/dspkit_control.c")
_CTRL = re.compile(r"src/ctrl_\w+\.c")
HOST = ("host/dspkit_host.c", "host/dspkit_sim.c", "host/dspkit_batch.c")


def firmware(names: Iterable[str]) -> tuple[str, ...]:
    """The firmware's sources of a kit holding the files ``names`` (paths relative to the
    kit): :data:`NODE` and every ``src/ctrl_*.c`` (a new law's file is compiled for being
    there; generated/dspkit_laws.c lists it)."""
    return (*NODE, *sorted(n for n in names if _CTRL.fullmatch(n)))


def _kit_names(kit: Path) -> list[str]:
    return [p.relative_to(kit).as_posix() for p in kit.rglob("*.c")]


class DspKitError(HilError):
    """The kit cannot be built here (no compiler, or the compiler failed)."""

    exit_code = 2


@dataclass(frozen=True)
class Built:
    """Where one build of the kit lives."""

    kit_dir: Path
    lib: Path  # float, the firmware's arithmetic
    exe: Path
    test: Path
    test_sanitized: Path | None
    lib_double: Path  # double, the host's
    test_double: Path

    @staticmethod
    def at(kit_dir: Path, out: Path, sanitize: bool) -> Built:
        return Built(kit_dir, out / "libdspkit.so", out / "stabilizer-dsp", out / "test_dspkit",
                     out / "test_dspkit-asan" if sanitize else None,
                     out / "libdspkit_double.so", out / "test_dspkit_double")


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
    # plant.batch.native.compile_c writes beside and renames into place: a process that
    # loads or runs ``out`` meanwhile (the cache's fast path takes no lock) sees the old
    # file or the new one, never half
    flags = (*CFLAGS, *extra, f"-I{kit / 'generated'}", f"-I{kit / 'src'}", f"-I{kit / 'host'}")
    err = native.compile_c(cc, flags, [kit / s for s in sources], out)
    if err is not None:
        raise DspKitError(f"{cc} failed building {out.name}:\n{err}")


#: the C library headers the kit's headers include; empty for the preprocessing of the cdef
#: (cffi knows their types: uint32_t, size_t, bool)
_LIBC = ("stdint.h", "stdbool.h", "stddef.h")
_INT_DEFINE = re.compile(r"#define (DSPKIT_\w+) (0[xX][0-9A-Fa-f]+|\d+)[uUlL]*$")


def cdef_text(preprocessed: str) -> str:
    """A cdef for cffi from ``gcc -E -P -dD`` output: the declarations, and the DSPKIT_*
    integer macros (the others, float and function-like, are dropped)."""
    out = []
    for line in preprocessed.splitlines():
        if line.startswith("#"):
            m = _INT_DEFINE.match(line.strip())
            if m:
                out.append(f"#define {m.group(1)} {m.group(2)}")
        elif line.strip():
            out.append(line)
    return "\n".join(out) + "\n"


def _cdef(cc: str, kit: Path, out: Path, extra: Sequence[str]) -> None:
    """dspkit_host.h and what it includes, preprocessed as the library ``out`` was built."""
    fake = out.parent / "cdef-include"
    fake.mkdir(exist_ok=True)
    for name in _LIBC:
        (fake / name).write_text("")
    argv = [*cc.split(), "-E", "-P", "-dD", "-nostdinc", f"-I{fake}", *extra,
            f"-I{kit / 'generated'}", f"-I{kit / 'src'}", f"-I{kit / 'host'}", "-x", "c", "-"]
    p = subprocess.run(argv, input='#include "dspkit_host.h"\n', capture_output=True,
                       text=True)
    if p.returncode != 0:
        raise DspKitError(f"{cc} failed preprocessing the header for {out.name}:\n"
                          f"{p.stderr.strip()}")
    cdef_path(out).write_text(cdef_text(p.stdout), encoding="utf-8")


def _jobs(built: Built, fw: Sequence[str]
          ) -> list[tuple[Path, tuple[str, ...], tuple[str, ...]]]:
    """(target, sources, extra flags) of every target of a build; ``fw`` the firmware's
    sources (:func:`firmware`)."""
    hd = host_double()
    jobs = [
        (built.lib, (*fw, *HOST), ("-fPIC", "-shared")),
        (built.lib_double, (*fw, *HOST), ("-fPIC", "-shared", *hd)),
        (built.exe, (*fw, *HOST, "host/stabilizer_dsp.c"), hd),
        (built.test, (*fw, *HOST, "host/test_dspkit.c"), ()),
        (built.test_double, (*fw, *HOST, "host/test_dspkit.c"), hd),
    ]
    if built.test_sanitized is not None:
        jobs.append((built.test_sanitized, (*fw, *HOST, "host/test_dspkit.c"), SANITIZE))
    return jobs


def _recipe(sanitize: bool, fw: Sequence[str]) -> str:
    """What a cached build was made with (targets, sources, flags): a build made another way
    (an older recipe of this module) is made again, not reused."""
    jobs = _jobs(Built.at(Path("kit"), Path("bin"), sanitize), fw)
    return repr((CFLAGS, [(str(t), s, e) for t, s, e in jobs])) + "\n"


def build(kit: Path, out: Path, *, sanitize: bool = True) -> Built:
    """Compile the kit in ``kit`` into ``out`` (every target, in parallel)."""
    cc = find_compiler()
    out.mkdir(parents=True, exist_ok=True)
    built = Built.at(kit, out, sanitize)
    jobs = _jobs(built, firmware(_kit_names(kit)))
    with ThreadPoolExecutor(max_workers=min(len(jobs), os.cpu_count() or 1)) as pool:
        for f in [pool.submit(_compile, cc, kit, *job) for job in jobs]:
            f.result()
    _cdef(cc, kit, built.lib, ())
    _cdef(cc, kit, built.lib_double, DOUBLE)
    return built


def ensure_built(nominal: NominalFactory, presets: Sequence[Preset] | None = None, *,
                 root: Path | None = None, sanitize: bool = False,
                 sources: Path | None = None) -> Built:
    """The build of the kit for ``presets`` (default: every preset in configs/presets/),
    compiled once per content hash; ``sources``: the hand-written C (kit_files')."""
    files = kit_files(presets if presets is not None else builtin_presets(), nominal, sources)
    base = (root or build_root()) / f"{content_hash(files)}-{cpu_key()}"
    kit, out = base / "kit", base / "bin"
    built = Built.at(kit, out, sanitize)
    stamp = out / (".built-asan" if sanitize else ".built")
    recipe = _recipe(sanitize, firmware(files))
    if stamp.is_file() and stamp.read_text() == recipe:
        return built
    with _locked(base / ".lock"):  # another process (a pytest-xdist worker) may be building
        if not (stamp.is_file() and stamp.read_text() == recipe):
            write_kit(kit, files)
            built = build(kit, out, sanitize=sanitize)
            stamp.write_text(recipe)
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


__all__ = ["AVX2", "Built", "CFLAGS", "DOUBLE", "DspKitError", "HOST_DOUBLE", "NODE", "SANITIZE",
           "build", "build_root", "cpu_key", "ensure_built", "find_compiler", "firmware",
           "host_double"]
