"""Closed-loop sanity on a double integrator J q̈ = τ: proves the sign conventions.

The plant is written here (not plant/): per axis J·θ̈ = τ − c·(θ̇ − ḣ), θ the inertial angle,
h the hull angle, exact zero-order-hold integration at 1 kHz. Encoder = θ − h, gyro = θ̇.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from hil.controllers import (
    Controller,
    HoldReference,
    NominalModel,
    PaperSmcRbfGains,
    PidGains,
    SmcGains,
    SmcRbfGains,
    StepReference,
    make_controller,
)
from tests.controllers.meas import Meas

J = 10.0
DT = 1e-3


def simulate(ctrl: Controller, t_end_s: float, hull: Callable[[float], tuple[float, float]]
             | None = None, c_fric: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    n = int(round(t_end_s / DT))
    th = np.zeros(2)
    om = np.zeros(2)
    ts = np.arange(n) * DT
    out = np.zeros((n, 2))
    for k, t in enumerate(ts):
        h, dh = (np.zeros(2), np.zeros(2)) if hull is None else map(np.array, hull(t))
        q = th - h
        tau = np.array(ctrl.update(float(t), Meas(q[0], q[1], om[0], om[1])))
        acc = (tau - c_fric * (om - dh)) / J  # friction held over the tick (fine at 1 kHz)
        th = th + om * DT + 0.5 * acc * DT * DT
        om = om + acc * DT
        out[k] = th
    return ts, out


MODEL = NominalModel(mass_matrix=lambda q: np.diag([0.8 * J, 1.2 * J]))  # 20 % model error

GAINS = {
    "smc_rbf_paper": PaperSmcRbfGains(Lambda=(5.0, 5.0), gamma=(10.0, 10.0), nu=(0.5, 0.5),
                                      switching="sat", phi=(0.05, 0.05), Gamma=(1.0, 1.0),
                                      weight_bound="sigma", kappa=0.1),
    "smc_rbf": SmcRbfGains(Lambda=(5.0, 5.0), gamma=(10.0, 10.0), nu=(0.5, 0.5),
                           switching="sat", phi=(0.05, 0.05), tau_max_nm=(200.0, 200.0)),
    "smc": SmcGains(Lambda=(5.0, 5.0), gamma=(10.0, 10.0), nu=(0.5, 0.5), switching="tanh",
                    phi=(0.05, 0.05)),
    # J(λ + 4)³: Kd = 12J, Kp = 48J, Ki = 64J
    "pid": PidGains(Kp=(480.0, 480.0), Ki=(640.0, 640.0), Kd=(120.0, 120.0),
                    tau_max_nm=(200.0, 200.0)),
}


@pytest.mark.parametrize("name", ["smc_rbf_paper", "smc_rbf", "smc", "pid"])
def test_step_settles_within_2_percent(name: str) -> None:
    ref = StepReference(step_az_rad=0.2, step_el_rad=0.1, t_step_s=0.5)
    ctrl = make_controller(name, GAINS[name], ref, MODEL, DT)
    ts, th = simulate(ctrl, 5.0)
    late = ts >= 3.5
    err = np.abs(th[late] - np.array([0.2, 0.1])) / np.array([0.2, 0.1])
    assert err.max() < 0.02, (name, err.max())
    assert np.all(np.abs(th[ts < 0.5]) < 1e-12)  # nothing moves before the step


@pytest.mark.parametrize("name", ["smc_rbf_paper", "smc_rbf", "pid"])
def test_hold_inertial_angle_while_hull_moves(name: str) -> None:
    # hull sways ±0.05 rad at 1 Hz; relative-rate friction couples it into the gun
    def hull(t: float) -> tuple[tuple[float, float], tuple[float, float]]:
        w = 2 * math.pi
        return ((0.05 * math.sin(w * t), 0.05 * math.sin(w * t)),
                (0.05 * w * math.cos(w * t), 0.05 * w * math.cos(w * t)))

    ctrl = make_controller(name, GAINS[name], HoldReference(), MODEL, DT)
    ts, th = simulate(ctrl, 4.0, hull=hull, c_fric=20.0)
    # the disturbance is c·ḣ ≈ 6 N·m against Kp ≈ 500 N·m/rad: the gun's inertial angle
    # stays at a fifth of the hull's 0.05 rad (an encoder-only loop would follow the hull,
    # a sign error in the gyro path would amplify it)
    assert np.abs(th[ts > 1.0]).max() < 0.2 * 0.05
