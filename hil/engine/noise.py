"""The gyro noise of plant.Plant for N runs: the very numbers a scalar Plant draws.

:class:`plant.batch.BatchPlant` draws its gyro noise from one numpy generator for the whole
batch, so a run's noise would depend on which runs share its batch (and it is not the
scalar Plant's sequence). A sweep needs neither: a case must give the same result in any
chunk, on any worker, and equal the scalar reference. So the batched loop hands BatchPlant
noise-free gyros and adds this noise itself, per run, from that run's own stream.

The stream is :meth:`plant.Plant._draw_noise`'s: ``random.Random(f"{sensors.seed}:{seed}")``
and two ``gauss`` calls per tick (azimuth first, an axis with zero noise makes no call).
CPython's ``random`` is MT19937 seeded by ``init_by_array`` with the key ``str`` + its
SHA-512 as one big integer, ``random()`` is the 53-bit ``genrand_res53`` and ``gauss`` is
Box-Muller on two ``random()`` with the second value of each pair kept for the next call;
numpy's legacy :class:`numpy.random.RandomState` has the same generator, the same
``init_by_array`` and the same 53-bit doubles, so the uniforms are bit-identical and the
normals differ from ``math``'s by the last bit of ``cos``/``sin``/``log`` at most
(tests/engine/test_loop.py compares them with a scalar Plant's).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from plant.batch import native
from plant.params import PlantParams

__all__ = ["GyroNoise", "box_muller", "python_random_state"]

TWOPI = 2.0 * math.pi


def box_muller(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """random.gauss's two normals of each pair (u1, u2) of the rows of ``u`` (runs × 2P):
    (cos-values, sin-values), each runs × P. In C (c/gauss.c, libmvec's log/sin/cos on
    four pairs at a time where it builds; ~5× faster than numpy on these blocks) or in
    numpy; the two agree to a few ulp."""
    fn = _gauss_fn()
    if fn is None:
        g2rad = np.subtract(1.0, u[:, 1::2])
        np.log(g2rad, out=g2rad)
        g2rad *= -2.0
        np.sqrt(g2rad, out=g2rad)
        x2pi = u[:, 0::2] * TWOPI
        first = np.cos(x2pi)
        first *= g2rad
        second = np.sin(x2pi, out=x2pi)
        second *= g2rad
        return first, second
    u = np.ascontiguousarray(u, dtype=float)
    first = np.empty((u.shape[0], u.shape[1] // 2))
    second = np.empty_like(first)
    fn(first.size, native.ptr(u), native.ptr(first), native.ptr(second))
    return first, second


@cache
def _gauss_fn() -> Any:
    """c/gauss.c's gauss_pairs, or None where it does not build (numpy then)."""
    try:
        lib = native.load_lanes(Path(__file__).resolve().parent / "c" / "gauss.c",
                                native.best_lanes())
    except native.NativeUnavailable:
        return None
    fn = lib.gauss_pairs
    fn.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = None
    return fn


def python_random_state(key: str) -> np.random.RandomState:
    """A RandomState whose ``random_sample`` equals ``random.Random(key).random()``."""
    a = key.encode()
    big = int.from_bytes(a + hashlib.sha512(a).digest(), "big")
    words = []
    while big:
        words.append(big & 0xFFFFFFFF)
        big >>= 32
    return np.random.RandomState(np.array(words or [0], dtype=np.uint32))


class GyroNoise:
    """Per-run gyro noise (bias + white noise, rad/s) of N runs, in blocks of ticks.

    Parameters
    ----------
    params : one PlantParams per run (their ``sensors``: bias, noise std, seed)
    seeds : the runs' plant seeds (``plant.Plant(seed=...)``)
    block_ticks : ticks drawn at once (even; memory 16·N·block_ticks bytes)
    """

    def __init__(self, params: Sequence[PlantParams], seeds: Sequence[int],
                 block_ticks: int = 512) -> None:
        if len(params) != len(seeds):
            raise ValueError(f"{len(params)} parameter sets for {len(seeds)} seeds")
        self.n = len(params)
        self.block_ticks = block_ticks + block_ticks % 2
        s = [p.sensors for p in params]
        self._bias = (np.array([x.az.gyro_bias_rad_s for x in s]),
                      np.array([x.el.gyro_bias_rad_s for x in s]))
        self._std = (np.array([x.az.gyro_noise_std_rad_s for x in s]),
                     np.array([x.el.gyro_noise_std_rad_s for x in s]))
        self._calls = (self._std[0] > 0).astype(int) + (self._std[1] > 0)
        self._states = [python_random_state(f"{x.seed}:{seed}") if c else None
                        for x, seed, c in zip(s, seeds, self._calls, strict=True)]
        self.tick = 0
        self._fill()

    def _fill(self) -> None:
        """Draw the next block: ``self.az[:, j]``, ``self.el[:, j]`` are tick
        ``tick0 + j``'s (runs × ticks: each run's stream stays contiguous, no transpose)."""
        B, N = self.block_ticks, self.n
        z: list[np.ndarray | None] = [None, None]
        for calls in (1, 2):
            runs = np.flatnonzero(self._calls == calls)
            if runs.size == 0:
                continue
            pairs = calls * B // 2
            u = np.empty((runs.size, 2 * pairs))
            for row, i in enumerate(runs):
                u[row] = self._states[i].random_sample(2 * pairs)  # type: ignore[union-attr]
            first, second = box_muller(u)
            if calls == 1:  # one call a tick: the stream cos, sin, cos, ... feeds one axis
                stream = np.empty((runs.size, B))
                stream[:, 0::2], stream[:, 1::2] = first, second
                on_az = self._std[0][runs] > 0
                parts = ((runs[on_az], stream[on_az]), (runs[~on_az], stream[~on_az]))
            else:  # azimuth takes the first call of each tick, elevation the second
                parts = ((runs, first), (runs, second))
            for ax, (who, values) in enumerate(parts):
                if who.size == N:
                    z[ax] = values
                    continue
                if z[ax] is None:
                    z[ax] = np.zeros((N, B))
                z[ax][who] = values  # type: ignore[index]
        self.tick0 = self.tick
        # Plant: b + (0.0 + z·σ); the 0.0 + changes at most the sign of a zero
        out = []
        for ax in (0, 1):
            v = z[ax] if z[ax] is not None else np.zeros((N, B))
            v *= self._std[ax][:, None]  # type: ignore[operator]
            v += self._bias[ax][:, None]  # type: ignore[operator]
            out.append(v)
        self.az, self.el = out

    def at(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        """The noise (az, el) of tick ``tick`` of every run; ticks must come in order."""
        j = tick - self.tick0
        if j >= self.block_ticks:
            self.tick = tick
            self._fill()
            j = 0
        return self.az[:, j], self.el[:, j]
