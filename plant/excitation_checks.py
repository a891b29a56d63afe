"""Is a measured hull-motion record what its columns say? Time, gaps, plausibility.

A logger's file can be wrong in ways that parse: milliseconds in ``t_s``, degrees in a
``_rad`` column, gravity left in ``accel_z_m_s2``, a rate that is not the derivative of its
angle, a dropout. Each check here looks at the file's own samples (before resampling and
scaling) and returns the one-line problem naming the column and the likely cause, or None.
A column's range is a paramspec declaration (:data:`LIMITS`), and a value outside it is
said in the project's one form, with the time and the likely cause after it:
``column 'pitch_rad' must be in [-0.6, 0.6] rad (a hull's range), got -1.312 at t = 1.28 s:
degrees? (the column is in rad)``. The limits are those of a tracked vehicle's hull, with
margin:

- pitch within ±:data:`PITCH_MAX_RAD` (a 60 % slope is 0.54 rad); the yaw angle is a
  heading and may take any value (only its rate is limited);
- angular rates within ±:data:`RATE_MAX_RAD_S`, angular accelerations within
  ±:data:`ACC_MAX_RAD_S2`;
- vertical acceleration (gravity excluded) with a mean under :data:`AZ_MEAN_MAX_M_S2` and
  values within ±:data:`AZ_MAX_M_S2`;
- at least :data:`MIN_RATE_HZ` samples per second (the suspension modes are 1-2 Hz);
- a step longer than :data:`GAP_FACTOR` times the median step is a gap;
- where a rate and its angle are both given, the rate must be the angle's derivative:
  after a 50 ms moving average, rms ratio within ×:data:`DERIVATIVE_RATIO` and correlation
  at least :data:`DERIVATIVE_CORRELATION`.
"""

from __future__ import annotations

import math

import numpy as np

from paramspec import Spec

PITCH_MAX_RAD = 0.6
RATE_MAX_RAD_S = 2.0
ACC_MAX_RAD_S2 = 100.0
AZ_MEAN_MAX_M_S2 = 4.9
AZ_MAX_M_S2 = 100.0
MIN_RATE_HZ = 10.0
GAP_FACTOR = 5.0
DERIVATIVE_RATIO = 3.0
DERIVATIVE_CORRELATION = 0.5
SMOOTH_S = 0.05
DEG = 180.0 / math.pi



def _within(limit: float, unit: str, doc: str) -> Spec:
    return Spec(low=-limit, high=limit, unit=unit, doc=doc, hint="a hull's range")


#: column -> its declared range (the yaw angle, a heading, has none)
LIMITS: dict[str, Spec] = {
    "pitch_rad": _within(PITCH_MAX_RAD, "rad", "hull pitch (a 60 % slope is 0.54 rad)"),
    "pitch_rate_rad_s": _within(RATE_MAX_RAD_S, "rad/s", "hull pitch rate"),
    "yaw_rate_rad_s": _within(RATE_MAX_RAD_S, "rad/s", "hull yaw rate"),
    "pitch_acc_rad_s2": _within(ACC_MAX_RAD_S2, "rad/s²", "hull pitch acceleration"),
    "yaw_acc_rad_s2": _within(ACC_MAX_RAD_S2, "rad/s²", "hull yaw acceleration"),
    "accel_z_m_s2": _within(AZ_MAX_M_S2, "m/s²", "hull vertical acceleration, gravity "
                                                  "excluded"),
}


def median_step_s(t_s: np.ndarray) -> float:
    return float(np.median(np.diff(t_s)))


def time_problem(t_s: np.ndarray) -> str | None:
    """Too few samples per second: most likely milliseconds in ``t_s``."""
    step = median_step_s(t_s)
    if step <= 1.0 / MIN_RATE_HZ:
        return None
    cause = ("milliseconds in t_s? (divide by 1000)" if step >= 0.5 else
             "too coarse for hull motion")
    return (f"column 't_s' advances by {step:g} per sample ({1.0 / step:.3g} samples/s; hull "
            f"motion needs >= {MIN_RATE_HZ:g}/s): {cause}")


def gaps(t_s: np.ndarray) -> list[tuple[int, float]]:
    """(index of the sample after the gap, gap length s) for each step > GAP_FACTOR x median."""
    d = np.diff(t_s)
    limit = GAP_FACTOR * float(np.median(d))
    idx = np.nonzero(d > limit)[0]
    return [(int(i) + 1, float(d[i])) for i in idx]


def value_problem(name: str, t_s: np.ndarray, x: np.ndarray) -> str | None:
    """A column beyond the hull's limits, with the likely cause."""
    if name == "accel_z_m_s2":
        mean = float(np.mean(x))
        if abs(mean) > AZ_MEAN_MAX_M_S2:
            return (f"column {name!r} has a mean of {mean:.3g} m/s²: gravity included? "
                    "(the schema wants the vertical acceleration without gravity: subtract "
                    "9.81)" if abs(abs(mean) - 9.81) < 2.0 else
                    f"column {name!r} has a mean of {mean:.3g} m/s² (a hull's vertical "
                    "acceleration averages ~0): wrong unit or offset?")
    if name not in LIMITS:
        return None
    s = LIMITS[name]
    assert s.low is not None and s.high is not None
    i = int(np.argmax(np.abs(x)))
    peak = float(x[i])
    if s.low <= peak <= s.high:
        return None
    if s.low <= peak / DEG <= s.high:
        cause = "degrees? (the column is in rad)" if "rad" in name else "wrong unit?"
    else:
        cause = "a scaled or raw-count column? (or degrees)"
    return (f"column {name!r} must be {s.bound_text()} {s.unit} ({s.hint}), got {peak:.4g} "
            f"at t = {float(t_s[i]):g} s: {cause}")


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1 or x.size < 3 * n:
        return x
    return np.convolve(x, np.ones(n) / n, mode="valid")


def derivative_problem(angle_name: str, rate_name: str, t_s: np.ndarray, angle: np.ndarray,
                       rate: np.ndarray) -> str | None:
    """A rate column that is not the derivative of its angle column."""
    if angle.size < 5:
        return None
    n = max(1, int(round(SMOOTH_S / median_step_s(t_s))))
    d = _smooth(np.gradient(angle, t_s), n)
    r = _smooth(rate, n)
    rms_d = float(np.sqrt(np.mean(d * d)))
    rms_r = float(np.sqrt(np.mean(r * r)))
    if max(rms_d, rms_r) < 1e-6:  # a still hull: nothing to compare
        return None
    ratio = rms_r / rms_d if rms_d > 0 else math.inf
    corr = float(np.corrcoef(d, r)[0, 1]) if rms_d > 0 and rms_r > 0 else 0.0
    head = f"column {rate_name!r} is not the derivative of {angle_name!r}"
    if not 1 / DERIVATIVE_RATIO <= ratio <= DERIVATIVE_RATIO:
        if abs(ratio / DEG - 1) < 0.3:
            cause = f"{rate_name} in degrees?"
        elif abs(ratio * DEG - 1) < 0.3:
            cause = f"{angle_name} in degrees?"
        elif abs(math.log10(ratio) - round(math.log10(ratio))) < 0.1:
            cause = "a factor of ten (milli? a scaled column?)"
        else:
            cause = "different units or axes?"
        return f"{head}: rms {rms_r:.3g} vs {rms_d:.3g} rad/s (×{ratio:.3g}): {cause}"
    if corr < -DERIVATIVE_CORRELATION:
        return (f"{head}: it has the opposite sign (correlation {corr:.2f}): nose-up and "
                "left-turn positive in both?")
    if corr < DERIVATIVE_CORRELATION:
        return (f"{head}: correlation {corr:.2f} (< {DERIVATIVE_CORRELATION:g}): another "
                "axis, a time shift, or mislabelled columns?")
    return None
