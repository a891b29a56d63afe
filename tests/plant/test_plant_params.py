"""Parameter validation, dict overlays and the presets' derived numbers."""

from __future__ import annotations

import dataclasses
import math

import pytest

from plant.actuators import el_joint_torque_max_nm
from plant.params import (
    BENCH,
    PAPER,
    AzimuthActuatorParams,
    BodyParams,
    ParamError,
    params_from_dict,
)


def test_leaf_validation_names_key_expected_and_got():
    with pytest.raises(ValueError, match=r"^gear_ratio must be > 0 and finite, got -3$"):
        AzimuthActuatorParams(gear_ratio=-3)


def test_dict_overlay_error_has_dotted_key():
    with pytest.raises(ParamError, match=r"^actuator\.az\.gear_ratio must be > 0.*got -3$"):
        params_from_dict({"actuator": {"az": {"gear_ratio": -3}}})


@pytest.mark.parametrize("d, key", [
    ({"bodyy": {}}, "bodyy"),
    ({"body": {"mass_kg": 1}}, "body.mass_kg"),
    ({"actuator": {"el": {"linkage": {"c_m": 1}}}}, "actuator.el.linkage.c_m"),
    ({"friction": {"az": {"coulomb": 3}}}, "friction.az.coulomb"),
])
def test_unknown_keys_rejected_by_dotted_key(d, key):
    with pytest.raises(ParamError, match=r"is not a known key") as e:
        params_from_dict(d)
    assert e.value.key == key


@pytest.mark.parametrize("d, key", [
    ({"body": {"m1_kg": "heavy"}}, "body.m1_kg"),
    ({"friction": {"el": {"static_nm": 1.0}}}, "friction.el.static_nm"),
    ({"sensors": {"az": {"encoder_bits": 2.5}}}, "sensors.az.encoder_bits"),
    ({"equilibrator": {"kind": "magic"}}, "equilibrator.kind"),
    ({"travel": {"el_min_rad": 1.0, "el_max_rad": 0.0}}, "travel.el_max_rad"),
    ({"actuator": {"el": {"linkage": {"phi0_rad": 3.1}}}}, "actuator.el.linkage.phi0_rad"),
    ({"actuator": {"az": {"efficiency": 1.5}}}, "actuator.az.efficiency"),
])
def test_bad_values_rejected_by_dotted_key(d, key):
    with pytest.raises(ParamError) as e:
        params_from_dict(d)
    assert e.value.key == key
    assert "got" in str(e.value)


def test_overlay_changes_only_what_is_given():
    p = params_from_dict({"body": {"m2_kg": 2000}, "travel": {"el_max_rad": 1.0}})
    assert p.body.m2_kg == 2000.0 and p.body.m1_kg == BENCH.body.m1_kg
    assert p.travel.el_max_rad == 1.0
    assert p.actuator == BENCH.actuator
    # a None field (PAPER has no linkage) can be filled from a dict
    q = params_from_dict({"actuator": {"el": {"linkage": {"a_m": 0.5, "b_m": 1.2,
                                                          "phi0_rad": 1.2}}}}, base=PAPER)
    assert q.actuator.el.linkage is not None and q.actuator.el.linkage.a_m == 0.5


def test_paper_preset_is_the_printed_plant():
    assert PAPER.body == BodyParams(5200.0, 2088.15, 1.05, 5.12, 9.80)
    az, el = PAPER.actuator.az, PAPER.actuator.el
    assert (az.gear_ratio, az.efficiency, az.rotor_inertia_kg_m2, az.lag_s) == (1, 1, 0, 0)
    assert az.motor_torque_max_nm == math.inf and el.motor_torque_max_nm == math.inf
    assert el.linkage is None and el.rotor_inertia_kg_m2 == 0 and el.lag_s == 0
    assert not PAPER.equilibrator.enabled and not az.backlash.enabled
    assert PAPER.sensors.az.encoder_lsb_rad == 0.0 and PAPER.sensors.el.gyro_noise_std_rad_s == 0
    for f in dataclasses.fields(PAPER.friction.az):
        if f.name in ("viscous_nm_s_rad", "coulomb_nm", "static_nm"):
            assert getattr(PAPER.friction.az, f.name) == 0.0


def test_bench_joint_torque_limits_in_the_expected_ranges():
    # brief: azimuth 45–55 kN·m, elevation 30–50 kN·m, inside the CAN ±65 000 N·m
    assert 45e3 <= BENCH.actuator.az.joint_torque_max_nm <= 55e3
    for deg in (-9.0, 0.0, 20.0):
        tmax = el_joint_torque_max_nm(math.radians(deg), BENCH.actuator.el)
        assert 30e3 <= tmax <= 50e3, (deg, tmax)
    # equivalent elevation ratio 2π·r/lead near 314 (PAPER-NOTES)
    lk = BENCH.actuator.el.linkage
    assert lk is not None
    a, b, phi = lk.a_m, lk.b_m, lk.phi0_rad
    r0 = a * b * math.sin(phi) / math.sqrt(a * a + b * b - 2 * a * b * math.cos(phi))
    assert 280 <= 2 * math.pi * r0 / BENCH.actuator.el.lead_m <= 350
