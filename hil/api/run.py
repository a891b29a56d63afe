"""The result of one run through :mod:`hil.api`: its summary and its run directory, with
the recordings read on demand (signals, events, traffic)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from hil.errors import ConfigError


@dataclass(frozen=True)
class Run:
    """One finished run.

    Attributes
    ----------
    summary : the whole summary.json (dict), as written.
    run_dir : the run directory.
    traffic_name : the traffic file's name in ``run_dir`` (None: an offline run, no bus).
    """

    summary: dict[str, Any]
    run_dir: Path
    traffic_name: str | None = None

    @property
    def ended(self) -> str:
        """How the run ended: completed, safe_state, no_dsp, interrupted, crashed, ...
        (hil/run/outcome.py)."""
        return str(self.summary["ended"])

    @property
    def exit_code(self) -> int:
        """The exit code ``hil`` gives this run (hil/run/outcome.py EXIT_CODES)."""
        return int(self.summary["exit_code"])

    @property
    def metrics(self) -> dict[str, Any]:
        """summary.json's ``metrics``: per axis (``az``, ``el``), SI units in the names."""
        return dict(self.summary["metrics"])

    @property
    def loop(self) -> dict[str, Any]:
        """summary.json's ``loop`` (bridge runs: commands on time, rejected frames, safe
        states ...); empty for an offline run."""
        return dict(self.summary.get("loop") or {})

    @property
    def signals(self) -> Any:
        """The per-tick signals as a pandas DataFrame, read from the run's signals file in
        whichever format it has (hil.record.signals_file)."""
        from hil.record.signals_file import find_signals, read_signals, require_module

        require_module("pandas", "api", "Run.signals")
        import pandas as pd

        name = self.summary.get("signals_file") or self.loop.get("signals_file")
        path = find_signals(self.run_dir, name)
        if path is None:
            raise ConfigError(f"{self.run_dir}: no signals file")
        return pd.DataFrame(read_signals(path))

    @property
    def events(self) -> list[dict[str, Any]]:
        """The records of events.jsonl (faults, safe states, re-enables, rejected frames);
        empty for an offline run."""
        path = self.run_dir / "events.jsonl"
        if not path.exists():
            return []
        with open(path, encoding="utf-8") as f:
            return [json.loads(line) for line in f if line.strip()]

    @property
    def traffic(self) -> Iterator[can.Message]:
        """The recorded frames (can.LogReader, any format python-can reads by suffix)."""
        if self.traffic_name is None:
            raise ConfigError(f"{self.run_dir}: an offline run has no traffic")
        return iter(can.LogReader(str(self.run_dir / self.traffic_name)))

    def __str__(self) -> str:
        return f"run {self.run_dir} ({self.ended}, exit code {self.exit_code})"
