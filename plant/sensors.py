"""Sensor models shared by :class:`plant.Plant` (floats) and :class:`plant.batch.BatchPlant`
(arrays): the encoder's quantiser (docs/plant.md, Sensors).

Gyros read the inertial rate q̇ + ḣ plus bias plus white noise; the noise is drawn by each
wrapper (``random.Random`` for one plant, a numpy generator for a batch), so the two noise
sequences differ by design.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def quantise(xp: Any, x: Any, lsb: Any) -> Any:
    """Mid-tread encoder quantiser round(x/LSB)·LSB (half counts round up), in the unit of x.

    ``lsb`` 0 is an ideal encoder (x returned as it is). ``x`` a float with ``math`` or an
    array with ``numpy``; with arrays ``lsb`` may also be an array, one LSB per plant, 0
    where that plant's encoder is ideal.
    """
    if not isinstance(lsb, np.ndarray):
        return xp.floor(x / lsb + 0.5) * lsb if lsb > 0 else x
    ideal = lsb <= 0
    safe = xp.where(ideal, 1.0, lsb)
    return xp.where(ideal, x, xp.floor(x / safe + 0.5) * safe)
