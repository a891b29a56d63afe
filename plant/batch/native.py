"""Compiled C kernels for batches, built with the machine's C compiler and loaded by ctypes.

:func:`load_library` compiles one C file (``-std=c99 -O2 -ffp-contract=off``, no fast
math: the C must round as Python does) into a shared library cached by the content hash of
its folder's C files and the flags, under ``build/native/<hash>/`` of the checkout (gitignored) or
``~/.cache/stabilizer-hil/native/`` for an installed package (``STABILIZER_NATIVE_BUILD``
overrides the folder). Processes that build the same library at once each write their own
file and rename it into place, so a pool of workers needs no lock.

:class:`NativePlantStep` is plant/batch/c/batch_plant.c, the C copy of
:meth:`plant.Plant.step` that :class:`plant.batch.BatchPlant` runs with ``kernel="c"``, in
one of two builds of the same source (plant/batch/c/lanes.h): ``lanes=4``, four plants per
AVX2 vector with glibc's vector math (libmvec), where the CPU has AVX2 and libmvec links;
``lanes=1``, one plant at a time on the C library's functions, bit-identical to the scalar
plant on this machine (Python's math calls the same libm).

Why C: at 1000 plants a numpy tick is ~45 array operations per RK4 stage, each ~0.8 µs of
which most is numpy's per-call overhead; the C loop does the same arithmetic per plant
without it (BENCHMARKS.md, "batched closed loop", kernel c vs numpy).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from plant.dynamics import Coefficients, Flags

__all__ = ["CFLAGS", "NativePlantStep", "NativeUnavailable", "best_lanes", "build_root",
           "cpu_has_avx2", "find_compiler", "load_library", "native_available"]

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-ffp-contract=off",
          "-fPIC", "-shared")
C_DIR = Path(__file__).resolve().parent / "c"


class NativeUnavailable(RuntimeError):
    """The C kernel cannot be built or loaded here (one line saying why)."""


def find_compiler() -> str | None:
    """$CC, else gcc, else cc; None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name.split()[0]):
            return name
    return None


def build_root() -> Path:
    env = os.environ.get("STABILIZER_NATIVE_BUILD")
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[2]
    if (repo / "pyproject.toml").is_file() and os.access(repo, os.W_OK):
        return repo / "build" / "native"
    return Path.home() / ".cache" / "stabilizer-hil" / "native"


@cache
def load_library(source: Path, extra: tuple[str, ...] = (), libs: tuple[str, ...] = ()
                 ) -> ctypes.CDLL:
    """``source`` compiled (once per content, compiler and flags) and loaded; ``extra`` are
    more compiler flags, ``libs`` more libraries (``-lNAME``)."""
    cc = find_compiler()
    if cc is None:
        raise NativeUnavailable("no C compiler (gcc or cc, or set CC) for the C batch kernel; "
                                "install one, e.g. apt-get install gcc, or use kernel numpy")
    source = Path(source)
    text = b"".join(f.read_bytes() for f in sorted(source.parent.glob("*.[ch]")))
    key = hashlib.sha256(text + repr((cc, CFLAGS, extra, libs)).encode()).hexdigest()[:16]
    lib = build_root() / key / (source.stem + ".so")
    if not lib.is_file():
        lib.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=lib.parent)
        os.close(fd)
        argv = [*cc.split(), *CFLAGS, *extra, str(source), "-o", tmp, *libs, "-lm"]
        p = subprocess.run(argv, capture_output=True, text=True)
        if p.returncode != 0:
            os.unlink(tmp)
            first = (p.stderr.strip().splitlines() or ["(no output)"])[0]
            raise NativeUnavailable(f"{cc} failed building {Path(source).name}: {first}")
        os.replace(tmp, lib)
    try:
        return ctypes.CDLL(str(lib))
    except OSError as exc:  # pragma: no cover - a broken file system or loader
        raise NativeUnavailable(f"cannot load {lib}: {exc}") from None


def native_available() -> bool:
    """Whether the C plant kernel builds and loads here."""
    try:
        _plant_fn(1)
    except NativeUnavailable:
        return False
    return True


def cpu_has_avx2() -> bool:
    """Whether this CPU reports AVX2 (Linux: /proc/cpuinfo's flags)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return any(line.startswith("flags") and " avx2" in line for line in text.splitlines())


@cache
def best_lanes() -> int:
    """4 where the vector build runs here (AVX2 and libmvec), else 1."""
    if cpu_has_avx2():
        try:
            _plant_fn(4)
            return 4
        except NativeUnavailable:
            pass
    return 1


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


@cache
def _plant_fn(lanes: int) -> Any:
    if lanes not in (1, 4):
        raise ValueError(f"lanes must be 1 or 4, got {lanes!r}")
    extra, libs = (("-DLANES=4", "-mavx2"), ("-lmvec",)) if lanes == 4 else ((), ())
    lib = load_library(C_DIR / "batch_plant.c", extra, libs)
    if lib.batch_plant_lanes() != lanes:  # pragma: no cover - a stale or foreign build
        raise NativeUnavailable(f"{lib._name} is not the {lanes}-lane build")
    fn = lib.batch_plant_step
    P = ctypes.c_void_p
    L = ctypes.c_long
    fn.argtypes = [L, ctypes.c_int, ctypes.c_int, ctypes.c_double, P, P, P, P, P, P, P, P, P,
                   L, L, P, P, P, P, P, P, P]
    fn.restype = None
    return fn


# the rows of batch_plant.c's A block
ACTUATOR_ROWS = ("tmax1", "tmax2", "fmax2", "d1h", "d1f", "d2h", "d2f", "el_min", "el_max")


class NativePlantStep:
    """plant/batch/c/batch_plant.c for one batch: its coefficient blocks, and :meth:`step`.

    Parameters
    ----------
    k : Coefficients of every plant, each field an (N,) array
    fl : the batch's model structure
    actuator : the rows of :data:`ACTUATOR_ROWS`, each a float or an (N,) array
    lanes : 1, 4, or None for :func:`best_lanes`
    """

    def __init__(self, k: Coefficients, fl: Flags, actuator: dict[str, Any],
                 lanes: int | None = None) -> None:
        self.lanes = best_lanes() if lanes is None else lanes
        self._fn = _plant_fn(self.lanes)
        self.n = n = int(np.asarray(k.m11_0).size)
        self.flags = fl
        self.m = 3 if fl.backlash else 2
        self._K = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(c, float), (n,))
                                                 for c in k]))
        self._A = np.ascontiguousarray(np.stack([
            np.broadcast_to(np.asarray(actuator[name], float), (n,)) for name in ACTUATOR_ROWS]))
        if self._K.shape != (len(k), n):
            raise ValueError(f"coefficients of {n} plants expected, got {self._K.shape}")

    def step(self, h: float, Y0: np.ndarray, tm1: np.ndarray, tm2: np.ndarray,
             cmd: np.ndarray, H0: Any, Hh: Any, Hf: Any, stop0: np.ndarray,
             counters: tuple[np.ndarray, np.ndarray, np.ndarray],
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One tick: (Y1, out, flags), fresh arrays. ``out`` rows: tm1, tm2 at t + h, the
        applied torques τ1, τ2 at the new state; ``flags`` rows (bool): saturated az,
        saturated el, at an end stop. ``counters`` (saturations az, el, end-stop hits;
        int64) are added to in place. ``H*`` are (7, N) arrays or 7 floats (one hull)."""
        n, rows = self.n, 2 * self.m
        Hs = [np.ascontiguousarray(H, dtype=float) for H in (H0, Hh, Hf)]
        shared = Hs[0].ndim == 1
        if any((H.shape != (7,)) if shared else (H.shape != (7, n)) for H in Hs):
            raise ValueError("hull inputs must all be 7 floats or all (7, N) arrays")
        Y1 = np.empty((rows, n))
        out = np.empty((4, n))
        flags = np.empty((3, n), dtype=bool)
        for a, dt in ((Y0, float), (tm1, float), (tm2, float), (cmd, float), (stop0, bool)):
            if a.dtype != dt or not a.flags.c_contiguous:
                raise ValueError("C kernel inputs must be C-contiguous float64/bool arrays")
        for c in counters:
            if c.dtype != np.int64 or c.shape != (n,):
                raise ValueError("counters must be (N,) int64 arrays")
        fl = self.flags
        self._fn(n, int(fl.backlash), int(fl.linkage), h, _ptr(self._K), _ptr(self._A),
                 _ptr(Y0), _ptr(tm1), _ptr(tm2), _ptr(cmd), _ptr(Hs[0]), _ptr(Hs[1]),
                 _ptr(Hs[2]), 1 if shared else n, 0 if shared else 1, _ptr(stop0), _ptr(Y1),
                 _ptr(out), _ptr(flags), *(_ptr(c) for c in counters))
        return Y1, out, flags
