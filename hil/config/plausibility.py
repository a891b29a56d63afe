"""The policy on implausible plants: refused in one line unless the user says otherwise.

The ranges and their reasons are plant/plausible.py's (docs/plant.md, "Plausible ranges");
this module turns its findings into the configuration's one-line errors and says how to
run anyway: ``--allow-implausible`` on every command that takes ``--preset``, or
``allow_implausible: true`` in the preset (what reaches a sweep's cases and the DSP's own
copy of the preset). An allowed finding is kept on the preset (``Preset.implausible``) for
the console to say, never dropped.
"""

from __future__ import annotations

from plant.params import PlantParams
from plant.plausible import ImplausibleError, check_plausible

__all__ = ["OVERRIDE", "check_plant"]

#: how to run an implausible plant anyway (the end of every refusal)
OVERRIDE = ("docs/plant.md lists the ranges; allow_implausible: true in the preset (or "
            "--allow-implausible on hil sim/loop/run/dsp) runs it anyway")


def check_plant(params: PlantParams, allow: bool, context: str = "") -> tuple[str, ...]:
    """The findings of ``params`` as lines (``context`` first, e.g. ``"with mismatch
    inertia=100, "``); ``ValueError`` with the first and :data:`OVERRIDE` unless ``allow``."""
    try:
        found = check_plausible(params, allow)
    except ImplausibleError as exc:
        raise ValueError(f"{context}plant.{exc.finding.message()}; {OVERRIDE}") from None
    return tuple(f"{context}plant.{f.message()}" for f in found)
