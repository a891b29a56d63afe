"""Compiled C kernels for batches, built with the machine's C compiler and loaded by ctypes.

:func:`load_library` compiles one C file (``-std=c99 -O2 -ffp-contract=off``, no fast
math: the C must round as Python does) into a shared library cached by the content hash of
its folder's C files and the flags, under ``build/native/<hash>/`` of the checkout (gitignored) or
``~/.cache/stabilizer-hil/native/`` for an installed package (``STABILIZER_NATIVE_BUILD``
overrides the folder). Processes that build the same library at once each write their own
file and rename it into place, so a pool of workers needs no lock. :func:`compile_c` is the
tree's one C builder: these kernels and the DSP kit (hil/dspkit/build.py) compile through it.

:class:`NativePlantStep` is plant/batch/c/batch_plant.c, the C copy of
:meth:`plant.Plant.step` that :class:`plant.batch.BatchPlant` runs with ``kernel="c"``, in
one of the builds of the same source (plant/batch/c/lanes.h): ``lanes=8`` or ``4``, eight
(AVX-512) or four (AVX2) plants per vector with glibc's vector math (libmvec), where the
CPU has it and libmvec links; ``lanes=1``, one plant at a time on the C library's
functions, bit-identical to the scalar plant on this machine (Python's math calls the same
libm). The vector builds differ from it by a few ulp per call, and from each other: runs
that must agree to the bit (a campaign and its resume) should run on one kind of CPU.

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
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from plant.dynamics import Coefficients, Flags

__all__ = ["BUILDS", "CFLAGS", "NativePlantStep", "NativeUnavailable", "best_lanes",
           "build_dir", "build_root", "compile_c", "cpu_flags", "describe", "find_compiler",
           "load_lanes",
           "load_library", "native_available", "ptr", "unavailable_reason"]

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


def build_dir(name: str, env_var: str) -> Path:
    """Where builds called ``name`` are cached: $env_var, else build/<name>/ of a writable
    checkout (gitignored), else ~/.cache/stabilizer-hil/<name>/ (an installed package)."""
    env = os.environ.get(env_var)
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[2]
    if (repo / "pyproject.toml").is_file() and os.access(repo, os.W_OK):
        return repo / "build" / name
    return Path.home() / ".cache" / "stabilizer-hil" / name


def build_root() -> Path:
    """The C batch kernels' build cache (STABILIZER_NATIVE_BUILD overrides it)."""
    return build_dir("native", "STABILIZER_NATIVE_BUILD")


@cache
def load_library(source: Path, extra: tuple[str, ...] = (), libs: tuple[str, ...] = (),
                 includes: tuple[Path, ...] = ()) -> ctypes.CDLL:
    """``source`` compiled (once per content, compiler and flags) and loaded; ``extra`` are
    more compiler flags, ``libs`` more libraries (``-lNAME``), ``includes`` more header
    folders (their headers are part of the content hash)."""
    cc = find_compiler()
    if cc is None:
        raise NativeUnavailable("no C compiler (gcc or cc, or set CC) for the C batch kernel; "
                                "install one, e.g. apt-get install gcc, or use kernel numpy")
    source = Path(source)
    dirs = (source.parent, *(Path(d) for d in includes))
    text = b"".join(f.read_bytes() for d in dirs for f in sorted(d.glob("*.[ch]")))
    flags = (*CFLAGS, *extra, *(f"-I{d}" for d in includes))
    key = hashlib.sha256(text + repr((cc, flags, libs)).encode()).hexdigest()[:16]
    lib = build_root() / key / (source.stem + ".so")
    if not lib.is_file():
        lib.parent.mkdir(parents=True, exist_ok=True)
        err = compile_c(cc, flags, (source,), lib, libs)
        if err is not None:
            lines = err.splitlines() or ["(no output)"]
            first = next((ln for ln in lines if "error" in ln), lines[0])
            raise NativeUnavailable(f"{cc} failed building {Path(source).name}: {first}")
    try:
        return ctypes.CDLL(str(lib))
    except OSError as exc:  # pragma: no cover - a broken file system or loader
        raise NativeUnavailable(f"cannot load {lib}: {exc}") from None


def compile_c(cc: str, flags: Sequence[str], sources: Sequence[Path | str], out: Path,
              libs: Sequence[str] = ()) -> str | None:
    """The one builder of the tree's C: ``sources`` compiled and linked by ``cc`` with
    ``flags`` into ``out`` (with ``libs`` and -lm); None, or the compiler's messages when
    it failed. Every C part goes through here: the plant kernel and the gyro noise
    (:func:`load_library`) and the DSP kit (hil.dspkit.build), each with its own flags.
    ``out`` is written beside and renamed into place: a process that loads or runs it
    meanwhile sees the old file or the new one, never half, and two processes building
    one file at once need no lock."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    argv = [*cc.split(), *flags, *(str(s) for s in sources), "-o", str(tmp), *libs, "-lm"]
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        tmp.unlink(missing_ok=True)
        return p.stderr.strip()
    os.replace(tmp, out)
    return None


def unavailable_reason() -> str | None:
    """Why the C plant kernel does not build or load here (one line), None when it does."""
    try:
        _plant_fn(1)
    except NativeUnavailable as exc:
        return str(exc)
    return None


def native_available() -> bool:
    """Whether the C plant kernel builds and loads here."""
    return unavailable_reason() is None


def describe() -> str:
    """What ``kernel="auto"`` runs here, in words: "c, 8 lanes", or "numpy (why)"."""
    why = unavailable_reason()
    if why is not None:
        return f"numpy ({why})"
    lanes = best_lanes()
    return f"c, {lanes} lane{'s' if lanes > 1 else ''}"


def cpu_flags() -> frozenset[str]:
    """This CPU's feature flags (Linux: /proc/cpuinfo), empty where unknown."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return frozenset()


#: lanes -> (CPU flag it needs, compiler flags, libraries)
BUILDS = {1: (None, (), ()), 4: ("avx2", ("-DLANES=4", "-mavx2"), ("-lmvec",)),
          8: ("avx512f", ("-DLANES=8", "-mavx512f"), ("-lmvec",))}


@cache
def best_lanes() -> int:
    """The widest build that runs here: 8 (AVX-512), 4 (AVX2), both on glibc's libmvec,
    else 1. ``STABILIZER_NATIVE_LANES`` (1, 4 or 8) caps it."""
    cap = int(os.environ.get("STABILIZER_NATIVE_LANES", "8"))
    flags = cpu_flags()
    for lanes in (8, 4):
        if lanes <= cap and BUILDS[lanes][0] in flags:
            try:
                _plant_fn(lanes)
                return lanes
            except NativeUnavailable:
                pass
    return 1


def load_lanes(source: Path, lanes: int, includes: tuple[Path, ...] = ()) -> ctypes.CDLL:
    """``source`` built on plant/batch/c/lanes.h with ``lanes`` runs per vector (1, 4, 8)."""
    if lanes not in BUILDS:
        raise ValueError(f"lanes must be 1, 4 or 8, got {lanes!r}")
    _, extra, libs = BUILDS[lanes]
    return load_library(Path(source), extra, libs, (C_DIR, *includes))


def ptr(a: np.ndarray) -> int:
    """The address of ``a``'s data, for a ctypes call."""
    return a.ctypes.data


@cache
def _plant_fn(lanes: int) -> Any:
    lib = load_lanes(C_DIR / "batch_plant.c", lanes)
    if lib.batch_plant_lanes() != lanes:  # pragma: no cover - a stale or foreign build
        raise NativeUnavailable(f"{lib._name} is not the {lanes}-lane build")
    fn = lib.batch_plant_step
    P = ctypes.c_void_p
    L = ctypes.c_long
    fn.argtypes = [L, ctypes.c_int, ctypes.c_int, ctypes.c_double, P, P, P, P, P, P, P, P, P,
                   L, L, P, P, P, P, P, P, P]
    fn.restype = None
    lerp = lib.hull_lerp
    lerp.argtypes = [L, P, P, ctypes.c_double, P]
    lerp.restype = None
    return fn, lerp


# the rows of batch_plant.c's A block
ACTUATOR_ROWS = ("tmax1", "tmax2", "fmax2", "d1h", "d1f", "d2h", "d2f", "el_min", "el_max",
                 "lsb1", "lsb2")
#: the rows of a state block after the 2m state rows (see NativePlantStep)
OUT_ROWS = ("tm1", "tm2", "tau1", "tau2", "meas_q1", "meas_q2", "meas_w1", "meas_w2")


class NativePlantStep:
    """plant/batch/c/batch_plant.c for one batch: its coefficient blocks, and :meth:`step`.

    The state lives in one float block per tick, ``S`` (rows: the 2m state rows q1, q2,
    [qm], q̇1, q̇2, [q̇m], then :data:`OUT_ROWS`: the lagged motor torques, the applied
    joint torques and the noise-free measurement of the state), and one bool block ``F``
    (saturated az, saturated el, at an end stop); each :meth:`step` returns fresh ones (the
    old ones may be held by a caller). The counters (saturations az, el, end-stop hits) are
    one (3, N) int64 block added to in place.

    Parameters
    ----------
    k : Coefficients of every plant, each field an (N,) array
    fl : the batch's model structure
    actuator : the rows of :data:`ACTUATOR_ROWS`, each a float or an (N,) array
    lanes : 1, 4, 8, or None for :func:`best_lanes`
    """

    def __init__(self, k: Coefficients, fl: Flags, actuator: dict[str, Any],
                 lanes: int | None = None) -> None:
        self.lanes = best_lanes() if lanes is None else lanes
        self._fn, self._lerp = _plant_fn(self.lanes)
        self.n = n = int(np.asarray(k.m11_0).size)
        self.flags = fl
        self.m = 3 if fl.backlash else 2
        self.rows = 2 * self.m
        self._K = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(c, float), (n,))
                                                 for c in k]))
        self._A = np.ascontiguousarray(np.stack([
            np.broadcast_to(np.asarray(actuator[name], float), (n,)) for name in ACTUATOR_ROWS]))
        if self._K.shape != (len(k), n):
            raise ValueError(f"coefficients of {n} plants expected, got {self._K.shape}")
        self._consts = (n, int(fl.backlash), int(fl.linkage))
        self._aK, self._aA = ptr(self._K), ptr(self._A)
        self._last: tuple[Any, ...] = (None, 0, None, 0, None, 0)  # S, F, Hf and addresses
        self._hull_samples: np.ndarray | None = None
        self._hull_addr = 0

    def blocks(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The first (S, F) blocks, at state ``Y`` (rows × N) with zero motor torques, and
        a zero (3, N) counters block; the counters block is the one :meth:`step` adds to."""
        n, rows = self.n, self.rows
        if Y.shape != (rows, n):
            raise ValueError(f"state of shape {(rows, n)} expected, got {Y.shape}")
        S = np.zeros((rows + len(OUT_ROWS), n))
        S[:rows] = Y
        counters = np.zeros((3, n), dtype=np.int64)
        self._counters = counters
        self._aC = ptr(counters)
        return S, np.zeros((3, n), dtype=bool), counters

    def hull_at(self, hull: Any, t_s: float) -> np.ndarray:
        """``hull.at(t_s)`` of a :class:`plant.batch.HullMotionBatch` (the same numbers:
        the same interpolation, the operations in its order), without numpy's per-call
        cost."""
        i, f = hull.index(t_s)
        S = hull.samples
        if f == 0.0:
            return S[i]
        if S is not self._hull_samples:
            self._hull_samples, self._hull_addr = S, ptr(S)
        m = S.shape[1] * S.shape[2]
        out = np.empty(S.shape[1:])
        a = self._hull_addr + 8 * m * i
        self._lerp(m, a, a + 8 * m, f, ptr(out))
        return out

    def step(self, h: float, S0: np.ndarray, F0: np.ndarray, cmd: np.ndarray, H0: np.ndarray,
             Hh: np.ndarray, Hf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One tick from (S0, F0), the blocks of :meth:`blocks` or of the last step: the new
        (S, F). ``cmd`` is the (2, N) float block of joint torque commands; ``H*`` the hull
        inputs at t, t + h/2, t + h, all (7, N) float arrays or all (7,) (one hull)."""
        n, rows = self.n, self.rows
        lS, aS, lF, aF, lH, aH = self._last
        aS0 = aS if S0 is lS else ptr(S0)
        aF0 = aF if F0 is lF else ptr(F0)
        aH0 = aH if H0 is lH else ptr(H0)
        S1 = np.empty((rows + len(OUT_ROWS), n))
        F1 = np.empty((3, n), dtype=bool)
        aS1, aF1, aHf = ptr(S1), ptr(F1), ptr(Hf)
        row = 8 * n
        shared = Hf.ndim == 1
        aC = self._aC
        self._fn(*self._consts, h, self._aK, self._aA, aS0, aS0 + rows * row,
                 aS0 + (rows + 1) * row, ptr(cmd), aH0, ptr(Hh), aHf, 1 if shared else n,
                 0 if shared else 1, aF0 + 2 * n, aS1, aS1 + rows * row, aF1, aC, aC + row,
                 aC + 2 * row)
        self._last = (S1, aS1, F1, aF1, Hf, aHf)
        return S1, F1
