"""The batched controllers equal the scalar ones on the same measurement sequences (1e-9).

Each batched controller of hil/engine/controllers is fed N measurement sequences at once and
N scalar twins (built by hil.run.factory, as ``hil sim`` builds them) are fed the same
sequences one by one; every torque of every tick must agree within 1e-9 (relative, or
absolute below 1 N·m), and so must the counters.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.controllers import InertialEstimator, registry
from hil.engine.controllers.model import BatchNominalMass
from hil.engine.controllers.registry import BATCHED, make_batch_controller
from hil.run import factory

N_RUNS = 5


@dataclasses.dataclass
class Meas:
    q_az_rad: float
    q_el_rad: float
    omega_az_rad_s: float
    omega_el_rad_s: float


def sequences(n_ticks: int, seed: int, scale: float = 1.0) -> np.ndarray:
    """(ticks, 4, runs) measurements: a smooth motion plus noise, per run its own."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks)[:, None] * 1e-3
    amp = rng.uniform(0.5, 1.5, (1, N_RUNS))
    q1 = scale * 0.15 * amp * np.sin(2.0 * t + amp)
    q2 = scale * 0.08 * amp * np.sin(3.0 * t)
    w1 = scale * 0.3 * amp * np.cos(2.0 * t + amp)
    w2 = scale * 0.24 * amp * np.cos(3.0 * t)
    m = np.stack([q1, q2, w1, w2], axis=1)
    return m + rng.normal(0.0, 1e-3 * scale, m.shape)


def compare(preset, scenario, name: str, meas: np.ndarray, kernel: str = "auto") -> tuple:
    batch = make_batch_controller(preset, scenario, name, N_RUNS, kernel)
    if kernel == "c" and name != "pid":
        assert batch.kernel == "c"  # the C law (controllers.native), not its numpy fallback
    batch.reset()
    scal = [factory.make_controller(preset, scenario, name) for _ in range(N_RUNS)]
    for c in scal:
        c.reset()
    dt = preset.dt_s
    for k in range(meas.shape[0]):
        t = k * dt
        tau1, tau2 = batch.update(t, *meas[k])
        for j, c in enumerate(scal):
            a1, a2 = c.update(t, Meas(*(float(x) for x in meas[k, :, j])))
            assert_allclose([tau1[j], tau2[j]], [a1, a2], rtol=1e-9, atol=1e-9,
                            err_msg=f"{name} tick {k} run {j}")
    assert batch.saturation_count.tolist() == [c.saturation_count for c in scal]
    return batch, scal


def variants():
    """(label, controller, gains overrides): every structural option of each law."""
    rbf = {"switching": "sat", "weight_bound": "sigma", "kappa": 0.3, "Gamma": [0.01, 0.2]}
    yield "smc_rbf_paper bench", "smc_rbf_paper", None
    yield "smc_rbf_paper e-mod, norm clip", "smc_rbf_paper", {
        **rbf, "weight_bound": "e", "kappa": 2.0, "w_norm_max": 300.0}
    yield "smc_rbf_paper no leakage, sgn, robust", "smc_rbf_paper", {
        **rbf, "weight_bound": "none", "switching": "sgn", "eps_N": [50.0, 20.0],
        "tau_dN": [10.0, 5.0]}
    yield "smc_rbf_paper tanh, unlimited", "smc_rbf_paper", {**rbf, "switching": "tanh",
                                                             "tau_max_nm": None}
    yield "smc_rbf bench", "smc_rbf", None
    # a tight limit: the anti-windup freeze; a small bound and fast learning: the projection
    yield "smc_rbf frozen, projected", "smc_rbf", {"tau_max_nm": [3e3, 2e3],
                                                   "output_max_nm": [100.0, 80.0],
                                                   "adapt_time_s": [0.002, 0.002]}
    yield "smc_rbf sgn, robust, other nodes", "smc_rbf", {
        "switching": "sgn", "eps_N": [50.0, 20.0], "tau_dN": [10.0, 5.0],
        "centres": [-0.5, 0.0, 0.5], "width": 0.4, "rate_filter_s": 0.02}
    yield "smc_rbf tanh", "smc_rbf", {"switching": "tanh", "tau_max_nm": None,
                                      "output_max_nm": [2e3, 2e3]}
    yield "smc bench", "smc", None
    yield "smc sgn", "smc", {"switching": "sgn", "tau_max_nm": [2e4, 1e4]}
    yield "pid bench", "pid", None
    yield "pid filtered, back-calculation", "pid", {"derivative": "filtered",
                                                    "anti_windup": "back_calculation",
                                                    "Ki": [4e6, 2e6]}
    yield "pid no anti-windup, tight limit", "pid", {"anti_windup": "none",
                                                     "tau_max_nm": [5e3, 5e3], "Ki": [1e6, 1e6]}
    yield "pid tight integral clamp", "pid", {"integral_max_nm": [50.0, 40.0],
                                              "Ki": [4e7, 4e7]}


@pytest.mark.parametrize("kernel", ["numpy", "c"])
@pytest.mark.parametrize("label,name,over", list(variants()), ids=[v[0] for v in variants()])
@pytest.mark.parametrize("kind", ["step", "road"])
def test_batched_equals_scalar_on_the_same_measurements(label, name, over, kind, kernel):
    preset = load_preset("bench")
    if over is not None:
        gains = {**preset.controllers[name], **over}
        preset = dataclasses.replace(preset, controllers={**preset.controllers, name: gains})
    scenario = scenarios.build(scenarios.ScenarioSpec(kind, duration_s=1.0), preset.dt_s)
    batch, scal = compare(preset, scenario, name, sequences(2600, seed=len(label)), kernel)
    assert scal[0].estimator.gyro_bias_rad_s != (0.0, 0.0)  # the bench's drift calibration
    if name != "pid" and over and over.get("tau_max_nm", 1) is not None:
        assert batch.saturation_count.sum() > 0  # the limit was exercised
    if label == "smc_rbf frozen, projected":  # both the freeze and the projection happened
        for bn, sn in zip(batch.networks, scal[0].networks, strict=True):
            assert bn.frozen_ticks[0] == sn.frozen_ticks > 0
            assert bn.updates[0] == sn.updates > 0
            assert np.abs(bn.w).max() == pytest.approx(sn.p_max)
    if label == "pid tight integral clamp":
        assert np.abs(batch.integral_nm[0]).max() == pytest.approx(50.0)


def test_paper_literal_gains_too():
    preset = load_preset("paper-literal")
    scenario = scenarios.build(scenarios.ScenarioSpec("step", duration_s=1.0), preset.dt_s)
    names = [n for n in registry.NAMES if n in preset.controllers]  # smc_rbf: none there
    assert names == ["smc_rbf_paper", "smc", "pid"]
    for name in names:
        compare(preset, scenario, name, sequences(2300, seed=3, scale=0.2))


@pytest.mark.parametrize("name", ["smc_rbf", "smc_rbf_paper", "pid"])
def test_a_non_finite_torque_fails_that_run_only(name):
    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec("step", duration_s=1.0), preset.dt_s)
    batch = make_batch_controller(preset, scenario, name, N_RUNS)
    batch.reset()
    meas = sequences(50, seed=1)
    meas[20, 2, 1] = np.inf  # run 1's gyro reads inf at tick 20
    with np.errstate(invalid="ignore", over="ignore"):
        for k in range(50):
            tau1, tau2 = batch.update(k * 1e-3, *meas[k])
            assert np.all(np.isfinite(tau1)) and np.all(np.isfinite(tau2))
    assert batch.failed.tolist() == [False, True, False, False, False]
    assert tau1[1] == tau2[1] == 0.0 and tau1[0] != 0.0


def test_the_estimator_on_arrays_equals_it_on_floats():
    rng = np.random.default_rng(5)
    est = InertialEstimator(1e-3)  # what the batched controllers feed arrays
    ref = [InertialEstimator(1e-3) for _ in range(3)]
    t = 0.0
    for k in range(200):
        t += 1e-3 if k != 50 else 3e-3  # one overrun
        m = rng.normal(size=(4, 3))
        held = m.copy()
        est.update(t, *m)
        assert np.array_equal(m, held)  # it never writes into the arrays it is given
        for j, e in enumerate(ref):
            e.update(t, *(float(x) for x in m[:, j]))
    assert est.theta_az_rad.tolist() == [e.theta_az_rad for e in ref]
    assert est.theta_el_rad.tolist() == [e.theta_el_rad for e in ref]
    assert est.dt_anomaly_count == ref[0].dt_anomaly_count == 1


def test_batched_nominal_mass_is_the_dsp_model():
    model = load_preset("bench").model
    mass = BatchNominalMass(model)
    q = np.random.default_rng(2).uniform(-0.3, 0.4, (2, 50))
    m11, m12, m21, m22 = mass.masses(q[0], q[1])
    assert m12 is None and m21 is None
    for j in range(50):
        s11, s12, s21, s22 = model.mass_floats(float(q[0, j]), float(q[1, j]))
        assert s12 == s21 == 0.0
        assert_allclose([m11[j], m22], [s11, s22], rtol=1e-15)
    # by hand at q2 = 0: every term of M11 at cos = 1, and the rotors
    m11_0, _, _, m22_0 = mass.masses(np.zeros(1), np.zeros(1))
    assert m11_0[0] == pytest.approx(model.m11_0_kg_m2 + model.m11_cos_kg_m2
                                     + model.m11_cos2_kg_m2 + model.rotor_az_kg_m2, rel=1e-15)
    assert m22_0 == pytest.approx(model.m22_kg_m2 + model.rotor_el_kg_m2, rel=1e-15)


def test_a_mismatch_changes_the_plant_not_the_batched_model():
    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec("step", duration_s=1.0), preset.dt_s)
    from hil.config.preset import with_mismatch

    a = make_batch_controller(preset, scenario, "smc_rbf", 2)
    b = make_batch_controller(with_mismatch(preset, "inertia=1.5"), scenario, "smc_rbf", 2)
    q = np.array([0.1, -0.2])
    assert np.array_equal(a._mass(q, q)[0], b._mass(q, q)[0])


def test_the_batched_twins_are_those_the_registry_rows_say():
    # a law may have no batched twin (it then runs on the scalar loop, tests/campaign/
    # test_outside_controllers.py); the built-ins' rows say which have one, and BATCHED
    # holds exactly those
    said = {name for name, row in registry.REGISTRY.items() if row.batched}
    assert set(BATCHED) == said


@pytest.mark.parametrize("lanes", [1, 4])
@pytest.mark.parametrize("name", ["smc", "smc_rbf", "smc_rbf_paper"])
def test_the_c_law_in_narrower_builds_too(name, lanes, cap_lanes):
    """The one-lane (libm) and AVX2 builds of the C law equal the scalar controllers as the
    widest one does (STABILIZER_NATIVE_LANES caps the build)."""
    cap_lanes(lanes)
    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec("road", duration_s=1.0), preset.dt_s)
    batch, _ = compare(preset, scenario, name, sequences(1200, seed=2), "c")
    assert batch._native.lanes == lanes
