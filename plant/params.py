"""Typed, validated plant parameters and the two presets, ``PAPER`` and ``BENCH``.

Every dataclass is frozen and validates itself in ``__post_init__``; a bad value raises
:class:`ParamError` (a ``ValueError``) whose message starts with the key, says what was expected
and what was got: ``"gear_ratio must be > 0, got -3"``. :func:`params_from_dict` builds a
:class:`PlantParams` from nested dicts (YAML) and prefixes the dotted path, giving
``"actuator.az.gear_ratio must be > 0, got -3"``; unknown keys are rejected by dotted path.

SI units everywhere; the unit is in every field name.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any

INF = math.inf


class ParamError(ValueError):
    """A parameter failed validation. ``key`` is the (dotted) key, ``problem`` the rest."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(f"{key} {problem}")
        self.key = key
        self.problem = problem


def _num(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamError(key, f"must be a number, got {value!r}")
    if math.isnan(value):
        raise ParamError(key, "must be a number, got nan")
    return float(value)


def _pos(key: str, value: float, allow_inf: bool = False) -> None:
    if not value > 0 or (value == INF and not allow_inf):
        raise ParamError(key, f"must be > 0{' (inf allowed)' if allow_inf else ' and finite'}, "
                              f"got {value:g}")


def _nonneg(key: str, value: float, allow_inf: bool = False) -> None:
    if not value >= 0 or (value == INF and not allow_inf):
        raise ParamError(key, f"must be >= 0{'' if allow_inf else ' and finite'}, got {value:g}")


def _finite(key: str, value: float) -> None:
    if not math.isfinite(value):
        raise ParamError(key, f"must be finite, got {value:g}")


def _coerce_floats(obj: Any) -> None:
    """Turn int fields annotated ``float`` into floats (frozen-safe) and reject non-numbers."""
    for f in dataclasses.fields(obj):
        if f.type in ("float", float):
            object.__setattr__(obj, f.name, _num(f.name, getattr(obj, f.name)))


@dataclass(frozen=True)
class BodyParams:
    """Eq. 1 bodies: turret = disc (m1, radius R1), gun = uniform rod (m2, length R2) pivoted
    at the turret edge, so the gun's centre of mass is at ``l_cm_m = R2/2``."""

    m1_kg: float
    m2_kg: float
    r1_m: float
    r2_m: float
    g_m_s2: float = 9.80

    def __post_init__(self) -> None:
        _coerce_floats(self)
        for k in ("m1_kg", "m2_kg", "r1_m", "r2_m"):
            _pos(k, getattr(self, k))
        _nonneg("g_m_s2", self.g_m_s2)

    @property
    def l_cm_m(self) -> float:
        """Trunnion to gun centre of mass, m (uniform rod: R2/2, as Eq. 1's G2 assumes)."""
        return 0.5 * self.r2_m


@dataclass(frozen=True)
class AxisFrictionParams:
    """Smooth Stribeck friction on the relative joint rate v:
    F = viscous·v + [coulomb + (static − coulomb)·exp(−(v/stribeck)²)]·tanh(v/smoothing).
    tanh replaces sgn so that fixed-step RK4 does not chatter at v = 0."""

    viscous_nm_s_rad: float = 0.0
    coulomb_nm: float = 0.0
    static_nm: float = 0.0
    stribeck_rad_s: float = 0.01
    smoothing_rad_s: float = 1e-3

    def __post_init__(self) -> None:
        _coerce_floats(self)
        for k in ("viscous_nm_s_rad", "coulomb_nm", "static_nm"):
            _nonneg(k, getattr(self, k))
        if self.static_nm < self.coulomb_nm:
            raise ParamError("static_nm", f"must be >= coulomb_nm ({self.coulomb_nm:g}), "
                                          f"got {self.static_nm:g}")
        _pos("stribeck_rad_s", self.stribeck_rad_s, allow_inf=True)
        _pos("smoothing_rad_s", self.smoothing_rad_s)


@dataclass(frozen=True)
class FrictionParams:
    az: AxisFrictionParams = field(default_factory=AxisFrictionParams)
    el: AxisFrictionParams = field(default_factory=AxisFrictionParams)


@dataclass(frozen=True)
class BacklashParams:
    """Azimuth gear backlash as a dead zone on the joint-referred shaft twist Δ = θm − q1:
    τ = k·(Δ − α·sgn Δ) + c·(θ̇m − q̇1) for |Δ| > α, else 0 (α = ``half_gap_rad``)."""

    enabled: bool = False
    half_gap_rad: float = 0.0
    stiffness_nm_rad: float = 1.0
    damping_nm_s_rad: float = 0.0

    def __post_init__(self) -> None:
        _coerce_floats(self)
        if not isinstance(self.enabled, bool):
            raise ParamError("enabled", f"must be true or false, got {self.enabled!r}")
        _nonneg("half_gap_rad", self.half_gap_rad)
        _pos("stiffness_nm_rad", self.stiffness_nm_rad)
        _nonneg("damping_nm_s_rad", self.damping_nm_s_rad)


@dataclass(frozen=True)
class AzimuthActuatorParams:
    """Servo motor + reducer. Joint torque = gear_ratio·efficiency·motor torque; the rotor
    inertia appears at the joint as gear_ratio²·rotor_inertia (lossless)."""

    gear_ratio: float = 1.0
    efficiency: float = 1.0
    rotor_inertia_kg_m2: float = 0.0
    motor_torque_max_nm: float = INF
    lag_s: float = 0.0
    backlash: BacklashParams = field(default_factory=BacklashParams)

    def __post_init__(self) -> None:
        _coerce_floats(self)
        _pos("gear_ratio", self.gear_ratio)
        if not 0 < self.efficiency <= 1:
            raise ParamError("efficiency", f"must be in (0, 1], got {self.efficiency:g}")
        _nonneg("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2)
        _pos("motor_torque_max_nm", self.motor_torque_max_nm, allow_inf=True)
        _nonneg("lag_s", self.lag_s)
        if self.backlash.enabled and self.rotor_inertia_kg_m2 <= 0:
            raise ParamError("rotor_inertia_kg_m2", "must be > 0 when backlash.enabled (the "
                                                    f"motor side needs a mass), got "
                                                    f"{self.rotor_inertia_kg_m2:g}")

    @property
    def reflected_inertia_kg_m2(self) -> float:
        return self.gear_ratio**2 * self.rotor_inertia_kg_m2

    @property
    def joint_torque_max_nm(self) -> float:
        return self.gear_ratio * self.efficiency * self.motor_torque_max_nm


@dataclass(frozen=True)
class LinkageParams:
    """Cylinder linkage: attachment points at distances a (on the gun) and b (on the turret)
    from the trunnion, angle φ = φ0 + q2 between them at the trunnion. Cylinder length
    L = √(a² + b² − 2ab·cos φ), torque arm r = a·b·sin φ / L (= dL/dq2)."""

    a_m: float
    b_m: float
    phi0_rad: float

    def __post_init__(self) -> None:
        _coerce_floats(self)
        _pos("a_m", self.a_m)
        _pos("b_m", self.b_m)
        if not 0 < self.phi0_rad < math.pi:
            raise ParamError("phi0_rad", f"must be in (0, pi), got {self.phi0_rad:g}")


@dataclass(frozen=True)
class ElevationActuatorParams:
    """Electric cylinder: servo motor driving a ball screw of ``lead_m`` per revolution.
    Cylinder force F = 2π·screw_efficiency·T_motor / lead; joint torque = F·r(q2).
    ``linkage=None`` means an ideal joint-torque source (the PAPER preset): joint torque =
    screw_efficiency·T_motor, reflected inertia = rotor inertia; lead_m and force_max_n are
    then not used."""

    lead_m: float = 0.01
    screw_efficiency: float = 1.0
    rotor_inertia_kg_m2: float = 0.0
    motor_torque_max_nm: float = INF
    force_max_n: float = INF
    lag_s: float = 0.0
    linkage: LinkageParams | None = None

    def __post_init__(self) -> None:
        _coerce_floats(self)
        _pos("lead_m", self.lead_m)
        if not 0 < self.screw_efficiency <= 1:
            raise ParamError("screw_efficiency",
                             f"must be in (0, 1], got {self.screw_efficiency:g}")
        _nonneg("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2)
        _pos("motor_torque_max_nm", self.motor_torque_max_nm, allow_inf=True)
        _pos("force_max_n", self.force_max_n, allow_inf=True)
        _nonneg("lag_s", self.lag_s)


@dataclass(frozen=True)
class ActuatorParams:
    az: AzimuthActuatorParams = field(default_factory=AzimuthActuatorParams)
    el: ElevationActuatorParams = field(default_factory=ElevationActuatorParams)


EQUILIBRATOR_KINDS = ("spring", "mass")


@dataclass(frozen=True)
class EquilibratorParams:
    """Gravity compensation of the gun, leaving a residual unbalance fraction ``unbalance``.

    - ``spring``: a spring/gas equilibrator between turret and gun. It knows the relative
      angle only and supplies (1 − u)·m2·l_cm·g·cos q2; hull pitch and a_z are not balanced.
    - ``mass``: a counter-mass riding on the gun. It supplies (1 − u)·m2·l_cm·(g + a_z)·
      cos(q2 + θ), i.e. the gun's effective centre-of-mass offset becomes u·l_cm.
    """

    enabled: bool = False
    unbalance: float = 0.05
    kind: str = "spring"

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParamError("enabled", f"must be true or false, got {self.enabled!r}")
        object.__setattr__(self, "unbalance", _num("unbalance", self.unbalance))
        if not 0 <= self.unbalance <= 1:
            raise ParamError("unbalance", f"must be in [0, 1], got {self.unbalance:g}")
        if self.kind not in EQUILIBRATOR_KINDS:
            raise ParamError("kind", f"must be one of {EQUILIBRATOR_KINDS}, got {self.kind!r}")


@dataclass(frozen=True)
class TravelParams:
    """Elevation hard end stops on the relative angle q2 (±inf: none). At a stop the
    position is clamped, the outward velocity killed and a hit counted."""

    el_min_rad: float = math.radians(-9.0)  # Leopard 2 public spec (PAPER-NOTES)
    el_max_rad: float = math.radians(20.0)  # Leopard 2 public spec (PAPER-NOTES)

    def __post_init__(self) -> None:
        _coerce_floats(self)
        if not self.el_min_rad < self.el_max_rad:
            raise ParamError("el_max_rad", f"must be > el_min_rad ({self.el_min_rad:g}), "
                                           f"got {self.el_max_rad:g}")


@dataclass(frozen=True)
class SensorAxisParams:
    """Encoder on the relative angle (``encoder_bits`` per revolution, 0 = ideal) and a gyro
    on the inertial rate (white noise std per sample, constant bias)."""

    encoder_bits: int = 0
    gyro_noise_std_rad_s: float = 0.0
    gyro_bias_rad_s: float = 0.0

    def __post_init__(self) -> None:
        b = self.encoder_bits
        if isinstance(b, bool) or not isinstance(b, int) or not 0 <= b <= 48:
            raise ParamError("encoder_bits", f"must be an integer in 0..48 (0 = ideal), got {b!r}")
        object.__setattr__(self, "gyro_noise_std_rad_s",
                           _num("gyro_noise_std_rad_s", self.gyro_noise_std_rad_s))
        object.__setattr__(self, "gyro_bias_rad_s", _num("gyro_bias_rad_s", self.gyro_bias_rad_s))
        _nonneg("gyro_noise_std_rad_s", self.gyro_noise_std_rad_s)
        _finite("gyro_bias_rad_s", self.gyro_bias_rad_s)

    @property
    def encoder_lsb_rad(self) -> float:
        """Quantisation step, rad (0.0 when ideal)."""
        return 2.0 * math.pi / 2**self.encoder_bits if self.encoder_bits else 0.0


@dataclass(frozen=True)
class SensorParams:
    az: SensorAxisParams = field(default_factory=SensorAxisParams)
    el: SensorAxisParams = field(default_factory=SensorAxisParams)
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ParamError("seed", f"must be an integer, got {self.seed!r}")


@dataclass(frozen=True)
class DisturbanceParams:
    """Constant τd of Eq. 1 per axis, N·m (on the left-hand side, as printed)."""

    tau_az_nm: float = 0.0
    tau_el_nm: float = 0.0

    def __post_init__(self) -> None:
        _coerce_floats(self)
        _finite("tau_az_nm", self.tau_az_nm)
        _finite("tau_el_nm", self.tau_el_nm)


@dataclass(frozen=True)
class PlantParams:
    body: BodyParams
    friction: FrictionParams = field(default_factory=FrictionParams)
    actuator: ActuatorParams = field(default_factory=ActuatorParams)
    equilibrator: EquilibratorParams = field(default_factory=EquilibratorParams)
    travel: TravelParams = field(default_factory=TravelParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)

    def __post_init__(self) -> None:
        lk = self.actuator.el.linkage
        if lk is not None:
            # The torque arm must stay positive over the travel (φ in (0, π)).
            lo = lk.phi0_rad + max(self.travel.el_min_rad, -math.pi)
            hi = lk.phi0_rad + min(self.travel.el_max_rad, math.pi)
            if lo <= 0 or hi >= math.pi:
                raise ParamError("actuator.el.linkage.phi0_rad",
                                 "must keep phi0 + q2 inside (0, pi) over the elevation travel, "
                                 f"got phi0 + q2 in [{lo:g}, {hi:g}]")


# --------------------------------------------------------------------------------------------
# Presets

# The paper's plant exactly (Sec. 3.2): Eq. 1 with no friction, ideal actuators (ratio 1, no
# limits, no lag, no rotor inertia), ideal sensors, no equilibrator, τd = 0. The end stops stay
# at −9°…+20°: the paper's step (q_d2 = 0.1 rad = 5.7°) never reaches them.
PAPER = PlantParams(
    body=BodyParams(m1_kg=5200.00, m2_kg=2088.15, r1_m=1.05, r2_m=5.12, g_m_s2=9.80),
)

# The physically consistent bench platform: same bodies, real drives. # estimate = engineering
# estimate (PAPER-NOTES.md), not a sourced measurement.
BENCH = PlantParams(
    body=BodyParams(m1_kg=5200.00, m2_kg=2088.15, r1_m=1.05, r2_m=5.12, g_m_s2=9.80),  # paper
    friction=FrictionParams(
        # turret ring bearing + gear mesh, PAPER-NOTES: 10²–10³ N·m  # estimate
        az=AxisFrictionParams(viscous_nm_s_rad=200.0, coulomb_nm=600.0, static_nm=900.0,
                              stribeck_rad_s=0.01, smoothing_rad_s=1e-3),
        # trunnion bearings + cylinder seals/screw  # estimate
        el=AxisFrictionParams(viscous_nm_s_rad=100.0, coulomb_nm=300.0, static_nm=450.0,
                              stribeck_rad_s=0.01, smoothing_rad_s=1e-3),
    ),
    actuator=ActuatorParams(
        az=AzimuthActuatorParams(
            gear_ratio=500.0,            # PAPER-NOTES: reducer N ≈ 500  # estimate
            efficiency=0.9,              # planetary + ring gear  # estimate
            rotor_inertia_kg_m2=0.01,    # ~100 N·m servo motor rotor  # estimate
            motor_torque_max_nm=110.0,   # PAPER-NOTES ≈ 105 N·m ⇒ 49.5 kN·m joint  # estimate
            lag_s=1.5e-3,                # current loop, PAPER-NOTES 1–2 ms  # estimate
            # off by default; when enabled: ±0.5 mrad at the turret, shaft ~14 Hz  # estimate
            backlash=BacklashParams(enabled=False, half_gap_rad=5e-4,
                                    stiffness_nm_rad=2e7, damping_nm_s_rad=2e4),
        ),
        el=ElevationActuatorParams(
            lead_m=0.010,                # PAPER-NOTES: ball-screw lead ~10 mm  # estimate
            screw_efficiency=0.9,        # ball screw  # estimate
            rotor_inertia_kg_m2=0.005,   # motor rotor + screw  # estimate
            motor_torque_max_nm=150.0,   # ⇒ ≈ 42 kN·m joint at q2 = 0  # estimate
            force_max_n=80_000.0,        # cylinder rating ⇒ ≈ 40 kN·m at q2 = 0  # estimate
            lag_s=1.5e-3,                # current loop, PAPER-NOTES 1–2 ms  # estimate
            # r(0) ≈ 0.50 m (PAPER-NOTES lever ~0.5 m ⇒ ratio 2πr/lead ≈ 314)  # estimate
            linkage=LinkageParams(a_m=0.52, b_m=1.30, phi0_rad=math.radians(70.0)),
        ),
    ),
    # residual unbalance ~5 % (PAPER-NOTES)  # estimate
    equilibrator=EquilibratorParams(enabled=True, unbalance=0.05, kind="spring"),
    travel=TravelParams(),  # −9° … +20°, Leopard 2 public spec
    sensors=SensorParams(
        # 20 bit/rev encoders (PAPER-NOTES 20–24 bit); FOG-class gyro: ARW 0.05 °/√h ⇒
        # 4.6e-4 rad/s per sample at 1 kHz, turn-on bias 5 °/h = 2.4e-5 rad/s  # estimate
        az=SensorAxisParams(encoder_bits=20, gyro_noise_std_rad_s=4.6e-4,
                            gyro_bias_rad_s=2.4e-5),
        el=SensorAxisParams(encoder_bits=20, gyro_noise_std_rad_s=4.6e-4,
                            gyro_bias_rad_s=-2.4e-5),
        seed=0,
    ),
    disturbance=DisturbanceParams(),
)


# --------------------------------------------------------------------------------------------
# From nested dicts (YAML)


def _field_class(cls: type, name: str) -> type | None:
    """The dataclass type of field ``name`` of ``cls`` (unwrapping ``X | None``), else None."""
    hint = typing.get_type_hints(cls)[name]
    for cand in (hint, *typing.get_args(hint)):
        if dataclasses.is_dataclass(cand):
            return cand  # type: ignore[return-value]
    return None


def _optional(cls: type, name: str) -> bool:
    """Field ``name`` of ``cls`` may be None (``X | None``)."""
    return type(None) in typing.get_args(typing.get_type_hints(cls)[name])


def _build(cls: type, base: Any, d: Any, path: str) -> Any:
    if not isinstance(d, dict):
        raise ParamError(path, f"must be a mapping, got {d!r}")
    names = [f.name for f in dataclasses.fields(cls)]
    changes: dict[str, Any] = {}
    for key, value in d.items():
        dotted = f"{path}.{key}" if path else str(key)
        if key not in names:
            raise ParamError(dotted, f"is not a known key (expected one of {', '.join(names)})")
        sub = _field_class(cls, key)
        if sub is None:
            changes[key] = value
        elif isinstance(value, dict):
            cur = getattr(base, key) if base is not None else None
            changes[key] = _build(sub, cur, value, dotted)
        elif value is None and _optional(cls, key):
            changes[key] = None  # e.g. linkage: null, the ideal joint-torque source
        else:  # a section given as a number, a list, ...: it would fail far from here
            none = " or null" if _optional(cls, key) else ""
            raise ParamError(dotted, f"must be a mapping{none}, got {value!r}")
    try:
        if base is None:
            return cls(**changes)
        return dataclasses.replace(base, **changes)
    except ParamError as e:
        key = e.key if e.key.startswith(path + ".") or not path else f"{path}.{e.key}"
        raise ParamError(key, e.problem) from None
    except TypeError as e:  # a required field missing when building from None
        raise ParamError(path or "params", f"is incomplete: {e}") from None


def params_from_dict(d: dict[str, Any], base: PlantParams = BENCH) -> PlantParams:
    """Overlay nested dict ``d`` on ``base``; errors name the dotted key (``actuator.az.x``)."""
    return _build(PlantParams, base, d, "")
