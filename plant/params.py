"""Typed, validated plant parameters and the two presets, ``PAPER`` and ``BENCH``.

Every dataclass is frozen and validates itself in ``__post_init__``: each field is one
``paramspec.param`` declaration (bounds, unit, doc: the one dialect of the project's
parameters, from which docs/parameters.md's plant table is generated too), then the rules
between fields. A bad value raises :class:`ParamError` (a ``ValueError``) whose message
starts with the key, says what was expected and what was got:
``"gear_ratio must be > 0 and finite, got -3"``. :func:`params_from_dict` builds a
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

from paramspec import SpecError, known_keys, nested_class, param, validate

INF = math.inf


class ParamError(SpecError):
    """A parameter failed validation. ``key`` is the (dotted) key, ``problem`` the rest."""


def _pos(unit: str, doc: str, default: Any = dataclasses.MISSING, inf: str = "bound") -> Any:
    """A number > 0 (finite unless ``inf="allow"``)."""
    return param(default, low=0.0, low_strict=True, inf=inf, unit=unit, doc=doc)


def _nonneg(unit: str, doc: str, default: Any = 0.0) -> Any:
    """A finite number >= 0."""
    return param(default, low=0.0, inf="bound", unit=unit, doc=doc)


def _efficiency(doc: str) -> Any:
    return param(1.0, low=0.0, low_strict=True, high=1.0, inf="bound", doc=doc)


def _flag(doc: str) -> Any:
    return param(False, kind="flag", doc=doc)


class _Checked:
    """Validates the declared fields (paramspec), then :meth:`_check`, the rules between
    fields; a bad value raises :class:`ParamError` naming the field."""

    def __post_init__(self) -> None:
        try:
            validate(self)
        except SpecError as e:
            raise ParamError(e.key, e.problem) from None
        self._check()

    def _check(self) -> None:
        """Rules between fields; none by default."""


@dataclass(frozen=True)
class BodyParams(_Checked):
    """Eq. 1 bodies: turret = disc (m1, radius R1), gun = uniform rod (m2, length R2) pivoted
    at the turret edge, so the gun's centre of mass is at ``l_cm_m = R2/2``."""

    m1_kg: float = _pos("kg", "turret mass m1 (Eq. 1's disc)")
    m2_kg: float = _pos("kg", "gun mass m2 (Eq. 1's rod)")
    r1_m: float = _pos("m", "turret radius R1")
    r2_m: float = _pos("m", "gun length R2")
    g_m_s2: float = _nonneg("m/s²", "gravity (0 turns it off)", 9.80)

    @property
    def l_cm_m(self) -> float:
        """Trunnion to gun centre of mass, m (uniform rod: R2/2, as Eq. 1's G2 assumes)."""
        return 0.5 * self.r2_m


@dataclass(frozen=True)
class AxisFrictionParams(_Checked):
    """Smooth Stribeck friction on the relative joint rate v:
    F = viscous·v + [coulomb + (static − coulomb)·exp(−(v/stribeck)²)]·tanh(v/smoothing).
    tanh replaces sgn so that fixed-step RK4 does not chatter at v = 0."""

    viscous_nm_s_rad: float = _nonneg("N·m·s/rad", "viscous friction")
    coulomb_nm: float = _nonneg("N·m", "Coulomb friction")
    static_nm: float = _nonneg("N·m", "static friction (>= coulomb_nm)")
    stribeck_rad_s: float = _pos("rad/s", "Stribeck velocity (inf: the static level at "
                                 "every speed)", 0.01, inf="allow")
    smoothing_rad_s: float = _pos("rad/s", "the tanh that stands for sgn at v = 0", 1e-3)

    def _check(self) -> None:
        if self.static_nm < self.coulomb_nm:
            raise ParamError("static_nm", f"must be >= coulomb_nm ({self.coulomb_nm:g}), "
                                          f"got {self.static_nm:g}")


@dataclass(frozen=True)
class FrictionParams:
    az: AxisFrictionParams = field(default_factory=AxisFrictionParams)
    el: AxisFrictionParams = field(default_factory=AxisFrictionParams)


@dataclass(frozen=True)
class BacklashParams(_Checked):
    """Azimuth gear backlash as a dead zone on the joint-referred shaft twist Δ = θm − q1:
    τ = k·(Δ − α·sgn Δ) + c·(θ̇m − q̇1) for |Δ| > α, else 0 (α = ``half_gap_rad``)."""

    enabled: bool = _flag("backlash on (needs rotor_inertia_kg_m2 > 0)")
    half_gap_rad: float = _nonneg("rad", "backlash half gap α")
    stiffness_nm_rad: float = _pos("N·m/rad", "shaft stiffness k", 1.0)
    damping_nm_s_rad: float = _nonneg("N·m·s/rad", "shaft damping c")


@dataclass(frozen=True)
class AzimuthActuatorParams(_Checked):
    """Servo motor + reducer. Joint torque = gear_ratio·efficiency·motor torque; the rotor
    inertia appears at the joint as gear_ratio²·rotor_inertia (lossless)."""

    gear_ratio: float = _pos("", "reducer ratio N (1 = direct drive)", 1.0)
    efficiency: float = _efficiency("reducer efficiency")
    rotor_inertia_kg_m2: float = _nonneg("kg·m²", "motor rotor inertia (at the joint: N²·J)")
    motor_torque_max_nm: float = _pos("N·m", "motor torque limit (inf: unlimited)", INF,
                                      inf="allow")
    lag_s: float = _nonneg("s", "current-loop lag")
    backlash: BacklashParams = field(default_factory=BacklashParams)

    def _check(self) -> None:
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
class LinkageParams(_Checked):
    """Cylinder linkage: attachment points at distances a (on the gun) and b (on the turret)
    from the trunnion, angle φ = φ0 + q2 between them at the trunnion. Cylinder length
    L = √(a² + b² − 2ab·cos φ), torque arm r = a·b·sin φ / L (= dL/dq2)."""

    a_m: float = _pos("m", "cylinder's point on the gun, from the trunnion")
    b_m: float = _pos("m", "cylinder's point on the turret, from the trunnion")
    phi0_rad: float = param(low=0.0, low_strict=True, high=math.pi, high_strict=True,
                            unit="rad", doc="angle φ0 between them at q2 = 0")


@dataclass(frozen=True)
class ElevationActuatorParams(_Checked):
    """Electric cylinder: servo motor driving a ball screw of ``lead_m`` per revolution.
    Cylinder force F = 2π·screw_efficiency·T_motor / lead; joint torque = F·r(q2).
    ``linkage=None`` means an ideal joint-torque source (the PAPER preset): joint torque =
    screw_efficiency·T_motor, reflected inertia = rotor inertia; lead_m and force_max_n are
    then not used."""

    lead_m: float = _pos("m", "ball-screw lead per revolution", 0.01)
    screw_efficiency: float = _efficiency("screw efficiency")
    rotor_inertia_kg_m2: float = _nonneg("kg·m²", "motor rotor and screw inertia")
    motor_torque_max_nm: float = _pos("N·m", "motor torque limit (inf: unlimited)", INF,
                                      inf="allow")
    force_max_n: float = _pos("N", "cylinder force rating (inf: unlimited)", INF, inf="allow")
    lag_s: float = _nonneg("s", "current-loop lag")
    linkage: LinkageParams | None = None


@dataclass(frozen=True)
class ActuatorParams:
    az: AzimuthActuatorParams = field(default_factory=AzimuthActuatorParams)
    el: ElevationActuatorParams = field(default_factory=ElevationActuatorParams)


EQUILIBRATOR_KINDS = ("spring", "mass")


@dataclass(frozen=True)
class EquilibratorParams(_Checked):
    """Gravity compensation of the gun, leaving a residual unbalance fraction ``unbalance``.

    - ``spring``: a spring/gas equilibrator between turret and gun. It knows the relative
      angle only and supplies (1 − u)·m2·l_cm·g·cos q2; hull pitch and a_z are not balanced.
    - ``mass``: a counter-mass riding on the gun. It supplies (1 − u)·m2·l_cm·(g + a_z)·
      cos(q2 + θ), i.e. the gun's effective centre-of-mass offset becomes u·l_cm.
    """

    enabled: bool = _flag("equilibrator on")
    unbalance: float = param(0.05, low=0.0, high=1.0, inf="bound",
                             doc="residual unbalance fraction u")
    kind: str = param("spring", kind="choice", choices=EQUILIBRATOR_KINDS,
                      doc="spring (relative angle only) or counter-mass")


@dataclass(frozen=True)
class TravelParams(_Checked):
    """Elevation hard end stops on the relative angle q2 (±inf: none). At a stop the
    position is clamped, the outward velocity killed and a hit counted."""

    # Leopard 2 public spec (PAPER-NOTES)
    el_min_rad: float = param(math.radians(-9.0), inf="allow", unit="rad",
                              doc="lower end stop (-inf: none)")
    el_max_rad: float = param(math.radians(20.0), inf="allow", unit="rad",
                              doc="upper end stop (inf: none), > el_min_rad")

    def _check(self) -> None:
        if not self.el_min_rad < self.el_max_rad:
            raise ParamError("el_max_rad", f"must be > el_min_rad ({self.el_min_rad:g}), "
                                           f"got {self.el_max_rad:g}")


@dataclass(frozen=True)
class SensorAxisParams(_Checked):
    """Encoder on the relative angle (``encoder_bits`` per revolution, 0 = ideal) and a gyro
    on the inertial rate (white noise std per sample, constant bias)."""

    encoder_bits: int = param(0, kind="integer", low=0, high=48, hint="0 = ideal",
                              unit="bit/rev", doc="encoder resolution")
    gyro_noise_std_rad_s: float = _nonneg("rad/s", "gyro white noise, std per sample")
    gyro_bias_rad_s: float = param(0.0, unit="rad/s", doc="gyro bias, constant")

    @property
    def encoder_lsb_rad(self) -> float:
        """Quantisation step, rad (0.0 when ideal)."""
        return 2.0 * math.pi / 2**self.encoder_bits if self.encoder_bits else 0.0


@dataclass(frozen=True)
class SensorParams(_Checked):
    az: SensorAxisParams = field(default_factory=SensorAxisParams)
    el: SensorAxisParams = field(default_factory=SensorAxisParams)
    seed: int = param(0, kind="integer", doc="seed of the gyro noise")


@dataclass(frozen=True)
class DisturbanceParams(_Checked):
    """Constant τd of Eq. 1 per axis, N·m (on the left-hand side, as printed)."""

    tau_az_nm: float = param(0.0, unit="N·m", doc="constant τd, azimuth")
    tau_el_nm: float = param(0.0, unit="N·m", doc="constant τd, elevation")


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


def _optional(cls: type, name: str) -> bool:
    """Field ``name`` of ``cls`` may be None (``X | None``)."""
    return type(None) in typing.get_args(typing.get_type_hints(cls)[name])


def _build(cls: type, base: Any, d: Any, path: str) -> Any:
    if not isinstance(d, dict):
        raise ParamError(path, f"must be a mapping, got {d!r}")
    try:
        known_keys(d, [f.name for f in dataclasses.fields(cls)], path)
    except SpecError as e:
        raise ParamError(e.key, e.problem) from None
    changes: dict[str, Any] = {}
    for key, value in d.items():
        dotted = f"{path}.{key}" if path else str(key)
        sub = nested_class(cls, key)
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
    except SpecError as e:
        key = e.key if e.key.startswith(path + ".") or not path else f"{path}.{e.key}"
        raise ParamError(key, e.problem) from None
    except TypeError as e:  # a required field missing when building from None
        raise ParamError(path or "params", f"is incomplete: {e}") from None


def params_from_dict(d: dict[str, Any], base: PlantParams = BENCH) -> PlantParams:
    """Overlay nested dict ``d`` on ``base``; errors name the dotted key (``actuator.az.x``)."""
    return _build(PlantParams, base, d, "")
