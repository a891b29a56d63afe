"""What every command that runs a scenario shares: its options, its run directory, its summary."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.controllers import registry as controllers


def add_run_options(p: argparse.ArgumentParser, *, controller: bool = True) -> None:
    """Options shared by every command that runs a scenario."""
    g = p.add_argument_group("scenario")
    g.add_argument(
        "--preset",
        default="bench",
        help="preset name in configs/presets/ or a YAML path (default: bench; "
        "paper-literal = the paper's numbers as printed)",
    )
    g.add_argument(
        "--scenario",
        default="step",
        choices=("step", "road", "replay"),
        help="step: Eq. 16 step command; road: hold 0 on an ISO 8608 road; "
        "replay: hold 0 under a measured hull-motion CSV (default: step)",
    )
    g.add_argument(
        "--road-class",
        default="D",
        metavar="A-H",
        help="ISO 8608 road class for --scenario road (default: D)",
    )
    g.add_argument(
        "--speed-kmh",
        type=float,
        default=20.0,
        help="vehicle speed for --scenario road (default: 20)",
    )
    g.add_argument(
        "--excitation",
        metavar="CSV",
        help="hull-motion file for --scenario replay (schema: docs/excitation.md)",
    )
    g.add_argument(
        "--excitation-scale",
        type=float,
        default=1.0,
        help="scale applied to the replayed hull motion (default: 1.0)",
    )
    g.add_argument(
        "--duration-s",
        type=float,
        default=None,
        help="run length (default: 10 s, or the replay file's length)",
    )
    g.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the road profile and the gyro noise (default: 0)",
    )
    g.add_argument(
        "--mismatch",
        default=None,
        metavar="SPEC",
        help="scale the plant's truth, not the controllers' model: e.g. inertia=1.3,"
        "friction=2,unbalance=3 (also lag=K, gyro_bias=K; or a YAML file of these keys; "
        "hil/config/mismatch.py says what each means); replaces the preset's mismatch "
        "section. The software DSP never sees it (its model is the preset's model section), "
        "so hil dsp accepts it and changes nothing",
    )
    if controller:
        g.add_argument(
            "--controller",
            default="smc_rbf",
            choices=controllers.NAMES,
            help="software controller (default: smc_rbf; smc_rbf_paper = the paper's network "
            "as printed)",
        )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="run directory to write (default: runs/<command>-<scenario>-<time>)",
    )


def default_out(command: str, label: str) -> Path:
    import time

    return Path("runs") / f"{command}-{label}-{time.strftime('%Y%m%d-%H%M%S')}"


def print_summary(summary: dict, out: Path) -> None:
    """A few readable lines about a finished run."""

    def fmt(v: object, unit: str = "", scale: float = 1.0) -> str:
        if v is None:
            return "n/a"
        return f"{float(v) * scale:.4g}{unit}"

    print(
        f"{summary.get('mode', 'run')}: preset={summary['preset']} scenario={summary['scenario']} "
        f"controller={summary['controller']} ended={summary['ended']}"
    )
    for axis in ("az", "el"):
        m = (summary.get("metrics") or {}).get(axis) or {}
        print(
            f"  {axis}: settling {fmt(m.get('settling_time_s'), ' s')}, overshoot "
            f"{fmt(m.get('overshoot'), ' %', 100)}, peak torque "
            f"{fmt(m.get('peak_torque_nm'), ' N*m')}, "
            f"mu_theta {fmt(m.get('mean_abs_error_rad'), ' mrad', 1e3)}"
        )
    loop = summary.get("loop")
    if loop:
        print(
            f"  loop: {loop.get('ticks')} ticks, overruns {loop.get('overruns')}, "
            f"jitter p99.9 {fmt(loop.get('tick_late_us', {}).get('p99.9'), ' us')}, "
            f"rtt p99 {fmt(loop.get('rtt_us', {}).get('p99'), ' us')}, "
            f"rejected {sum(loop.get('rejected', {}).values())}"
        )
    print(f"  written: {out}/summary.json, {out}/signals.csv")


