"""``replay``: hold 0 inertial angle under a measured hull-motion file (CSV, see
docs/excitation.md), scaled to the platform; mu_theta over the second half of the run.

As the road, the hull attitude is rebased to zero at t = 0; a replay records what was
subtracted in its excitation_source (``rebased_by_rad``: summary.json ``excitation``), and
reads its file only up to the run's end (plus 1 s).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hil.controllers import HoldReference
from hil.errors import ConfigError

from . import checks
from .base import Field, Scenario, ScenarioKind, ScenarioSpec


class Replay(ScenarioKind):
    name = "replay"
    help = "replay: hold 0 under a measured hull-motion file"
    fields = (
        Field("excitation_path", None, "--excitation",
              "hull-motion file for --scenario replay (CSV, also gzip, semicolon or tab "
              "separated; schema: docs/excitation.md)",
              cli={"metavar": "FILE"}, factor="excitation", kind="str", check=checks.text),
        Field("excitation_scale", 1.0, "--excitation-scale",
              "scale applied to the replayed hull motion, > 0 (default: 1.0)",
              cli={"type": float}, factor="excitation_scale",
              check=checks.number(0.0, True)),
        Field("excitation_hold", False, "--excitation-hold",
              "replay: when --duration-s runs past the file's end, hold the hull at rest in "
              "its last attitude (default: refused)", cli={"action": "store_true"},
              from_cli=bool),
        Field("allow_gaps", False, "--allow-gaps",
              "replay: bridge gaps in the file's time (steps over 5x the median) by linear "
              "interpolation (default: refused)", cli={"action": "store_true"},
              from_cli=bool),
    )

    def check(self, spec: ScenarioSpec) -> None:
        if not spec.excitation_path:
            raise ConfigError("--scenario replay needs --excitation FILE (CSV, docs/excitation.md)")
        if not spec.excitation_scale > 0:
            raise ConfigError(f"--excitation-scale must be > 0, got {spec.excitation_scale}")

    def label(self, spec: ScenarioSpec) -> str:
        return f"replay-{Path(spec.excitation_path or '').stem}"

    def factor_files(self, values: Mapping[str, Any]) -> tuple[str, ...]:
        if values["excitation"] is None:
            raise ValueError("excitation must be a hull-motion CSV for scenario replay")
        return (values["excitation"],)

    def build(self, spec: ScenarioSpec, dt_s: float) -> Scenario:
        from plant.excitation import ExcitationError, covers, held, read_hull_motion

        try:
            # only what the run needs is read: memory flat in the file's length
            loaded = read_hull_motion(spec.excitation_path, dt_s, scale=spec.excitation_scale,
                                      allow_gaps=spec.allow_gaps, until_s=spec.duration_s)
            rebased_by = loaded.motion.rebasing_rad
            hull = loaded.motion.rebased()
            duration = spec.duration_s or float(hull.t_s[-1])
            hold_note = covers(loaded, duration, spec.excitation_hold)
            if hold_note:
                hull = held(hull, duration)
        except ExcitationError as exc:
            raise ConfigError(str(exc)) from None
        except OSError as exc:
            raise ConfigError(f"{spec.excitation_path}: cannot read: "
                              f"{exc.strerror or exc}") from None
        if duration <= 0:
            raise ConfigError(f"{spec.excitation_path}: the recording lasts 0 s")
        notes = loaded.notes + ((hold_note,) if hold_note else ())
        return Scenario(spec, duration, HoldReference(), hull, (duration / 2, duration), None,
                        None, notes, {**loaded.source, "notes": list(notes),
                                      "rebased_by_rad": rebased_by})

    def constants(self, spec: ScenarioSpec) -> list[tuple[str, Any, str | None, str]]:
        return [("replay.file", str(spec.excitation_path), None,
                 "the hull-motion file replayed")]
