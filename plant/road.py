"""ISO 8608 road profiles and a documented road → hull-motion model (docs/excitation.md).

Profiles are harmonic superpositions z(x) = Σ √(2·Gd(n_k)·Δn)·cos(2π·n_k·x + φ_k), one-sided
Gd(n) = Gd(n0)·(n/n0)^−w, n0 = 0.1 cycle/m, w = 2, φ_k uniform, n_k = k·Δn, Δn = 1/length.
They are summed with an inverse FFT. Because everything downstream is linear, the hull
motion is computed harmonic by harmonic in the frequency domain: each output is the
profile's spectrum times an exact transfer function, so rates and accelerations are the
exact derivatives of the angles and there is no filter start-up transient.

Hull model (all *estimates*, PAPER-NOTES "From road to gun"):

- two track profiles, left and right, each with the class PSD; coherence between them
  ρ(n) = exp(−n / N_COHERENCE) (long waves are common to both tracks, short ones not);
- geometric filter of the track contact length L: pitch input θg = [z̄(x + L/2) − z̄(x − L/2)]/L
  and bounce input zg = [z̄(x + L/2) + z̄(x − L/2)]/2 on the mean z̄ of the two tracks;
- suspension: base-excited second-order modes (spring and damper to the ground input),
  H(s) = (2ζω·s + ω²)/(s² + 2ζω·s + ω²): pitch 1.0 Hz, ζ 0.3; bounce 1.2 Hz, ζ 0.3;
  a_z = z̈ of the bounce mode;
- yaw: the left/right difference of the track-averaged heights, ψg = K_YAW·(z̄L − z̄R)/B with
  the track gauge B, through a low-pass second-order yaw mode (2 Hz, ζ 0.7). A bump under one
  track briefly drags that side; K_YAW sets the magnitude. The driver's steering is not
  modelled, so the yaw here is only the road-induced part.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from plant.excitation import HullMotion, write_hull_motion_csv

N0_CYCLE_M = 0.1  # ISO 8608 reference spatial frequency
WAVINESS = 2.0  # ISO 8608 w
N_MIN_CYCLE_M = 0.011  # lowest spatial frequency of the profiles (PAPER-NOTES band)
N_MAX_CYCLE_M = 2.83  # highest (PAPER-NOTES band)
# Geometric means of Gd(n0), m³ (PAPER-NOTES); class limits at ×½ and ×2.
GD_N0_M3 = {"A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6, "E": 4096e-6,
            "F": 16384e-6, "G": 65536e-6, "H": 262144e-6}

TRACK_CONTACT_M = 4.6  # track contact length L (PAPER-NOTES)  # estimate
TRACK_GAUGE_M = 2.8  # track centre distance B, MBT class  # estimate
N_COHERENCE_CYCLE_M = 0.2  # left/right coherence scale  # estimate
PITCH_HZ, PITCH_ZETA = 1.0, 0.3  # pitch mode (PAPER-NOTES)  # estimate
BOUNCE_HZ, BOUNCE_ZETA = 1.2, 0.3  # bounce mode  # estimate
YAW_HZ, YAW_ZETA = 2.0, 0.7  # yaw mode  # estimate
K_YAW = 0.3  # yaw per unit left/right height difference over B  # estimate


def gd(road_class: str, n_cycle_m: np.ndarray | float) -> np.ndarray:
    """ISO 8608 one-sided displacement PSD Gd(n) of a class (geometric mean), m³."""
    try:
        g0 = GD_N0_M3[road_class.upper()]
    except (KeyError, AttributeError):
        raise ValueError(f"road_class must be one of {', '.join(GD_N0_M3)}, "
                         f"got {road_class!r}") from None
    return g0 * (np.asarray(n_cycle_m, dtype=float) / N0_CYCLE_M) ** (-WAVINESS)


def harmonics(road_class: str, length_m: float, n_bins: int) -> tuple[np.ndarray, np.ndarray]:
    """(n_k, A_k) on bins k = 0..n_bins−1 of a profile periodic over ``length_m``: spatial
    frequency n_k = k/length (cycle/m) and amplitude A_k = √(2·Gd(n_k)·Δn) (m), zero outside
    the band [N_MIN_CYCLE_M, N_MAX_CYCLE_M] (so a nonzero amplitude marks a bin in band)."""
    dn = 1.0 / length_m
    n = np.arange(n_bins) * dn
    band = (n >= N_MIN_CYCLE_M) & (n <= N_MAX_CYCLE_M)
    amp = np.zeros(n_bins)
    amp[band] = np.sqrt(2.0 * gd(road_class, n[band]) * dn)
    return n, amp


def track_phases(seed: int, n_bins: int) -> np.ndarray:
    """The random phases φ_k (rad) of :func:`hull_motion`'s three profiles for ``seed``:
    rows common, left, right, each uniform in [0, 2π) on ``n_bins`` bins (the first row is
    also :func:`iso8608_profile`'s phases)."""
    return np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, (3, n_bins))


def _synth(coef: np.ndarray, n_points: int) -> np.ndarray:
    """Σ Re(coef_k·e^{2πi·k·j/N}) at j = 0..N−1 (an inverse real FFT)."""
    return np.fft.irfft(coef * (0.5 * n_points), n_points)


def iso8608_profile(road_class: str, length_m: float, dx_m: float, seed: int) -> np.ndarray:
    """Road elevation z(x) at x = 0, dx, …, m (harmonics from 0.011 to min(2.83, 1/(2dx))
    cycle/m; the profile is periodic over ``length_m``)."""
    if not length_m > 0 or not dx_m > 0 or dx_m >= length_m:
        raise ValueError(f"need 0 < dx_m < length_m, got dx_m={dx_m!r}, length_m={length_m!r}")
    n_points = int(round(length_m / dx_m))
    length = n_points * dx_m
    bins = n_points // 2 + 1
    _, amp = harmonics(road_class, length, bins)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, bins)
    return _synth(amp * np.exp(1j * phase), n_points)


def mode_response(s: np.ndarray, f_hz: float, zeta: float, base_excited: bool) -> np.ndarray:
    """Second-order mode at Laplace variable ``s`` (rad/s): base-excited (spring and damper
    to the ground input) (2ζω·s + ω²)/(s² + 2ζω·s + ω²), else the low-pass ω²/(…)."""
    w = 2.0 * math.pi * f_hz
    num = (2.0 * zeta * w * s + w * w) if base_excited else w * w
    return num / (s * s + 2.0 * zeta * w * s + w * w)


class HullGrid(NamedTuple):
    """The sampling of one :func:`hull_motion` call."""

    n_out: int  # samples returned, t = 0, dt, …, duration
    dt_s: float
    speed_m_s: float
    n_points: int  # samples of one period of the (periodic) motion, even; 0 when standing
    length_m: float  # road length of one period, m; 0 when standing

    @property
    def n_bins(self) -> int:
        return self.n_points // 2 + 1


def hull_grid(road_class: str, speed_kmh: float, duration_s: float, dt_s: float) -> HullGrid:
    """Validate :func:`hull_motion`'s arguments and lay out its grid: periodic in time over
    T ≥ duration and long enough that Δn ≤ N_MIN/2."""
    if not duration_s > 0 or not dt_s > 0:
        raise ValueError(f"need duration_s > 0 and dt_s > 0, got {duration_s!r}, {dt_s!r}")
    if not speed_kmh >= 0:
        raise ValueError(f"speed_kmh must be >= 0, got {speed_kmh!r}")
    gd(road_class, 1.0)  # validates the class
    n_out = int(round(duration_s / dt_s)) + 1
    v = speed_kmh / 3.6
    if v == 0.0:
        return HullGrid(n_out, dt_s, 0.0, 0, 0.0)
    n_points = max(n_out, int(math.ceil(2.0 / (N_MIN_CYCLE_M * v * dt_s))))
    n_points += n_points % 2
    return HullGrid(n_out, dt_s, v, n_points, n_points * dt_s * v)


def hull_spectra(n_cycle_m: np.ndarray, common: np.ndarray, left: np.ndarray,
                 right: np.ndarray, speed_m_s: float) -> tuple[np.ndarray, ...]:
    """The hull model of the module docstring, harmonic by harmonic: from the complex
    amplitudes of the common, left and right profiles at spatial frequencies ``n_cycle_m``
    (last axis; leading axes, e.g. one row per seed, broadcast) to the spectra of the seven
    :class:`HullMotion` channels in its order (ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z)."""
    n = n_cycle_m
    rho = np.exp(-n / N_COHERENCE_CYCLE_M)
    zl = np.sqrt(rho) * common + np.sqrt(1.0 - rho) * left
    zr = np.sqrt(rho) * common + np.sqrt(1.0 - rho) * right
    zm = 0.5 * (zl + zr)
    half = math.pi * n * TRACK_CONTACT_M  # π·n·L
    s = 2j * math.pi * n * speed_m_s  # Laplace variable at the temporal frequency n·v
    # Per-harmonic transfer functions first (cheap when the spectra carry many seeds).
    # z(x+L/2) ∓ z(x−L/2) ⇒ 2i·sin(πnL), 2·cos(πnL); moving average over L ⇒ sinc.
    to_theta = (2j * np.sin(half)) / TRACK_CONTACT_M * mode_response(s, PITCH_HZ, PITCH_ZETA,
                                                                      True)
    to_bounce = np.cos(half) * mode_response(s, BOUNCE_HZ, BOUNCE_ZETA, True)
    # numpy sinc(x) = sin(πx)/(πx)
    to_psi = (K_YAW * np.sinc(n * TRACK_CONTACT_M) / TRACK_GAUGE_M
              * mode_response(s, YAW_HZ, YAW_ZETA, False))
    theta = zm * to_theta
    bounce = zm * to_bounce
    psi = (zl - zr) * to_psi
    s2 = s * s
    return psi, s * psi, s2 * psi, theta, s * theta, s2 * theta, s2 * bounce


def hull_motion(road_class: str, speed_kmh: float, duration_s: float, dt_s: float,
                seed: int) -> HullMotion:
    """Hull yaw, pitch (angles, rates, accelerations) and vertical acceleration from driving
    over an ISO 8608 road of ``road_class`` at ``speed_kmh`` (model in the module docstring)."""
    grid = hull_grid(road_class, speed_kmh, duration_s, dt_s)
    if grid.speed_m_s == 0.0:
        return HullMotion.zeros((grid.n_out - 1) * dt_s, dt_s)
    n, amp = harmonics(road_class, grid.length_m, grid.n_bins)
    common, left, right = amp * np.exp(1j * track_phases(seed, grid.n_bins))
    chans = hull_spectra(n, common, left, right, grid.speed_m_s)
    t = np.arange(grid.n_out) * dt_s
    return HullMotion(t, *(_synth(c, grid.n_points)[:grid.n_out] for c in chans))


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def generate_road_csv(path: str | Path, road_class: str = "E", speed_kmh: float = 30.0,
                      duration_s: float = 10.0, dt_s: float = 0.005, seed: int = 1) -> HullMotion:
    """Generate hull motion with :func:`plant.road.hull_motion` and write it to ``path``."""
    motion = hull_motion(road_class, speed_kmh, duration_s, dt_s, seed)
    write_hull_motion_csv(motion, path, comment=(
        f"ISO 8608 class {road_class}, {speed_kmh:g} km/h, {duration_s:g} s, dt {dt_s:g} s, "
        f"seed {seed}: generated by\n"
        f"python -m plant.road --write {path} --road {road_class} --speed-kmh "
        f"{speed_kmh:g} --duration-s {duration_s:g} --dt-s {dt_s:g} --seed {seed}\n"
        "model: plant/road.py, docs/excitation.md"))
    return motion


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m plant.road",
                                 description="write an ISO 8608 hull-motion CSV")
    ap.add_argument("--write", required=True, metavar="PATH")
    ap.add_argument("--road", default="E")
    ap.add_argument("--speed-kmh", type=float, default=30.0)
    ap.add_argument("--duration-s", type=float, default=10.0)
    ap.add_argument("--dt-s", type=float, default=0.005)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    generate_road_csv(a.write, a.road, a.speed_kmh, a.duration_s, a.dt_s, a.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
