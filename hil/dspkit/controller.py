"""A C law of the kit as a hil controller: :class:`CController`, for ``hil sim --dsp-impl c``.

The law runs in the kit's host build (double, dspkit_real.h) through its cffi binding: the
same ctrl_<law>.c the firmware compiles as float, here on the plant's measurement in SI units
(rounded as the wire rounds it with ``--quantize-wire``, as the Python controller gets it).
It has the interface hil.run.sim uses of a :class:`hil.controllers.Controller`
(``update(t_s, meas)``, ``reset()``, ``saturation_count``); the C clips to the gains'
``tau_max_nm`` and counts as Controller.update does, and a non-finite torque raises
ControllerError as there. tests/dspkit/test_dspkit_host_double.py
holds it within 1e-6 rad of the Python controllers in closed loop.
"""

from __future__ import annotations

import math
from typing import Any

from hil.config.preset import Preset
from hil.controllers import ControllerError

from .presets_c import NominalFactory
from .side import make_host


class CController:
    """Controller ``name`` of the C kit, with the preset's gains, for ``reference``.

    Parameters
    ----------
    preset : its gains, model and rate (compiled into the kit; a preset outside
        configs/presets gets a kit of its own, as hil loop --dsp-impl c does).
    reference : the scenario's StepReference / HoldReference (others are refused in one line).
    name : a law with a C port (its registry row's c_port; others are refused in one line).
    nominal : hil.run.factory.nominal_model.
    """

    def __init__(self, preset: Preset, reference: object, name: str,
                 nominal: NominalFactory) -> None:
        self.host, _exe = make_host(preset, reference, name, nominal)
        if self.host.native.real != "double":  # pragma: no cover - make_host loads it
            raise RuntimeError("the C controller of hil sim runs the kit's double build")
        self.name = name
        self.dt_s = preset.dt_s
        nat = self.host.native
        self._ctrl = self.host.h.kit.ctrl
        self._tau = nat.ffi.new("dspkit_real_t[2]")
        self._step = nat.lib.dspkit_host_control
        self._h = self.host.h

    @property
    def saturation_count(self) -> int:
        """Ticks in which an axis was clipped to the gains' tau_max_nm."""
        return int(self._ctrl.saturation_count)

    def reset(self) -> None:
        self.host.native.lib.dspkit_host_control_reset(self._h)

    def update(self, t_s: float, meas: Any) -> tuple[float, float]:
        """One control tick at ``t_s`` (a whole plant tick); returns (tau_az_nm, tau_el_nm)."""
        tau = self._tau
        self._step(self._h, round(t_s / self.dt_s), meas.q_az_rad, meas.q_el_rad,
                   meas.omega_az_rad_s, meas.omega_el_rad_s, tau)
        tau1, tau2 = tau[0], tau[1]
        if not (math.isfinite(tau1) and math.isfinite(tau2)):  # as Controller.update
            raise ControllerError(f"non-finite torque ({tau1!r}, {tau2!r}) at t = {t_s:g} s")
        return tau1, tau2


__all__ = ["CController"]
