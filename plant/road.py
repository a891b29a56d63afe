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


def _spectrum(road_class: str, length_m: float, n_bins: int,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(n_k, complex amplitudes A_k·e^{iφ_k}) on bins k = 0..n_bins−1, zero outside the band."""
    dn = 1.0 / length_m
    n = np.arange(n_bins) * dn
    band = (n >= N_MIN_CYCLE_M) & (n <= N_MAX_CYCLE_M)
    amp = np.zeros(n_bins)
    amp[band] = np.sqrt(2.0 * gd(road_class, n[band]) * dn)
    phase = rng.uniform(0.0, 2.0 * math.pi, n_bins)
    return n, amp * np.exp(1j * phase)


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
    _, coef = _spectrum(road_class, length, n_points // 2 + 1, np.random.default_rng(seed))
    return _synth(coef, n_points)


def _mode(s: np.ndarray, f_hz: float, zeta: float, base_excited: bool) -> np.ndarray:
    w = 2.0 * math.pi * f_hz
    num = (2.0 * zeta * w * s + w * w) if base_excited else w * w
    return num / (s * s + 2.0 * zeta * w * s + w * w)


def hull_motion(road_class: str, speed_kmh: float, duration_s: float, dt_s: float,
                seed: int) -> HullMotion:
    """Hull yaw, pitch (angles, rates, accelerations) and vertical acceleration from driving
    over an ISO 8608 road of ``road_class`` at ``speed_kmh`` (model in the module docstring)."""
    if not duration_s > 0 or not dt_s > 0:
        raise ValueError(f"need duration_s > 0 and dt_s > 0, got {duration_s!r}, {dt_s!r}")
    if not speed_kmh >= 0:
        raise ValueError(f"speed_kmh must be >= 0, got {speed_kmh!r}")
    n_out = int(round(duration_s / dt_s)) + 1
    v = speed_kmh / 3.6
    if v == 0.0:
        gd(road_class, 1.0)  # validates the class
        return HullMotion.zeros((n_out - 1) * dt_s, dt_s)
    # Periodic in time over T (≥ duration and long enough that Δn ≤ N_MIN/2).
    n_points = max(n_out, int(math.ceil(2.0 / (N_MIN_CYCLE_M * v * dt_s))))
    n_points += n_points % 2
    length = n_points * dt_s * v
    bins = n_points // 2 + 1
    rng = np.random.default_rng(seed)
    n, common = _spectrum(road_class, length, bins, rng)
    _, left = _spectrum(road_class, length, bins, rng)
    _, right = _spectrum(road_class, length, bins, rng)
    rho = np.exp(-n / N_COHERENCE_CYCLE_M)
    zl = np.sqrt(rho) * common + np.sqrt(1.0 - rho) * left
    zr = np.sqrt(rho) * common + np.sqrt(1.0 - rho) * right
    zm = 0.5 * (zl + zr)
    half = math.pi * n * TRACK_CONTACT_M  # π·n·L
    s = 2j * math.pi * n * v  # Laplace variable at the temporal frequency n·v
    # z(x+L/2) ∓ z(x−L/2) ⇒ 2i·sin(πnL), 2·cos(πnL); moving average over L ⇒ sinc.
    theta_g = zm * (2j * np.sin(half)) / TRACK_CONTACT_M
    z_g = zm * np.cos(half)
    avg = np.sinc(n * TRACK_CONTACT_M)  # numpy sinc(x) = sin(πx)/(πx)
    psi_g = K_YAW * (zl - zr) * avg / TRACK_GAUGE_M
    theta = theta_g * _mode(s, PITCH_HZ, PITCH_ZETA, True)
    bounce = z_g * _mode(s, BOUNCE_HZ, BOUNCE_ZETA, True)
    psi = psi_g * _mode(s, YAW_HZ, YAW_ZETA, False)

    def out(c: np.ndarray) -> np.ndarray:
        return _synth(c, n_points)[:n_out]

    t = np.arange(n_out) * dt_s
    return HullMotion(
        t_s=t,
        yaw_rad=out(psi), yaw_rate_rad_s=out(s * psi), yaw_acc_rad_s2=out(s * s * psi),
        pitch_rad=out(theta), pitch_rate_rad_s=out(s * theta),
        pitch_acc_rad_s2=out(s * s * theta),
        accel_z_m_s2=out(s * s * bounce),
    )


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
