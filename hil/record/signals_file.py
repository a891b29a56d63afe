"""signals.csv: one row per tick, streamed to disk, read back for the metrics.

The same columns come out of the offline simulator and of the bridge, so a run over the
bus and an offline run compare column by column. Row k is the plant at t = k*dt_s (before
it is stepped with the command of that tick).
"""

from __future__ import annotations

import csv
import math
from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hil.controllers import MeasurementLike
from plant import PlantTruth

COLUMNS: tuple[str, ...] = (
    "t_s",
    "tick",
    "ref_az_rad",
    "ref_el_rad",
    "q_az_rad",  # true relative joint angles
    "q_el_rad",
    "theta_az_rad",  # true inertial angles of the gun (hull + relative)
    "theta_el_rad",
    "err_az_rad",  # reference minus inertial angle: the stabilisation error
    "err_el_rad",
    "q_enc_az_rad",  # what the encoders reported (what went on the wire)
    "q_enc_el_rad",
    "omega_gyro_az_rad_s",  # what the gyros reported
    "omega_gyro_el_rad_s",
    "tau_cmd_az_nm",  # command applied over this tick (after the bridge's saturation)
    "tau_cmd_el_nm",
    "tau_applied_az_nm",  # joint torque the actuator delivered (after limits and lag)
    "tau_applied_el_nm",
    "cmd_age_ticks",  # tick - tick_echo of the command in use (0 = fresh, < 0 = a command
    # ahead of the plant, e.g. replayed traffic; NaN = no command yet)
    "safe_state",  # 1 while the plant is in safe state (zero torque)
    "tick_late_us",  # tick start minus its deadline (realtime mode), 0 offline
    "rtt_us",  # measurement sent -> answering command received, NaN if none this tick
)
INDEX = {name: i for i, name in enumerate(COLUMNS)}


def signal_row(
    tick: int,
    dt_s: float,
    truth: PlantTruth,
    meas: MeasurementLike,
    ref: tuple[float, float],
    tau_cmd: tuple[float, float],
    cmd_age_ticks: float,
    safe: bool,
    tick_late_us: float = 0.0,
    rtt_us: float = math.nan,
) -> tuple[float, ...]:
    """One row of signals.csv (columns in COLUMNS)."""
    th_az = truth.theta_az_rad
    th_el = truth.theta_el_rad
    return (
        tick * dt_s,
        tick,
        ref[0],
        ref[1],
        truth.q_az_rad,
        truth.q_el_rad,
        th_az,
        th_el,
        ref[0] - th_az,
        ref[1] - th_el,
        meas.q_az_rad,
        meas.q_el_rad,
        meas.omega_az_rad_s,
        meas.omega_el_rad_s,
        tau_cmd[0],
        tau_cmd[1],
        truth.tau_az_nm,
        truth.tau_el_nm,
        cmd_age_ticks,
        1 if safe else 0,
        tick_late_us,
        rtt_us,
    )


class SignalWriter:
    """Streams rows to ``signals.csv``; rows are buffered and written by :meth:`flush`.

    The real-time loop appends a tuple per tick (cheap) and calls ``flush`` in its slack
    time; ``close`` flushes whatever is left, so a run that ends on a fault still has every
    tick it made.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._file = open(self.path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        self._file.write(",".join(COLUMNS) + "\n")
        self._pending: deque[Sequence[float]] = deque()
        self._fmt = ",".join(["%.17g"] * len(COLUMNS)) + "\n"
        self.rows_written = 0

    def append(self, row: Sequence[float]) -> None:
        self._pending.append(row)

    def flush(self, max_rows: int | None = None) -> None:
        """Write up to ``max_rows`` pending rows (all by default)."""
        pending = self._pending
        if not pending:
            return
        n = len(pending) if max_rows is None else min(max_rows, len(pending))
        # %.17g round-trips every double exactly (and formats numpy scalars as numbers)
        fmt = self._fmt
        self._file.write("".join([fmt % tuple(pending.popleft()) for _ in range(n)]))
        self.rows_written += n

    @property
    def pending(self) -> int:
        return len(self._pending)

    def close(self) -> None:
        if self._file.closed:
            return
        self.flush()
        self._file.flush()
        self._file.close()


def read_signals(path: Path) -> dict[str, np.ndarray]:
    """Columns of a signals.csv as float arrays (empty arrays for a header-only file)."""
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [list(map(float, r)) for r in reader if r]
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}
