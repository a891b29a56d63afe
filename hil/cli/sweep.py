"""``hil sweep SPEC.yaml``: a campaign of closed-loop cases (hil.campaign.sweep)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hil.errors import ConfigError
from hil.run.interrupt import stop_on_signals

DESCRIPTION = """\
Run every case of a campaign file (factors as a grid, a seeded random sample, or both;
configs/sweeps/) as batched closed loops on all cores of this machine or on a Dask
cluster, writing one row per case (results.csv, results.parquet), summary.md and figures.
An interrupted campaign (Ctrl-C, SIGINT or SIGTERM: exit 130) continues with --resume DIR
(finished cases are not run again)."""

EPILOG = """\
examples:
  hil sweep configs/sweeps/smoke.yaml --dry-run       cases and estimated time
  hil sweep configs/sweeps/robustness.yaml --out runs/robust
  hil sweep --resume runs/robust                      continue an interrupted campaign
  hil sweep SPEC --executor dask                      a LocalCluster on this machine
  hil sweep SPEC --executor dask --scheduler tcp://10.0.0.5:8786
  hil sweep SPEC --kernel numpy                       the numpy plant (the laws stay C)
"""


def cmd_sweep(args: argparse.Namespace) -> int:
    from hil.campaign.sweep import campaign
    from hil.campaign.sweep.progress import format_duration
    from hil.campaign.sweep.spec import load_spec
    from hil.engine import executors

    # the options first, and for --dry-run too: a dry run must not pass what a run refuses
    executors.check_options(args.executor, scheduler=args.scheduler, workers=args.workers)
    if args.resume is not None:
        out = Path(args.resume)
        spec = load_spec(args.spec) if args.spec else campaign.spec_of_directory(out)
    elif args.spec:
        spec = load_spec(args.spec)
        out = Path(args.out) if args.out else Path("runs") / (
            f"sweep-{spec.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    else:
        raise ConfigError("hil sweep needs a SPEC file (or --resume DIR)")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise ConfigError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    campaign.check_kernel(args.kernel)
    if args.dry_run:
        workers = args.workers or (executors.cores() if args.executor == "local" else 0)
        est = campaign.estimate(spec if args.chunk_size is None else _with_chunk(
            spec, args.chunk_size), workers or executors.cores(), kernel=args.kernel)
        by = ", ".join(f"{k} {v}" for k, v in est["by_controller"].items())
        rates = ", ".join(f"{k} {v:.3g}" for k, v in est["rates_plant_steps_per_s"].items())
        print(f"{spec.path}: {est['cases']} cases ({by}) in {est['chunks']} chunks, "
              f"{est['plant_steps']:.3g} plant-steps")
        print(f"  measured here: {rates} plant-steps/s per worker (one chunk-sized batch); "
              f"roads about {est['roads_s']:.3g} s")
        print(f"  estimated time: about {format_duration(est['estimated_s'])} on "
              f"{est['workers']} worker{'s' * (est['workers'] != 1)}")
        for note in est["notes"]:
            print(f"  note: {note}")
        return 0
    cases = spec.cases()  # every case valid before anything starts
    # SIGINT and SIGTERM stop the campaign the same way, also where SIGINT came in ignored
    # (a background job, nohup): the workers stop, the journal keeps every finished case
    with stop_on_signals(_interrupt), executors.make_executor(
            args.executor, scheduler=args.scheduler, workers=args.workers) as ex:
        print(f"sweep {spec.name}: {spec.n_cases} cases -> {out} ({ex.describe()})",
              file=sys.stderr)
        try:
            res = campaign.run_sweep(spec, out, ex, resume=args.resume is not None,
                                     engine=args.engine, chunk_size=args.chunk_size,
                                     figures=not args.no_figures, cases=cases,
                                     kernel=args.kernel)
        except KeyboardInterrupt:
            print(f"hil: interrupted; the finished cases are in {out}/journal.csv, "
                  f"hil sweep --resume {out} continues", file=sys.stderr)
            return 130
    print(f"sweep {spec.name}: {res.cases} cases ({res.skipped} already done, {res.ran} run "
          f"in {res.chunks} chunks) in {res.wall_s:.1f} s")
    if res.note:
        print(f"  note: {res.note}")
    for note in res.notes:
        print(f"  note: {note}")
    print("  written: " + ", ".join(res.files[:4]) + (" and figures/" if len(res.files) > 4
                                                      else ""))
    return 0


def _interrupt(signal_name: str) -> None:
    raise KeyboardInterrupt(signal_name)


def _with_chunk(spec, chunk_size: int):  # noqa: ANN001, ANN202
    import dataclasses

    return dataclasses.replace(spec, chunk_size=chunk_size)


def register(sub: argparse._SubParsersAction) -> None:
    from hil.campaign.sweep.campaign import KERNELS
    from hil.engine import ENGINES
    from hil.engine.executors import EXECUTORS

    p = sub.add_parser("sweep", help="a campaign of closed-loop cases: batched, on all cores "
                       "or Dask; results.csv/.parquet, summary.md, figures",
                       description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", nargs="?", metavar="SPEC", help="campaign file (YAML)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="campaign directory (default: runs/sweep-<name>-<time>)")
    p.add_argument("--resume", metavar="DIR", default=None,
                   help="continue the campaign in DIR, skipping its finished cases")
    p.add_argument("--dry-run", action="store_true",
                   help="print the number of cases and the estimated time, run nothing")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local: all cores of this machine (default); dask: a Dask cluster")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="Dask scheduler to use (default with --executor dask: start a "
                   "LocalCluster on the loopback)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: every core)")
    p.add_argument("--chunk-size", type=int, default=None,
                   help="cases per chunk (default: the spec's chunk_size, 500)")
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help="batched (default) or scalar: hil sim's loop case by case, the "
                   "reference")
    p.add_argument("--kernel", choices=KERNELS, default="auto",
                   help="the batched engine's plant and gyro noise: auto (default: C "
                   "where gcc builds it, else numpy), c (fail when it cannot build), numpy "
                   "(the fallback); they agree within 1e-9, to the bit only on one kind of "
                   "CPU. STABILIZER_NATIVE_LANES=1|4|8 caps C's vector width. The laws are "
                   "the DSP kit's C (their C ports) with every kernel")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.set_defaults(func=cmd_sweep)
