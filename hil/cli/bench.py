"""``hil bench``: performance and reliability figures of this machine (hil.bench.suite)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hil.bench import markdown, suite
from hil.errors import ConfigError


def cmd_bench(args: argparse.Namespace) -> int:
    if args.only:
        sections = tuple(x.strip() for x in args.only.split(",") if x.strip())
        unknown = [x for x in sections if x not in suite.SECTIONS]
        if unknown:
            raise ConfigError(f"--only: unknown section {unknown[0]!r} "
                              f"(known: {', '.join(suite.SECTIONS)})")
    elif args.reliability:
        sections = ("reliability",)
    else:
        sections = suite.SECTIONS
    sizes = suite.QUICK if args.quick else suite.FULL
    out = Path(args.out) if args.out else Path("runs") / f"bench-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    result = suite.run_sections(out, sizes, sections)
    text = markdown.render(result, quick=args.quick)
    (out / "bench.md").write_text(text, encoding="utf-8")
    print(text)
    if args.write_benchmarks_md:
        (suite.REPO / "BENCHMARKS.md").write_text(text, encoding="utf-8")
        print(f"written: {suite.REPO / 'BENCHMARKS.md'}")
    print(f"written: {out}/bench.json, {out}/bench.md")
    failed = [n for n in sections if "error" in result.get(n, {})]
    return 1 if failed else 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench", help="performance and reliability figures of this machine (bench.json + .md)",
        description=suite.__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="sections: " + ", ".join(suite.SECTIONS))
    p.add_argument("--quick", action="store_true",
                   help="short smoke run: 10 s realtime runs, 1 min soak, 10 000 fuzzed frames")
    p.add_argument("--reliability", action="store_true",
                   help="only the reliability campaign (it is part of the full run)")
    p.add_argument("--only", metavar="LIST", default=None,
                   help=f"comma-separated sections to run (of {', '.join(suite.SECTIONS)})")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="where to write bench.json, bench.md and the runs' directories "
                        "(default: runs/bench-<time>)")
    p.add_argument("--write-benchmarks-md", action="store_true",
                   help="also write the repository's BENCHMARKS.md from this run")
    p.set_defaults(func=cmd_bench)
