"""``road``: hold 0 inertial angle while the hull drives over an ISO 8608 road of class D
or E (any of A-H accepted) at 20 or 30 km/h; Eq. 17's mu_theta is taken over 6-10 s.

"Hold 0 inertial angle" holds the direction the gun had at t = 0: the hull attitude is
rebased to zero at t = 0 (HullMotion.rebased). Without it the hull's initial attitude
(up to ~20 mrad on road E) would count as error, though the controllers' angle estimate,
started from the encoders, cannot see it (a real stabilizer is switched on and holds).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from hil.controllers import HoldReference
from hil.errors import ConfigError
from plant.batch import HullMotionBatch, road_hull_motions

from . import checks
from .base import Field, Scenario, ScenarioKind, ScenarioSpec, window

ROAD_CLASSES = tuple("ABCDEFGH")
MAX_SPEED_KMH = 120.0


class Road(ScenarioKind):
    name = "road"
    help = "road: hold 0 on an ISO 8608 road"
    per_case_hull = True
    fields = (
        Field("road_class", "D", "--road-class",
              "ISO 8608 road class for --scenario road (default: D)",
              cli={"metavar": "A-H"}, from_cli=str.upper, factor="road_class", kind="str",
              check=checks.choice(ROAD_CLASSES), per_case=True),
        Field("speed_kmh", 20.0, "--speed-kmh",
              "vehicle speed for --scenario road (default: 20)",
              cli={"type": float}, factor="speed_kmh",
              check=checks.number(0.0, True, top=MAX_SPEED_KMH), per_case=True),
    )

    def check(self, spec: ScenarioSpec) -> None:
        if spec.road_class not in ROAD_CLASSES:
            raise ConfigError(f"--road-class must be one of A-H, got {spec.road_class!r}")
        if not 0 < spec.speed_kmh <= MAX_SPEED_KMH:
            raise ConfigError(f"--speed-kmh must be in (0, 120], got {spec.speed_kmh}")

    def label(self, spec: ScenarioSpec) -> str:
        return f"road-{spec.road_class}-{spec.speed_kmh:g}kmh"

    def build(self, spec: ScenarioSpec, dt_s: float) -> Scenario:
        from plant.road import hull_motion

        duration = spec.duration_s or 10.0
        hull = hull_motion(
            spec.road_class, spec.speed_kmh, duration + 2 * dt_s, dt_s, spec.seed
        ).rebased()
        return Scenario(spec, duration, HoldReference(), hull, window(duration), None, None)

    def batched_hull(self, specs: Sequence[ScenarioSpec], dt_s: float,
                     duration_s: float) -> HullMotionBatch:
        """Each run's road (:meth:`build`'s hull, rebased), stacked: one
        :func:`plant.batch.road_hull_motions` per road class and speed among them."""
        by: dict[tuple[str, float], list[int]] = defaultdict(list)
        for i, s in enumerate(specs):
            by[(s.road_class, s.speed_kmh)].append(i)
        samples: np.ndarray | None = None
        t_s: np.ndarray | None = None
        for (road_class, speed), idx in by.items():
            hb = road_hull_motions(road_class, speed, duration_s + 2 * dt_s, dt_s,
                                   [specs[i].seed for i in idx])
            if samples is None:
                t_s = hb.t_s
                samples = np.empty((t_s.size, 7, len(specs)))
            samples[:, :, idx] = hb.samples
            del hb
        assert samples is not None and t_s is not None
        for ch in (0, 3):  # HullMotion.rebased: yaw and pitch zero at t = 0
            samples[:, ch, :] -= samples[0, ch, :].copy()
        return HullMotionBatch(t_s, samples)

    def hull_samples(self, spec: ScenarioSpec, dt_s: float) -> int:
        return int((spec.duration_s or 10.0) / dt_s) + 3

    def constants(self, spec: ScenarioSpec) -> list[tuple[str, Any, str | None, str]]:
        return [("road.class", spec.road_class, None, "ISO 8608 road class"),
                ("road.speed_kmh", spec.speed_kmh, "km/h", "vehicle speed"),
                ("road.seed", spec.seed, None, "seed of the road profile")]
