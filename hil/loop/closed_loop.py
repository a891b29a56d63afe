"""The closed-loop tick, written once: the offline simulator, the tuner and the plant side
of the bridge all step the plant through here.

Tick k (t = k * dt_s):

1. :meth:`ClosedLoop.control` — measure, (round as the wire does), the controller's
   update, (round and saturate the command as the wire does);
2. :meth:`PlantTick.record` — signals.csv row k from the plant's truth before the step,
   the measurement, the reference and the torque applied over [k, k+1];
3. :meth:`PlantTick.step` — one plant step with that torque.

The plant side of the bridge has no controller of its own (the torque comes over the bus),
so it uses :class:`PlantTick` alone; ``hil sim`` and ``tools/tune.py`` use
:class:`ClosedLoop`.
"""

from __future__ import annotations

import math

from hil.controllers import Controller, MeasurementLike, Reference
from hil.errors import PlantFault
from hil.loop import wire
from hil.record.signals_file import signal_row
from plant import Plant, PlantTruth


class PlantTick:
    """The plant's half of a tick: record row k, then step over [k, k+1]."""

    def __init__(self, plant: Plant, reference: Reference, dt_s: float) -> None:
        self.plant = plant
        self.dt_s = dt_s
        self._sample = reference.sample

    def record(self, k: int, meas: MeasurementLike, tau: tuple[float, float], *,
               truth: PlantTruth | None = None, cmd_age_ticks: float = 0, safe: bool = False,
               tick_late_us: float = 0.0, rtt_us: float = math.nan) -> tuple[float, ...]:
        """Row k of signals.csv (columns in hil.record.signals_file.COLUMNS); ``truth`` is
        the plant's before the step, when the caller has it already."""
        ref = self._sample(k * self.dt_s)
        if truth is None:
            truth = self.plant.truth()
        return signal_row(k, self.dt_s, truth, meas, (ref[0], ref[1]), tau,
                          cmd_age_ticks, safe, tick_late_us, rtt_us)

    def step(self, tau: tuple[float, float]) -> None:
        self.plant.step(tau[0], tau[1])


class ClosedLoop(PlantTick):
    """Plant and software controller in one thread (no bus)."""

    def __init__(self, plant: Plant, controller: Controller, reference: Reference,
                 dt_s: float, *, quantize_wire: bool = False) -> None:
        super().__init__(plant, reference, dt_s)
        self.controller = controller
        self.quantize_wire = quantize_wire
        self.clipped = 0  # commands saturated to the wire's range (with quantize_wire)

    def control(self, k: int) -> tuple[MeasurementLike, tuple[float, float]]:
        """Measure and compute the command of tick k."""
        meas: MeasurementLike = self.plant.measure()
        if self.quantize_wire:
            meas = wire.through_wire(meas)
        tau = self.controller.update(k * self.dt_s, meas)
        if self.quantize_wire:
            tau, was_clipped = wire.command_through_wire(tau)
            self.clipped += was_clipped
        return meas, tau

    def tick(self, k: int) -> tuple[float, ...]:
        """The whole tick k; returns its signals.csv row."""
        meas, tau = self.control(k)
        row = self.record(k, meas, tau)
        try:
            self.step(tau)
        except PlantFault as exc:  # a failed FMU plant: row k was made, it is kept
            exc.row = row
            raise
        return row
