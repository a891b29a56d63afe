"""Hull motion of N plants: one :class:`HullMotionBatch` on a common time grid, sampled per
plant at the RK4 stage times, and :func:`road_hull_motions` (``plant.road.hull_motion`` for
many seeds at once).

A shared hull (one :class:`plant.excitation.HullMotion` for all plants) is sampled by the
scalar plant's :class:`plant.plant.HullSampler`; this module is for one hull per plant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields

import numpy as np

from plant import road
from plant.excitation import HullMotion
from plant.plant import interp_index

# HullMotion's channels in its order (ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z)
CHANNELS = tuple(f.name for f in fields(HullMotion) if f.name != "t_s")


class HullMotionBatch:
    """N hull motions on one time grid, stacked: ``samples[j, c, i]`` is channel ``c``
    (the order of :class:`HullMotion`: ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z) of plant ``i`` at ``t_s[j]``.

    The (T, 7, N) layout makes one time sample of all plants a contiguous block, which is
    what :meth:`at` interpolates each RK4 stage. The per-channel attributes (``pitch_rad``
    …) are (N, T) views.
    """

    def __init__(self, t_s: np.ndarray, samples: np.ndarray) -> None:
        t = np.ascontiguousarray(t_s, dtype=float)
        s = np.ascontiguousarray(samples, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t_s must be 1-D with >= 2 samples, got shape {t.shape}")
        if s.ndim != 3 or s.shape[:2] != (t.size, 7) or s.shape[2] < 1:
            raise ValueError(f"samples must have shape (T={t.size}, 7, N>=1), got {s.shape}")
        if not np.all(np.diff(t) > 0) or not np.all(np.isfinite(s)):
            raise ValueError("t_s must be strictly increasing and the samples finite")
        t.setflags(write=False)
        s.setflags(write=False)
        self.t_s, self.samples = t, s
        self._t0 = float(t[0])
        self._inv_dt = 1.0 / self.dt_s
        self._last = t.size - 1

    @property
    def n(self) -> int:
        return self.samples.shape[2]

    def __len__(self) -> int:
        return self.n

    @property
    def dt_s(self) -> float:
        return float(self.t_s[1] - self.t_s[0])

    def __getattr__(self, name: str) -> np.ndarray:
        if name in CHANNELS:
            return self.samples[:, CHANNELS.index(name), :].T
        raise AttributeError(name)

    def index(self, t_s: float) -> tuple[int, float]:
        """Sample index i and fraction f of ``t_s`` (:func:`plant.plant.interp_index`):
        :meth:`at` is samples i and i + 1 mixed by f."""
        return interp_index(t_s, self._t0, self._inv_dt, self._last)

    def at(self, t_s: float) -> np.ndarray:
        """Hull inputs of every plant at ``t_s``, a (7, N) array (read-only or fresh):
        linear interpolation between samples, ends held, exactly as
        :meth:`plant.plant.HullSampler.at` does for one plant."""
        i, f = self.index(t_s)
        S = self.samples
        if f == 0.0:
            return S[i]
        H = np.subtract(S[i + 1], S[i])
        H *= f
        H += S[i]
        return H

    def motion(self, i: int) -> HullMotion:
        """Plant ``i``'s hull motion as a plain :class:`HullMotion` (for a scalar Plant)."""
        return HullMotion(self.t_s, *(self.samples[:, c, i] for c in range(7)))

    @classmethod
    def from_motions(cls, motions: Sequence[HullMotion]) -> HullMotionBatch:
        """Stack ``motions``; they must share start time and step. Shorter ones are padded
        with their last sample (a scalar Plant holds the last sample beyond the end too)."""
        ms = list(motions)
        if not ms:
            raise ValueError("need at least one HullMotion")
        ref = max(ms, key=lambda m: m.t_s.size)
        if ref.t_s.size < 2:
            raise ValueError("excitation needs at least two samples")
        t = ref.t_s
        out = np.empty((t.size, 7, len(ms)))
        for i, m in enumerate(ms):
            k = m.t_s.size
            if k < 2 or not np.allclose(m.t_s, t[:k], rtol=0.0, atol=1e-9 * ref.dt_s):
                raise ValueError(f"hull motion {i} is not on the time grid of the longest one "
                                 "(same start and step needed)")
            for c, name in enumerate(CHANNELS):
                col = getattr(m, name)
                out[:k, c, i] = col
                out[k:, c, i] = col[-1]
        return cls(t, out)


def road_hull_motions(road_class: str, speed_kmh: float, duration_s: float, dt_s: float,
                      seeds: Sequence[int]) -> HullMotionBatch:
    """``plant.road.hull_motion(road_class, speed_kmh, duration_s, dt_s, seed)`` for every
    seed at once, as a :class:`HullMotionBatch` (equal to the one-by-one results to
    rounding).

    Grid, amplitudes, phases and the hull model are hull_motion's own
    (:func:`plant.road.hull_grid`, :func:`~plant.road.harmonics`,
    :func:`~plant.road.track_phases`, :func:`~plant.road.hull_spectra`), kept to the in-band
    harmonics; only the synthesis differs: the in-band harmonics are evaluated at the wanted
    samples as real matrix products (T × 2K) @ (2K × 7N), in blocks of one shape
    (:func:`_synthesise`), instead of 7N inverse FFTs over the whole period, which is ~40
    times cheaper for 1 s runs (1000 seeds, 1 s at 1 kHz, 30 km/h: about 1 s).
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("need at least one seed")
    grid = road.hull_grid(road_class, speed_kmh, duration_s, dt_s)
    t = np.arange(grid.n_out) * dt_s
    if grid.speed_m_s == 0.0:
        return HullMotionBatch(t, np.zeros((grid.n_out, 7, len(seeds))))
    n_all, amp_all = road.harmonics(road_class, grid.length_m, grid.n_bins)
    band = np.flatnonzero(amp_all)  # in band: nonzero amplitude
    phase = np.empty((len(seeds), 3, band.size))
    for i, seed in enumerate(seeds):
        phase[i] = road.track_phases(seed, grid.n_bins)[:, band]
    spec = amp_all[band] * np.exp(1j * phase)  # (N, 3, K): common, left, right
    chans = np.stack(road.hull_spectra(n_all[band], spec[:, 0], spec[:, 1], spec[:, 2],
                                       grid.speed_m_s))  # (7, N, K)
    # out[j] = Σ_k Re(c_k·e^{2πi·k·j/n_points}): what hull_motion's inverse FFT gives in band
    n_points = grid.n_points
    kj = (band[:, None] * np.arange(grid.n_out)[None, :]) % n_points  # exact phase index
    ang = (2.0 * math.pi / n_points) * kj
    basis = np.concatenate([np.cos(ang), -np.sin(ang)]).T  # (T, 2K)
    coef = np.concatenate([chans.real, chans.imag], axis=2)  # (7, N, 2K)
    return HullMotionBatch(t, _synthesise(basis, coef))


#: seeds per matrix product of :func:`road_hull_motions`' synthesis (see :func:`_synthesise`)
SYNTH_SEEDS = 32


def _synthesise(basis: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """(T, 7, N) samples ``basis @ coef`` per seed, in products of one fixed shape.

    A BLAS matrix product's rounding depends on its shape: its kernels and its threads
    split rows and columns by size, and an edge row is summed another way (seen with
    OpenBLAS on AVX2: one product of 7·N columns gave a seed's samples 1 ulp apart for N = 1
    and N = 6, so a sweep case's result depended on its chunk). So every product here is
    (T, 2K) @ (2K, 7·SYNTH_SEEDS), the last one padded with zeros. That a seed's place
    among the columns of one product does not change its rounding is what was measured
    (OpenBLAS here, one or two threads, every place of 8-, 16- and 32-seed products), not
    a promise of BLAS: tests/plant/test_plant_batch.py holds a seed's road to the same bits
    in batches of several sizes and places, so a BLAS that breaks it fails there. Cost,
    measured here for 250 seeds of 10 s: the products 0.42 s in blocks of 32 against
    0.41 s in one, the whole road_hull_motions 0.72 s against 0.63 s (the block copies).
    """
    chans, n, k2 = coef.shape
    out = np.empty((basis.shape[0], chans, n))
    block = np.zeros((k2, chans, SYNTH_SEEDS))  # columns: channel-major, seed-minor
    for i0 in range(0, n, SYNTH_SEEDS):
        m = min(SYNTH_SEEDS, n - i0)
        block[:, :, :m] = coef[:, i0:i0 + m, :].transpose(2, 0, 1)
        block[:, :, m:] = 0.0
        prod = basis @ block.reshape(k2, -1)  # (T, 7·SYNTH_SEEDS)
        out[:, :, i0:i0 + m] = prod.reshape(-1, chans, SYNTH_SEEDS)[:, :, :m]
    return out
