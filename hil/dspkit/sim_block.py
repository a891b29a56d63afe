"""hil sim's compiled path: the kit's C law and the C plant, K ticks per call.

:class:`CompiledLoop` runs :func:`dspkit_sim_block` (hil/dspkit/c/host/dspkit_sim.c) of the
kit's double build: per tick the measurement, the C law (a :class:`CController`'s context),
the signals row and one step of plant/batch/c/batch_plant.c in its one-lane build, the C
copy of :meth:`plant.Plant.step` that is bit-identical to it (tests/plant). Python keeps
what must stay one copy: the plant's gyro noise is drawn by the :class:`plant.Plant` itself
(its random.Random, in its order), the hull inputs come from the same HullSampler as the
plant's, and the rows go to the same writer and metrics as the tick-by-tick loop, a block
at a time. tests/dspkit/test_dspkit_sim_block.py holds the rows equal to the tick-by-tick
loop with the same C law (ClosedLoop with plant.Plant).

Not for ``--quantize-wire``: that loop rounds each measurement and command through the
wire's codec in Python, so hil sim runs it tick by tick.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from plant import Plant
from plant.plant import HullSampler

from .controller import CController

#: ticks per call; the run checks for SIGINT/SIGTERM between blocks (~1 s of plant time)
BLOCK_TICKS = 1024
N_OUT = 8  # plant.batch.native.OUT_ROWS


class CompiledLoop:
    """The closed loop of ``plant`` (at tick 0, as after reset) and ``controller`` in C.

    Parameters
    ----------
    plant : the run's plant; its parameters, excitation and noise generator are used, its
        state is not stepped (the C kernel holds it).
    controller : the C law (its context is stepped in C).
    """

    def __init__(self, plant: Plant, controller: CController) -> None:
        from plant.batch import BatchPlant

        if plant.tick != 0:
            raise ValueError("the compiled loop starts from a plant at tick 0")
        self.plant = plant
        self.controller = controller
        self.dt_s = h = plant.dt_s
        kernel = BatchPlant(plant.params, n=1, dt_s=h, kernel="c-scalar")._native
        assert kernel is not None and kernel.lanes == 1
        nat = controller.host.native
        ffi = nat.ffi
        self._keep = (kernel._K, kernel._A)  # the coefficient blocks C reads
        rows = kernel.rows
        fn = ctypes.cast(kernel._fn, ctypes.c_void_p).value
        self._p = ffi.new("dspkit_sim_plant_t *", {
            "step": ffi.cast("dspkit_plant_step_fn", fn), "backlash": kernel._consts[1],
            "linkage": kernel._consts[2], "rows": rows, "h": h,
            "K": ffi.cast("double *", kernel._K.ctypes.data),
            "A": ffi.cast("double *", kernel._A.ctypes.data)})
        self._S = [np.zeros(rows + N_OUT), np.zeros(rows + N_OUT)]
        self._F = [np.zeros(3, np.uint8), np.zeros(3, np.uint8)]
        self._S[0][:rows] = _state_rows(plant, kernel.m)
        tr, ms = plant.truth(), plant.measure()
        self._S[0][rows:] = (0.0, 0.0, tr.tau_az_nm, tr.tau_el_nm, ms.q_az_rad, ms.q_el_rad,
                             tr.omega_az_rad_s, tr.omega_el_rad_s)
        self._F[0][2] = tr.at_end_stop
        self.counters = np.zeros(3, np.int64)  # saturations az, el, end-stop hits
        self._hull = HullSampler(plant.excitation)
        self._h_now = np.array(self._hull.at(0.0), float)
        self._still = plant.excitation is None
        self._fn = nat.lib.dspkit_sim_block
        self._ptr = nat.ptr
        self.tick = 0

    @property
    def saturations_az(self) -> int:
        return int(self.counters[0])

    @property
    def saturations_el(self) -> int:
        return int(self.counters[1])

    @property
    def end_stop_hits(self) -> int:
        return int(self.counters[2])

    def _hull_rows(self, n: int) -> np.ndarray:
        """The hull at t_k and t_k + h/2 of the block's ticks and at its end (Plant.step's
        H0, Hh, Hf, the same sampler and the same times)."""
        H = np.empty((2 * n + 1, 7))
        if self._still:
            H[:] = self._h_now
            return H
        at, h, k0 = self._hull.at, self.dt_s, self.tick
        H[0] = self._h_now
        for j in range(n):
            t = (k0 + j) * h
            H[2 * j + 1] = at(t + 0.5 * h)
            H[2 * j + 2] = at(t + h)
        self._h_now = H[-1].copy()
        return H

    def _noise(self, n: int) -> np.ndarray:
        """The gyro noise (with bias) of the block's ticks, drawn by the plant in its order
        (plant.Plant._draw_noise: one pair per tick, the first drawn at reset)."""
        plant = self.plant
        out = np.empty((n, 2))
        for j in range(n):
            out[j] = plant._noise
            plant._draw_noise()
        return out

    def block(self, n: int) -> np.ndarray:
        """The next ``n`` ticks: their signals rows (n, len(COLUMNS))."""
        H = self._hull_rows(n)
        noise = self._noise(n)
        rows = np.empty((n, 24))
        S0, S1 = self._S
        F0, F1 = self._F
        p = self._ptr
        self._fn(self.controller._h, self._p, self.tick, n, p("double", S0), p("double", S1),
                 p("unsigned char", F0), p("unsigned char", F1), p("double", H),
                 p("double", noise), p("long long", self.counters), p("double", rows))
        if n % 2:
            self._S.reverse()
            self._F.reverse()
        self.tick += n
        return rows


def _state_rows(plant: Plant, m: int) -> list[float]:
    """The kernel's state rows q1, q2, [qm], q̇1, q̇2, [q̇m] of a plant after reset (the motor
    side at the turret's angle and rate, as Plant.reset puts it)."""
    tr = plant.truth()
    if m == 3:
        return [tr.q_az_rad, tr.q_el_rad, tr.motor_az_rad, tr.dq_az_rad_s, tr.dq_el_rad_s,
                tr.dq_az_rad_s]
    return [tr.q_az_rad, tr.q_el_rad, tr.dq_az_rad_s, tr.dq_el_rad_s]


def available(plant: Plant, controller: Any, quantize_wire: bool) -> bool:
    """Whether hil sim runs this loop compiled: the C law, no wire rounding, a C plant."""
    from plant.batch.native import native_available

    return isinstance(controller, CController) and not quantize_wire and native_available()


__all__ = ["BLOCK_TICKS", "CompiledLoop", "available"]
