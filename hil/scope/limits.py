"""The torque limits the scope draws: the run's controller's ``tau_max_nm`` in its preset.

The run directory does not record the limits, so they are looked up from what summary.json
names (``preset``, ``controller``); a preset that cannot be found here (a file elsewhere, a
summary not written yet) or a controller without ``tau_max_nm`` gives None: the page then
draws no limit lines rather than wrong ones.
"""

from __future__ import annotations

import logging
from typing import Any

from hil.config.preset import load_preset
from hil.errors import HilError

log = logging.getLogger(__name__)


def torque_limits_nm(summary: dict[str, Any]) -> tuple[float, float] | None:
    """(azimuth, elevation) joint torque limits of the run's controller, or None."""
    preset_name, controller = summary.get("preset"), summary.get("controller")
    if not isinstance(preset_name, str) or not isinstance(controller, str):
        return None
    try:
        preset = load_preset(preset_name)
    except HilError as exc:
        log.info("no torque limits drawn: %s", exc)
        return None
    tau_max = (preset.controllers.get(controller) or {}).get("tau_max_nm")
    try:
        az, el = (float(v) for v in tau_max)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return None
    return az, el
