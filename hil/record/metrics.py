"""The paper's figures of merit, computed from a recorded run.

- ``settling_time_s``: time from the step until the inertial angle stays within the 2 %
  band around the commanded value for the rest of the run (None if it never does, or if
  the scenario has no step).
- ``overshoot``: the largest excursion past the commanded value, as a fraction of the step.
- ``peak_torque_nm``: the largest |applied joint torque| of the axis over the run (Fig. 4c
  plots the motor output torque, i.e. what the actuator delivers); the commanded peak is
  reported beside it as ``peak_torque_cmd_nm``.
- ``mean_abs_error_rad``: Eq. 17, mu_theta = (1/n) sum |theta_i| over the scenario window,
  theta the inertial angle error (reference minus inertial angle).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

AXES = ("az", "el")
SETTLING_BAND = 0.02


def settling_time_s(
    t_s: np.ndarray, angle_rad: np.ndarray, target_rad: float, step_rad: float, step_time_s: float
) -> float | None:
    """Time after ``step_time_s`` from which |angle - target| <= 2 % of |step| to the end."""
    band = SETTLING_BAND * abs(step_rad)
    after = t_s >= step_time_s
    outside = after & (np.abs(angle_rad - target_rad) > band)
    if not after.any():
        return None
    if not outside.any():
        return 0.0
    last_out = int(np.nonzero(outside)[0][-1])
    if last_out + 1 >= len(t_s):
        return None  # still outside at the end of the run
    return float(t_s[last_out + 1] - step_time_s)


def overshoot(angle_rad: np.ndarray, target_rad: float, step_rad: float) -> float:
    """Largest excursion beyond the target in the step's direction, fraction of the step."""
    if step_rad == 0:
        return 0.0
    excess = (angle_rad - target_rad) * math.copysign(1.0, step_rad)
    return float(max(0.0, float(np.max(excess))) / abs(step_rad))


def mean_abs_error_rad(
    t_s: np.ndarray, error_rad: np.ndarray, window_s: tuple[float, float]
) -> float:
    """Eq. 17 over ``window_s`` (inclusive)."""
    sel = (t_s >= window_s[0] - 1e-12) & (t_s <= window_s[1] + 1e-12)
    if not sel.any():
        return float("nan")
    return float(np.mean(np.abs(error_rad[sel])))


def axis_metrics(
    t_s: np.ndarray,
    theta_rad: np.ndarray,
    ref_rad: np.ndarray,
    tau_applied_nm: np.ndarray,
    tau_cmd_nm: np.ndarray,
    window_s: tuple[float, float],
    step_time_s: float | None,
    step_rad: float | None,
) -> dict[str, Any]:
    """All figures of one axis. Arrays are per-tick samples of that axis."""
    err = ref_rad - theta_rad
    finite = bool(np.all(np.isfinite(theta_rad)))
    out: dict[str, Any] = {
        "settling_time_s": None,
        "overshoot": None,
        "peak_torque_nm": _finite_max_abs(tau_applied_nm),
        "peak_torque_cmd_nm": _finite_max_abs(tau_cmd_nm),
        "mean_abs_error_rad": mean_abs_error_rad(t_s, err, window_s) if finite else None,
        "max_abs_error_rad": _finite_max_abs(err[t_s >= (step_time_s or 0.0)]),
        "diverged": not finite,
    }
    if step_time_s is not None and step_rad is not None and finite and np.any(t_s >= step_time_s):
        out["settling_time_s"] = settling_time_s(t_s, theta_rad, step_rad, step_rad, step_time_s)
        out["overshoot"] = overshoot(theta_rad[t_s >= step_time_s], step_rad, step_rad)
    return out


def _finite_max_abs(x: np.ndarray) -> float | None:
    if len(x) == 0:
        return None
    x = np.abs(np.asarray(x, dtype=float))
    if not np.all(np.isfinite(x)):
        return None
    return float(np.max(x))


def run_metrics(signals: dict[str, np.ndarray], scenario: Any) -> dict[str, dict[str, Any]]:
    """``metrics.az`` and ``metrics.el`` from recorded signal columns (hil.record.signals_file)."""
    t = signals["t_s"]
    metrics = {}
    for i, axis in enumerate(AXES):
        step = scenario.step_rad[i] if scenario.step_rad is not None else None
        metrics[axis] = axis_metrics(
            t,
            signals[f"theta_{axis}_rad"],
            signals[f"ref_{axis}_rad"],
            signals[f"tau_applied_{axis}_nm"],
            signals[f"tau_cmd_{axis}_nm"],
            scenario.window_s,
            scenario.step_time_s,
            step,
        )
    return metrics
