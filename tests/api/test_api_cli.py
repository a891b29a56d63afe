"""A run through hil.api and the same run through the CLI write the same summary.json, the
times and the paths aside; the API's defaults are the CLI's."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

from hil.api import Bench, simulate
from hil.api.options import DEFAULTS
from hil.cli.main import main

# what differs between two runs of the same inputs: wall-clock figures and the run's paths
TIMES = {"loop_time_s", "wall_time_s"}
# frames_logged: the idle heartbeats before tick 0 and the DSP's wall-clock heartbeat are
# sent by the wall clock, so their number varies by one or two between identical runs
LOOP_TIMES = {"tick_late_us", "tick_work_us", "rtt_us", "wall_time_s", "loop_time_s",
              "behind_clock_s", "cpu_percent", "os", "rt", "frames_logged"}
PATHS: set[str] = set()  # no path is written into summary.json (named here if one were)


def comparable(summary: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in summary.items() if k not in TIMES | PATHS}
    if "loop" in out:
        out["loop"] = {k: v for k, v in out["loop"].items() if k not in LOOP_TIMES}
    return out


def read(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / "summary.json").read_text())


def test_sim_through_the_api_equals_hil_sim(tmp_path: Path) -> None:
    flags = ["--scenario", "road", "--duration-s", "0.6", "--seed", "3",
             "--mismatch", "inertia=1.2", "--quantize-wire"]
    assert main(["sim", *flags, "--out", str(tmp_path / "cli")]) == 0
    run = simulate(scenario="road", duration_s=0.6, seed=3, mismatch="inertia=1.2",
                   quantize_wire=True, out=str(tmp_path / "api"))
    cli = read(tmp_path / "cli")
    assert comparable(run.summary) == comparable(cli)
    assert comparable(read(run.run_dir)) == comparable(cli)
    assert run.ended == "completed" and run.exit_code == 0


def test_loop_through_a_bench_equals_hil_loop(tmp_path: Path) -> None:
    """Lockstep on the virtual bus: deterministic, so everything but the clocks agrees,
    also for the second run on the Bench's one open bus."""
    # no bus faults: how many injected duplicates a receiver sees depends on thread timing
    flags = ["--mode", "lockstep", "--duration-s", "0.4", "--scenario", "road", "--seed", "4",
             "--mismatch", "friction=2", "--quiet"]
    code = main(["loop", *flags, "--out", str(tmp_path / "cli")])
    cli = read(tmp_path / "cli")
    with Bench(bus="virtual", dsp="python", out_dir=tmp_path / "bench") as bench:
        options = {"mode": "lockstep", "duration_s": 0.4, "scenario": "road", "seed": 4,
                   "mismatch": "friction=2"}
        first = bench.run(**options)
        second = bench.run(**options)
    assert comparable(read(first.run_dir)) == comparable(cli)
    assert comparable(read(second.run_dir)) == comparable(cli)
    assert first.run_dir != second.run_dir
    assert first.exit_code == second.exit_code == code
    assert cli["mismatch"]["friction"] == 2.0 and cli["loop"]["ticks"] == 400


def test_the_api_defaults_are_the_cli_defaults() -> None:
    from hil.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    seen: dict[str, Any] = {}
    for command in ("sim", "loop", "run"):
        for action in sub.choices[command]._actions:
            if action.dest in DEFAULTS and action.dest not in ("bus", "quiet", "dsp_impl"):
                seen.setdefault(action.dest, action.default)
                assert action.default == DEFAULTS[action.dest], (command, action.dest)
    assert set(DEFAULTS) - set(seen) <= {"bus", "quiet", "dsp_impl"}


def test_an_unknown_option_is_one_line(tmp_path: Path) -> None:
    from hil.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown run option 'duration'"):
        Bench(out_dir=tmp_path).run(duration=1.0)
    with pytest.raises(ConfigError, match="dsp must be one of"):
        Bench(dsp="fpga")
