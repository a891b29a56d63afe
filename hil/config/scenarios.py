"""Test scenarios: what the gun is told to do and what the hull does meanwhile.

- ``step``: Eq. 16, 0 -> 0.2 rad azimuth and 0 -> 0.1 rad elevation at t = 2 s, to 10 s.
- ``road``: hold 0 inertial angle while the hull drives over an ISO 8608 road of class D or
  E (any of A-H accepted) at 20 or 30 km/h; Eq. 17's mu_theta is taken over 6-10 s.
- ``replay``: hold 0 inertial angle under a measured hull-motion file (CSV, see
  docs/excitation.md), scaled to the platform; mu_theta over the second half of the run.

The metric window of Eq. 17 is 6-10 s in the paper for the road tests; we use the same
window for the step test (the paper does not say which it used there).

"Hold 0 inertial angle" holds the direction the gun had at t = 0: the hull attitude is
rebased to zero at t = 0 (HullMotion.rebased). Without it the hull's initial attitude
(up to ~20 mrad on road E) would count as error, though the controllers' angle estimate,
started from the encoders, cannot see it (a real stabilizer is switched on and holds).
A replay records what was subtracted in its excitation_source (``rebased_by_rad``:
summary.json ``excitation``), and reads its file only up to the run's end (plus 1 s).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.controllers import HoldReference, Reference, StepReference
from hil.errors import ConfigError
from plant.excitation import HullMotion

SCENARIOS = ("step", "road", "replay")
ROAD_CLASSES = tuple("ABCDEFGH")


@dataclass(frozen=True)
class ScenarioSpec:
    """What the command line asked for, validated; `build` turns it into a Scenario."""

    name: str = "step"
    road_class: str = "D"
    speed_kmh: float = 20.0
    excitation_path: str | None = None
    excitation_scale: float = 1.0
    duration_s: float | None = None
    seed: int = 0
    excitation_hold: bool = False  # replay: hold the file's last sample past its end
    allow_gaps: bool = False  # replay: bridge gaps in the file by linear interpolation

    def __post_init__(self) -> None:
        if self.name not in SCENARIOS:
            raise ConfigError(
                f"--scenario must be one of {', '.join(SCENARIOS)}, got {self.name!r}"
            )
        if self.road_class not in ROAD_CLASSES:
            raise ConfigError(f"--road-class must be one of A-H, got {self.road_class!r}")
        if not 0 < self.speed_kmh <= 120:
            raise ConfigError(f"--speed-kmh must be in (0, 120], got {self.speed_kmh}")
        if self.name == "replay" and not self.excitation_path:
            raise ConfigError("--scenario replay needs --excitation FILE (CSV, docs/excitation.md)")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ConfigError(f"--duration-s must be > 0, got {self.duration_s}")
        if not self.excitation_scale > 0:
            raise ConfigError(f"--excitation-scale must be > 0, got {self.excitation_scale}")

    @property
    def label(self) -> str:
        if self.name == "road":
            return f"road-{self.road_class}-{self.speed_kmh:g}kmh"
        if self.name == "replay":
            return f"replay-{Path(self.excitation_path or '').stem}"
        return self.name


@dataclass(frozen=True)
class Scenario:
    """A runnable scenario.

    Attributes
    ----------
    reference : the inertial reference (``sample(t_s)``, ``reference(t_s)``), rad.
    excitation : the hull motion, or None (static hull).
    window_s : (start, end) of Eq. 17's mean-absolute-error window.
    step_time_s, step_rad : the step command (settling and overshoot refer to it), or None.
    """

    spec: ScenarioSpec
    duration_s: float
    reference: Reference
    excitation: HullMotion | None
    window_s: tuple[float, float]
    step_time_s: float | None
    step_rad: tuple[float, float] | None
    notes: tuple[str, ...] = ()  # what was done to the excitation (replay), one line each
    excitation_source: dict[str, Any] | None = None  # the replayed file (summary.json)


STEP_TIME_S = 2.0
STEP_RAD = (0.2, 0.1)  # Eq. 16


def build(spec: ScenarioSpec, dt_s: float) -> Scenario:
    """Build the reference and the hull excitation of ``spec`` at the plant rate."""
    if spec.name == "step":
        duration = spec.duration_s or 10.0
        return Scenario(
            spec, duration, StepReference(STEP_TIME_S, STEP_RAD[0], STEP_RAD[1]), None,
            _window(duration), STEP_TIME_S, STEP_RAD,
        )
    if spec.name == "road":
        from plant.road import hull_motion

        duration = spec.duration_s or 10.0
        hull = hull_motion(
            spec.road_class, spec.speed_kmh, duration + 2 * dt_s, dt_s, spec.seed
        ).rebased()
        return Scenario(spec, duration, HoldReference(), hull, _window(duration), None, None)
    # replay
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
        raise ConfigError(f"{spec.excitation_path}: cannot read: {exc.strerror or exc}") from None
    if duration <= 0:
        raise ConfigError(f"{spec.excitation_path}: the recording lasts 0 s")
    notes = loaded.notes + ((hold_note,) if hold_note else ())
    return Scenario(spec, duration, HoldReference(), hull, (duration / 2, duration), None, None,
                    notes, {**loaded.source, "notes": list(notes),
                            "rebased_by_rad": rebased_by})


def _window(duration_s: float) -> tuple[float, float]:
    """Eq. 17's 6-10 s window, shrunk to the last 40 % for runs shorter than 10 s."""
    if duration_s >= 10.0:
        return (6.0, 10.0)
    return (0.6 * duration_s, duration_s)


def spec_from_args(args: Any) -> ScenarioSpec:
    """ScenarioSpec from argparse options (see hil.cli.main)."""
    kwargs: dict[str, Any] = {
        "name": args.scenario,
        "road_class": args.road_class.upper(),
        "speed_kmh": args.speed_kmh,
        "excitation_path": args.excitation,
        "excitation_scale": args.excitation_scale,
        "duration_s": args.duration_s,
        "seed": args.seed,
        "excitation_hold": bool(getattr(args, "excitation_hold", False)),
        "allow_gaps": bool(getattr(args, "allow_gaps", False)),
    }
    return ScenarioSpec(**kwargs)
