"""One row per tick: the columns of the signals file, the row, and the writer base.

Row k is the plant at t = k*dt_s (before it is stepped with the command of that tick).
The formats (hil.record.formats: one module each, CSV, Parquet, MDF 4) write these rows
through :class:`SignalWriter`'s hooks.
"""

from __future__ import annotations

import contextlib
import math
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path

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
    "hull_yaw_rad",  # the hull's inertial yaw and pitch (the excitation), 0 for a still hull
    "hull_pitch_rad",
)
INDEX = {name: i for i, name in enumerate(COLUMNS)}

Observer = Callable[[Sequence[float]], None]
DURABLE_EVERY_S = 0.2  # of run (row time): what was written is handed to the OS this often,
# so a process killed at any moment (SIGKILL, the OOM killer) loses less than 0.5 s of rows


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
    """One row of the signals file (columns in COLUMNS)."""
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
        truth.hull_yaw_rad,
        truth.hull_pitch_rad,
    )


class SignalWriter:
    """Streams rows to a signals file; rows are buffered and written by :meth:`flush`.

    Like python-can's ``BusABC.recv`` over ``_recv_internal``: :meth:`flush` is concrete
    (takes the pending rows, hands each to the observers, counts) and a format writes only
    the hooks :meth:`_write` and :meth:`_finish`. The real-time loop appends a tuple per
    tick (cheap) and calls ``flush`` in its slack time; ``close`` flushes whatever is left,
    so a run that ends on a fault still has every tick it made. Whenever the rows written
    reach :data:`DURABLE_EVERY_S` of run past the last time, the format's :meth:`_sync`
    hands what it buffers to the OS (the loop's slack again: flush is where it happens).
    """

    def __init__(self, path: Path, observers: Sequence[Observer] = ()) -> None:
        self.path = Path(path)
        self._pending: deque[Sequence[float]] = deque()
        self._observers = tuple(observers)
        self.rows_written = 0
        self.closed = False
        self._synced_t_s = -math.inf  # row time of the last hand-over to the OS

    def append(self, row: Sequence[float]) -> None:
        self._pending.append(row)

    def flush(self, max_rows: int | None = None) -> None:
        """Write up to ``max_rows`` pending rows (all by default)."""
        pending = self._pending
        if not pending:
            return
        n = len(pending) if max_rows is None else min(max_rows, len(pending))
        rows = [pending.popleft() for _ in range(n)]
        for observe in self._observers:
            for row in rows:
                observe(row)
        self._write(rows)
        self.rows_written += n
        t_s = rows[-1][0]
        if t_s - self._synced_t_s >= DURABLE_EVERY_S:
            self._sync()
            self._synced_t_s = t_s

    @property
    def pending(self) -> int:
        return len(self._pending)

    def close(self) -> None:
        """Write what is pending and finish the file, also when writing fails (once)."""
        if self.closed:
            return
        self.closed = True
        with contextlib.ExitStack() as finish:
            finish.callback(self._finish)
            self.flush()

    def _write(self, rows: list[Sequence[float]]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _sync(self) -> None:  # pragma: no cover - abstract
        """Hand every row written so far to the OS (not fsync: a process's death, not a
        power cut, is what this survives)."""
        raise NotImplementedError

    def _finish(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError
