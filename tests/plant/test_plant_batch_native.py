"""BatchPlant's C kernel (plant/batch/c/batch_plant.c): equal to the scalar Plant (the
parametrised tests of test_plant_batch.py), independent of the batch a plant is in, and a
one-line error where it cannot be built."""

from __future__ import annotations

import numpy as np
import pytest
from plant_helpers import sine_pitch

from plant import BENCH, Plant, params_from_dict
from plant.batch import BatchPlant, native, spread_params
from plant.batch import batch_plant as batch_plant_module


def _run(plist, hulls, kernel, ticks=800):
    batch = BatchPlant(plist, dt_s=1e-3, excitation=hulls, kernel=kernel)
    n = len(plist)
    idx = np.array([p.body.m2_kg for p in plist])  # commands are a function of the plant
    for i in range(ticks):
        t1 = 3e4 * np.sin(i / 37.0 + idx)
        t2 = 2e4 * np.cos(i / 23.0 + idx) - 8e4 * (i > 150)
        batch.step(t1, t2)
    tr = batch.truth()
    assert tr.q_az_rad.shape == (n,)
    return np.stack([tr.q_az_rad, tr.q_el_rad, tr.dq_az_rad_s, tr.dq_el_rad_s, tr.tau_az_nm,
                     tr.tau_el_nm, tr.motor_az_rad]), batch


@pytest.mark.parametrize("kernel", ["c", "c-scalar"])
@pytest.mark.parametrize("backlash", [False, True])
def test_a_plant_gives_the_same_bits_in_any_batch(kernel, backlash):
    """Lanes never mix: plant j's numbers are the same alone, in a short last block, or at
    another place of a bigger batch (a sweep case must not depend on its chunk)."""
    base = params_from_dict({"actuator": {"az": {"backlash": {"enabled": backlash}}}})
    plist = spread_params(base, 7, rel=0.3, seed=5)
    hulls = [sine_pitch(0.02 * (1 + 0.2 * j), 0.6 + 0.3 * j, 0.5, 1e-3, yaw_amp_rad=0.01,
                        accel_z_amp=1.0) for j in range(7)]
    full, batch = _run(plist, hulls, kernel)
    assert batch.saturations_el.sum() > 0 and batch.end_stop_hits.sum() > 0
    for order in ([3], [6, 5], [2, 0, 1, 4, 3], [5, 6, 0, 1, 2, 3, 4]):
        part, _ = _run([plist[j] for j in order], [hulls[j] for j in order], kernel)
        np.testing.assert_array_equal(part, full[:, order])


@pytest.mark.parametrize("lanes", [1, 4, 8])
def test_every_build_this_cpu_runs_equals_the_scalar_plant(lanes, cap_lanes):
    """STABILIZER_NATIVE_LANES caps the build; each one this CPU runs is the scalar plant
    within 1e-9 (the one-lane build to the bit). This machine has AVX-512 and AVX2, so all
    three run here (BENCHMARKS.md's figures are of the widest)."""
    cap_lanes(lanes)
    plist = spread_params(BENCH, 5, rel=0.3, seed=8)
    hulls = [sine_pitch(0.02, 0.8 + 0.2 * j, 0.5, 1e-3, yaw_amp_rad=0.01) for j in range(5)]
    batch = BatchPlant(plist, dt_s=1e-3, excitation=hulls, kernel="c")
    assert batch._native is not None and batch._native.lanes == lanes
    plants = [Plant(p, dt_s=1e-3, excitation=h) for p, h in zip(plist, hulls, strict=True)]
    for i in range(300):
        cmd = 2e4 * np.sin(i / 30.0 + np.arange(5))
        batch.step(cmd, -cmd)
        for j, p in enumerate(plants):
            p.step(float(cmd[j]), float(-cmd[j]))
    tr = batch.truth()
    for j, p in enumerate(plants):
        ref = p.truth()
        for name in ("q_az_rad", "q_el_rad", "dq_az_rad_s", "tau_el_nm"):
            got, want = getattr(tr, name)[j], getattr(ref, name)
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12), name
            if lanes == 1:
                assert got == want, name


def test_no_compiler_is_one_line_and_auto_falls_back_to_numpy(monkeypatch, tmp_path):
    monkeypatch.setattr(native, "find_compiler", lambda: None)
    src = tmp_path / "k.c"
    src.write_text("int k(void) { return 1; }\n")
    with pytest.raises(native.NativeUnavailable, match="no C compiler") as exc:
        native.load_library(src)
    assert "\n" not in str(exc.value)
    monkeypatch.setattr(batch_plant_module, "native_available", lambda: False)
    assert BatchPlant(BENCH, n=2, kernel="auto").kernel == "numpy"


def test_a_compiler_error_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("STABILIZER_NATIVE_BUILD", str(tmp_path / "build"))
    src = tmp_path / "broken.c"
    src.write_text("int broken(void) { return }\n")
    with pytest.raises(native.NativeUnavailable, match="failed building broken.c") as exc:
        native.load_library(src)
    assert "\n" not in str(exc.value)
    assert not list((tmp_path / "build").rglob("*.so"))  # no half-written library left


def test_builds_are_cached_by_content(tmp_path, monkeypatch):
    monkeypatch.setenv("STABILIZER_NATIVE_BUILD", str(tmp_path / "build"))
    src = tmp_path / "one.c"
    src.write_text("int one(void) { return 1; }\n")
    assert native.load_library(src).one() == 1
    src.write_text("int one(void) { return 2; }\n")
    native.load_library.cache_clear()
    assert native.load_library(src).one() == 2
    assert len(list((tmp_path / "build").rglob("one.so"))) == 2  # one per content


def test_bad_kernel_name_is_refused():
    with pytest.raises(ValueError, match="kernel must be one of"):
        BatchPlant(BENCH, n=2, kernel="fortran")


@pytest.mark.parametrize("noisy", [False, True])
def test_the_c_measurement_is_the_numpy_one(noisy):
    """Encoders quantised and gyros (q̇ + ḣ) in C, noise added by BatchPlant: the numpy
    kernel's measurement, with and without gyro noise and bias (the same draws)."""
    sensors = {"az": {"encoder_bits": 14}, "el": {"encoder_bits": 0}}
    if noisy:
        sensors["az"].update(gyro_noise_std_rad_s=1e-3, gyro_bias_rad_s=2e-4)
    else:
        for ax in ("az", "el"):
            sensors[ax].update(gyro_noise_std_rad_s=0.0, gyro_bias_rad_s=0.0)
    base = params_from_dict({"sensors": sensors})
    plist = spread_params(base, 5, rel=0.2, seed=3)
    hulls = [sine_pitch(0.02, 1.0 + 0.1 * j, 0.3, 1e-3, yaw_amp_rad=0.01) for j in range(5)]
    a = BatchPlant(plist, dt_s=1e-3, excitation=hulls, kernel="c", seed=4)
    b = BatchPlant(plist, dt_s=1e-3, excitation=hulls, kernel="numpy", seed=4)
    for i in range(200):
        cmd = 1e4 * np.sin(i / 20.0 + np.arange(5))
        a.step(cmd, cmd)
        b.step(cmd, cmd)
        ma, mb = a.measure(), b.measure()
        for name in ("q_az_rad", "q_el_rad", "omega_az_rad_s", "omega_el_rad_s"):
            np.testing.assert_allclose(getattr(ma, name), getattr(mb, name), rtol=1e-9,
                                       atol=1e-12, err_msg=name)
    counts = ma.q_az_rad / plist[0].sensors.az.encoder_lsb_rad
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # whole encoder counts
    assert np.abs(counts).max() > 10  # and the axis moved
