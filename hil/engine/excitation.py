"""Each case's excitation for the batched engine: one road per case, stacked for BatchPlant."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from plant.batch import HullMotionBatch, road_hull_motions

from .case import EngineCase

__all__ = ["road_hulls"]


def road_hulls(cases: Sequence[EngineCase], dt_s: float, duration_s: float) -> HullMotionBatch:
    """Each case's road (hil.config.scenarios' hull for scenario road, rebased), stacked.

    One :func:`plant.batch.road_hull_motions` per road class and speed among the cases.
    """
    by: dict[tuple[str, float], list[int]] = defaultdict(list)
    for i, c in enumerate(cases):
        by[(c.road_class, c.speed_kmh)].append(i)
    samples: np.ndarray | None = None
    t_s: np.ndarray | None = None
    for (road_class, speed), idx in by.items():
        hb = road_hull_motions(road_class, speed, duration_s + 2 * dt_s, dt_s,
                               [cases[i].seed for i in idx])
        if samples is None:
            t_s = hb.t_s
            samples = np.empty((t_s.size, 7, len(cases)))
        samples[:, :, idx] = hb.samples
        del hb
    assert samples is not None and t_s is not None
    for ch in (0, 3):  # HullMotion.rebased: yaw and pitch zero at t = 0
        samples[:, ch, :] -= samples[0, ch, :].copy()
    return HullMotionBatch(t_s, samples)
