"""The batched engine's law is the DSP kit's: N contexts, each run hil sim --dsp-impl c's.

:class:`hil.engine.kit_law.KitBatchLaw` steps N contexts of a law's C port in one call per
tick. Fed N measurement sequences at once, each run's torques and clip count equal those of
:class:`hil.dspkit.controller.CController` (the controller ``hil sim --dsp-impl c`` runs)
fed that sequence alone, bit for bit; a run whose torque goes non-finite stops at zero
torque and leaves the others as they were. The registry says which laws batch: those with
a C port. Given per-run gains, one batch runs N gain sets, each run as a batch of its set
alone; given the preset's own set, nothing changes.
"""

from __future__ import annotations

import dataclasses
from collections import namedtuple

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.controllers import ControllerError, gains_from_dict, registry
from hil.dspkit.controller import CController
from hil.engine.kit_law import KitBatchLaw, has_c_port, make_batch_controller
from hil.errors import ConfigError
from hil.run import factory

Meas = namedtuple("Meas", "q_az_rad q_el_rad omega_az_rad_s omega_el_rad_s")
LAWS = ("pid", "smc", "smc_rbf", "smc_rbf_paper")
N_RUNS, TICKS = 5, 600


def sequences(seed: int, n: int, ticks: int) -> np.ndarray:
    """(ticks, 4, n) measurements: a step response's scale of angles and rates, a different
    walk per run, and run 1 thrown far enough to clip the torque."""
    rng = np.random.default_rng(seed)
    rates = np.cumsum(rng.normal(0.0, 2e-3, (ticks, 2, n)), axis=0)
    angles = np.cumsum(rates, axis=0) * 1e-3 + rng.normal(0.0, 1e-6, (ticks, 2, n))
    out = np.concatenate([angles, rates + rng.normal(0.0, 1e-4, (ticks, 2, n))], axis=1)
    out[:, :, 1] *= 40.0
    return out


def setup(name: str, scenario: str = "step"):
    preset = load_preset("bench")
    return preset, scenarios.build(scenarios.ScenarioSpec(scenario), preset.dt_s)


@pytest.mark.parametrize("name", LAWS)
def test_each_run_is_hil_sims_c_controller_bit_for_bit(name):
    preset, scenario = setup(name)
    seq = sequences(LAWS.index(name), N_RUNS, TICKS)
    batch = KitBatchLaw(preset, scenario, name, N_RUNS)
    dt = preset.dt_s
    got = np.array([batch.update(k * dt, *seq[k]) for k in range(TICKS)])  # (T, 2, N)
    for j in range(N_RUNS):
        one = CController(preset, scenario.reference, name, factory.nominal_model)
        one.reset()
        want = np.array([one.update(k * dt, Meas(*seq[k, :, j])) for k in range(TICKS)])
        assert np.array_equal(got[:, :, j], want), (name, j)
        assert batch.saturation_count[j] == one.saturation_count, (name, j)
    assert batch.saturation_count[1] > 0  # the thrown run clips: the count is exercised
    assert not batch.failed.any()
    batch.reset()  # a reset batch runs the same numbers again
    again = np.array([batch.update(k * dt, *seq[k]) for k in range(TICKS)])
    assert np.array_equal(again, got)


def test_a_non_finite_run_goes_to_zero_torque_alone():
    preset, scenario = setup("smc_rbf")
    seq = sequences(9, 3, 50)
    seq[20:, 0, 2] = np.nan  # run 2's encoder goes non-finite at tick 20
    batch = KitBatchLaw(preset, scenario, "smc_rbf", 3)
    clean = KitBatchLaw(preset, scenario, "smc_rbf", 2)
    dt = preset.dt_s
    for k in range(50):
        tau = batch.update(k * dt, *seq[k])
        ref = clean.update(k * dt, *seq[k, :, :2])
        assert np.array_equal(np.array(tau)[:, :2], np.array(ref))
        if k >= 20:
            assert tau[0][2] == 0.0 and tau[1][2] == 0.0
        else:
            assert np.isfinite(tau[0][2]) and tau[0][2] != 0.0
    assert batch.failed.tolist() == [False, False, True]
    one = CController(preset, scenario.reference, "smc_rbf", factory.nominal_model)
    one.reset()
    with pytest.raises(ControllerError, match="non-finite torque"):  # hil sim's refusal
        for k in range(50):
            one.update(k * dt, Meas(*seq[k, :, 2]))


def test_the_laws_that_batch_are_those_with_a_c_port():
    for name, row in registry.REGISTRY.items():
        assert row.batched == (row.c_port is not None) == has_c_port(name)
    assert has_c_port("smc_rbf") and not has_c_port("no_such_law")
    preset, scenario = setup("smc")
    with pytest.raises(ConfigError, match="has no C port to batch"):
        make_batch_controller(preset, scenario, "tests.controllers.x:Y", 2)


def test_a_batch_needs_runs():
    preset, scenario = setup("smc")
    with pytest.raises(ValueError, match="n >= 1"):
        KitBatchLaw(preset, scenario, "smc", 0)


def gain_sets(preset, name: str, n: int) -> list:
    """``n`` gains sets of law ``name`` that no preset compiles in: the preset's with the
    sliding surface (or the PID's Kp) scaled per run, and run 1's torque limit lowered."""
    base = gains_from_dict(name, preset.controllers.get(name, {}))
    key = "Kp" if name == "pid" else "Lambda"
    out = []
    for i in range(n):
        g = dataclasses.replace(base, **{key: tuple((0.6 + 0.3 * i) * x
                                                   for x in getattr(base, key))})
        if i == 1:
            g = dataclasses.replace(g, tau_max_nm=(2e3, 1.5e3))
        out.append(g)
    return out


@pytest.mark.parametrize("name", LAWS)
def test_per_run_gains_run_as_n_single_gain_batches(name):
    preset, scenario = setup(name)
    seq = sequences(10 + LAWS.index(name), N_RUNS, TICKS)
    sets = gain_sets(preset, name, N_RUNS)
    batch = KitBatchLaw(preset, scenario, name, N_RUNS, gains=sets)
    dt = preset.dt_s
    got = np.array([batch.update(k * dt, *seq[k]) for k in range(TICKS)])  # (T, 2, N)
    for j in range(N_RUNS):
        one = KitBatchLaw(preset, scenario, name, 1, gains=sets[j])
        want = np.array([one.update(k * dt, *seq[k, :, j:j + 1]) for k in range(TICKS)])
        assert np.array_equal(got[:, :, j], want[:, :, 0]), (name, j)
        assert batch.saturation_count[j] == one.saturation_count[0], (name, j)
        assert (batch.tau_max_nm[0][j], batch.tau_max_nm[1][j]) == sets[j].tau_max_nm
    assert batch.saturation_count[1] > 0  # run 1's lowered limit clips
    # the gains matter: run 0 differs from run 2 fed the same measurements
    other = KitBatchLaw(preset, scenario, name, 1, gains=sets[2])
    again = np.array([other.update(k * dt, *seq[k, :, 0:1]) for k in range(TICKS)])
    assert not np.array_equal(again[:, :, 0], got[:, :, 0])


@pytest.mark.parametrize("name", LAWS)
def test_the_presets_own_gains_given_at_run_time_change_nothing(name):
    preset, scenario = setup(name)
    seq = sequences(20, 3, 200)
    g = gains_from_dict(name, preset.controllers.get(name, {}))
    plain = KitBatchLaw(preset, scenario, name, 3)
    given = KitBatchLaw(preset, scenario, name, 3, gains=g)
    dt = preset.dt_s
    for k in range(200):
        assert np.array_equal(plain.update(k * dt, *seq[k]), given.update(k * dt, *seq[k]))
    assert plain.tau_max_nm == tuple(x[0] for x in given.tau_max_nm)


def test_per_run_gains_of_the_wrong_count_or_law_are_refused():
    preset, scenario = setup("smc")
    sets = gain_sets(preset, "smc", 2)
    with pytest.raises(ValueError, match="one Gains or 3 of them"):
        KitBatchLaw(preset, scenario, "smc", 3, gains=sets)
    pid = gains_from_dict("pid", preset.controllers.get("pid", {}))
    with pytest.raises(ConfigError, match="the C law takes dspkit_smc_gains_t"):
        KitBatchLaw(preset, scenario, "smc", 2, gains=pid)
