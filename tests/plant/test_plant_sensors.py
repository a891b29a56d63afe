"""Encoder quantisation, gyro noise/bias statistics, determinism, tick/time bookkeeping."""

from __future__ import annotations

import math

import numpy as np
from numpy.testing import assert_allclose
from plant_helpers import sine_pitch

from plant import BENCH, PAPER, Plant, params_from_dict


def test_encoder_quantisation_step():
    lsb = 2 * math.pi / 2**20
    assert_allclose(BENCH.sensors.az.encoder_lsb_rad, lsb)
    p = params_from_dict({"body": {"g_m_s2": 0.0}, "equilibrator": {"enabled": False}})
    plant = Plant(p)
    for q in np.linspace(-0.15, 0.3, 101):
        plant.reset(q_az_rad=q * 7, q_el_rad=q)
        m = plant.measure()
        for meas, true in ((m.q_az_rad, q * 7), (m.q_el_rad, q)):
            counts = meas / lsb
            assert abs(counts - round(counts)) < 1e-6
            assert abs(meas - true) <= lsb / 2 + 1e-15


def test_ideal_encoder_is_exact():
    plant = Plant(PAPER)
    plant.reset(q_az_rad=0.123456789, q_el_rad=-0.0987654321)
    m = plant.measure()
    assert (m.q_az_rad, m.q_el_rad) == (0.123456789, -0.0987654321)


def test_gyro_noise_std_and_bias_statistics():
    p = params_from_dict({"sensors": {"az": {"gyro_noise_std_rad_s": 1e-3,
                                             "gyro_bias_rad_s": 2e-4},
                                      "el": {"gyro_noise_std_rad_s": 5e-4,
                                             "gyro_bias_rad_s": -1e-4}}}, base=PAPER)
    plant = Plant(p, seed=3)
    n = 20_000
    g = np.empty((n, 2))
    for i in range(n):  # still plant (hold the gun with the gravity torque)
        m = plant.measure()
        g[i] = (m.omega_az_rad_s, m.omega_el_rad_s - plant.truth().omega_el_rad_s)
        plant.step(0.0, 0.5 * 2088.15 * 9.80 * 5.12)
    assert_allclose(g.mean(axis=0), [2e-4, -1e-4], atol=4 * 1e-3 / math.sqrt(n))
    assert_allclose(g.std(axis=0), [1e-3, 5e-4], rtol=0.03)
    # white: lag-1 autocorrelation near zero
    x = g[:, 0] - g[:, 0].mean()
    assert abs(np.dot(x[1:], x[:-1]) / np.dot(x, x)) < 0.03


def _run(seed, n=300):
    plant = Plant(BENCH, excitation=sine_pitch(0.01, 1.0, 1.0, 1e-3), seed=seed)
    out = []
    for i in range(n):
        plant.step(1000.0 * math.sin(i * 0.01), 2000.0)
        out.append(plant.measure())
    return out


def test_same_seed_reproducible_different_seed_differs():
    a, b, c = _run(1), _run(1), _run(2)
    assert a == b
    assert [m.omega_az_rad_s for m in a] != [m.omega_az_rad_s for m in c]


def test_measure_does_not_consume_noise():
    p1, p2 = Plant(BENCH, seed=5), Plant(BENCH, seed=5)
    for _ in range(50):
        p1.measure()
        p1.measure()
        p1.step(0.0, 0.0)
        p2.step(0.0, 0.0)
    assert p1.measure() == p2.measure()


def test_tick_and_time():
    plant = Plant(PAPER, dt_s=2e-3)
    assert plant.tick == 0 and plant.t_s == 0.0 and plant.measure().tick == 0
    for _ in range(7):
        plant.step(0.0, 0.0)
    m = plant.measure()
    assert plant.tick == m.tick == 7 and m.t_s == plant.t_s == 7 * 2e-3
    plant.reset()
    assert plant.tick == 0 and plant.saturations == 0 and plant.end_stop_hits == 0
