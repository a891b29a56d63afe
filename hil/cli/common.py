"""What every command that runs a scenario shares: its options, their checks, its run
directory. Every flag does what it says or is refused with one line (exit 2)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import sys
from pathlib import Path
from typing import Any

from hil.cli.console import print_summary
from hil.controllers import registry as controllers
from hil.controllers.plugins import GROUP
from hil.errors import ConfigError

__all__ = ["add_run_options", "add_scenario_options", "check_controller", "check_ticks",
           "default_out", "prepare_out", "preset_from_args", "print_summary", "scenario_spec"]

MAX_DURATION_S = 86_400.0  # a day: a longer --duration-s is a typo (or milliseconds)
# bytes one tick costs on disk, to refuse a run the disk cannot hold before it starts
BYTES_PER_ROW = {".csv": 420, ".parquet": 130, ".mf4": 90}
TRAFFIC_BYTES_PER_TICK = 200  # candump -L lines of three frames


def add_run_options(p: argparse.ArgumentParser, *, controller: bool = True,
                    out: bool = True) -> None:
    """Options shared by every command that runs a scenario."""
    g = p.add_argument_group("scenario")
    g.add_argument("--preset", default="bench",
                   help="preset name in configs/presets/ or a YAML path (default: bench; "
                        "paper-literal = the paper's numbers as printed)")
    g.add_argument("--allow-implausible", action="store_true",
                   help="run a plant outside the plausible ranges of docs/plant.md (another "
                        "tank's numbers; also allow_implausible: true in the preset); each "
                        "value outside is still said on stderr")
    add_scenario_options(g)
    g.add_argument("--duration-s", type=float, default=None,
                   help="run length, at most a day (default: 10 s, or the replay file's "
                        "length)")
    g.add_argument("--rate-hz", type=float, default=None,
                   help="loop rate (default: the preset's, 1000)")
    g.add_argument("--seed", type=int, default=0,
                   help="seed of the road profile and the gyro noise (default: 0)")
    g.add_argument("--mismatch", default=None, metavar="SPEC",
                   help="scale the plant's truth, not the controllers' model: e.g. inertia=1.3,"
                        "friction=2,unbalance=3 (also lag=K, gyro_bias=K; or a YAML file of "
                        "these keys; hil/config/mismatch.py says what each means); replaces the "
                        "preset's mismatch section. The software DSP never sees it (its model "
                        "is the preset's model section)")
    if controller:
        g.add_argument("--controller", default="smc_rbf", metavar="NAME",
                       help=f"software controller: {', '.join(controllers.NAMES)}, an entry "
                            f"point of {GROUP}, or module:Class (a Controller subclass on "
                            "PYTHONPATH; docs/controllers.md) (default: smc_rbf; "
                            "smc_rbf_paper = the paper's network as printed)")
    if out:
        g = p.add_argument_group("run directory")
        g.add_argument("--out", metavar="DIR", default=None,
                       help="run directory to write, new or empty (default: "
                            "runs/<command>-<scenario>-<time>)")
        g.add_argument("--force", action="store_true",
                       help="clear --out first if it holds an earlier run")
        g.add_argument("--signals", default="signals.csv", metavar="NAME",
                       help="file name of the per-tick signals; the format by suffix: .csv "
                            "(default), .parquet (parquet extra), .mf4 (ASAM MDF 4, mdf "
                            "extra): both ~3-5x smaller than CSV")


def add_scenario_options(g: Any) -> None:
    """``--scenario`` and every registered scenario's flags (hil/config/scenarios/)."""
    from hil.config import scenarios

    g.add_argument("--scenario", default=scenarios.DEFAULT, choices=scenarios.names(),
                   help="; ".join(k.help for k in scenarios.REGISTRY.values())
                        + f" (default: {scenarios.DEFAULT})")
    for f in scenarios.fields():
        kwargs = dict(f.cli)
        kwargs.setdefault("default", None)
        g.add_argument(f.flag, help=f.help, **kwargs)


def check_controller(args: argparse.Namespace, *, c_port_flag: str | None = None) -> None:
    """``--controller`` resolves (hil/controllers/registry.py), before anything is written;
    with ``c_port_flag`` (the ``--dsp-impl c`` given) it must also have a C port."""
    from hil.run.factory import resolve_controller

    resolve_controller(args.controller)
    if c_port_flag is not None:
        try:
            controllers.c_port(args.controller)
        except ValueError as exc:
            python = c_port_flag.replace(" c", " python")
            raise ConfigError(f"{c_port_flag}: {exc}: it runs on the Python DSP "
                              f"({python})") from None


def scenario_spec(args: argparse.Namespace) -> Any:
    """The ScenarioSpec of the options, refusing the ones the scenario would ignore."""
    from hil.config import scenarios

    d = args.duration_s
    if d is not None and not (math.isfinite(d) and 0 < d <= MAX_DURATION_S):
        raise ConfigError(f"--duration-s must be a number of seconds in (0, "
                          f"{MAX_DURATION_S:g}], got {d:g}")
    chosen = scenarios.kind(args.scenario)
    own = {f.name for f in chosen.fields}
    for k in scenarios.REGISTRY.values():
        given = [f.flag for f in k.fields if f.name not in own and getattr(args, f.dest, None)
                 not in (None, False)]
        if given:
            raise ConfigError(f"{given[0]} is for --scenario {k.name}, not --scenario "
                              f"{args.scenario} (it would be ignored)")
    return scenarios.spec_from_args(args)


def check_ticks(duration_s: float, rate_hz: float) -> None:
    """Refuse a run shorter than one tick: it would make none and exit 0 as if it ran."""
    if duration_s * rate_hz < 1.0 - 1e-9:
        raise ConfigError(f"--duration-s {duration_s:g} is shorter than one tick at "
                          f"{rate_hz:g} Hz ({1.0 / rate_hz:g} s): the run would make no tick")


def preset_from_args(args: argparse.Namespace) -> Any:
    """The preset with ``--mismatch`` (the plant side's only) and ``--rate-hz`` applied."""
    from hil.config.preset import RATE_HZ_RANGE, load_preset, with_mismatch

    preset = with_mismatch(load_preset(args.preset, getattr(args, "allow_implausible", False)),
                           getattr(args, "mismatch", None))
    for line in preset.implausible:  # allowed, and said
        print(f"hil: note: allowed implausible value: {line}", file=sys.stderr)
    if args.rate_hz is not None:
        lo, hi = RATE_HZ_RANGE
        if not lo <= args.rate_hz <= hi:
            raise ConfigError(f"--rate-hz must be in [{lo:g}, {hi:g}], got {args.rate_hz:g}")
        preset = dataclasses.replace(preset, rate_hz=float(args.rate_hz))
    return preset


def default_out(command: str, label: str) -> Path:
    import time

    return Path("runs") / f"{command}-{label}-{time.strftime('%Y%m%d-%H%M%S')}"


def _looks_like_a_run(path: Path) -> bool:
    entries = list(path.iterdir())
    return (any(e.name in ("summary.json", "events.jsonl") for e in entries)
            and all(e.is_file() for e in entries))


def prepare_out(args: argparse.Namespace, command: str, label: str, *, duration_s: float,
                rate_hz: float, traffic: bool) -> Path:
    """The run directory, new or empty, writable, with room for the run; one line if not.

    A directory holding an earlier run is refused (its report and figures would describe
    that run) unless ``--force``, which clears it; one that holds anything else is never
    cleared.
    """
    out = Path(args.out) if args.out else default_out(command, label)
    where = f"--out {out}"
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{where}: exists and is not a directory")
    for parent in out.parents:
        if parent.exists() and not parent.is_dir():
            raise ConfigError(f"{where}: {parent} is a file, not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not args.force:
            raise ConfigError(f"{where} is not empty (an earlier run?): give --force to clear "
                              "it, or another --out")
        if not _looks_like_a_run(out):
            raise ConfigError(f"{where}: --force clears only a run directory (summary.json "
                              "or events.jsonl, no sub-directories); this holds other things")
        for entry in out.iterdir():
            entry.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"{where}: cannot write there: {exc.strerror or exc}") from None
    suffix = Path(getattr(args, "signals", "signals.csv")).suffix.lower()
    ticks = duration_s * rate_hz
    need = ticks * (BYTES_PER_ROW.get(suffix, 420) + (TRAFFIC_BYTES_PER_TICK if traffic else 0))
    free = shutil.disk_usage(out).free
    if need > free:
        raise ConfigError(f"{where}: the run needs ~{need / 1e9:.3g} GB ({ticks:.0f} ticks), "
                          f"{free / 1e9:.3g} GB are free there: a shorter --duration-s, "
                          "--signals signals.mf4 or another --out")
    return out
