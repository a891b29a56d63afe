"""Per-tick cost of the DSP kit's C on this machine: ``hil bench --only dspkit``.

For each controller, a fresh C DSP node (bench preset, 1 kHz) takes ``n`` ticks of
PLANT_Angles + PLANT_Rates frames (encoded beforehand by protocol.encode from a smooth
trajectory) through one batched call, hil/dspkit/c/host dspkit_batch_rx: per tick two
``dspkit_on_frame`` (CRC, ranges, counters, unwrap, pairing) and one
``dspkit_control_step`` (the controller, saturation, pack + CRC of the command, and the
status when due). ``controller_us`` is ``controller_step`` alone on the same counts; the
Python controller's ``update`` is timed beside it. Best of ``repeats``; a benchmark, not
a test (the issue's target: <= 5 µs per tick for SMC-RBF).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

import protocol
from hil.config import scenarios
from hil.config.preset import load_preset
from hil.dspkit import laws_c, native, presets_c
from hil.dspkit.build import ensure_built
from hil.loop import wire
from hil.run import factory

TARGET_SMC_RBF_US = 5.0


class _Meas:
    def __init__(self, k: int, dt_s: float) -> None:
        t = k * dt_s
        self.tick = k
        self.q_az_rad = 0.2 * math.sin(0.7 * t)
        self.q_el_rad = 0.1 * math.sin(1.3 * t)
        self.omega_az_rad_s = 0.14 * math.cos(0.7 * t)
        self.omega_el_rad_s = 0.13 * math.cos(1.3 * t)


def _frames(n: int, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[Any]]:
    frames = np.zeros(2 * n, native.FRAME_DTYPE)
    raw = np.zeros((n, 4), np.int32)
    meas = []
    lay = protocol.layouts()
    s_q = lay["PLANT_Angles"].signal("q_az_rad").scale
    s_w = lay["PLANT_Rates"].signal("omega_az_rad_s").scale
    for k in range(n):
        angles, rates = wire.measurement_frames(_Meas(k, dt_s))
        for j, f in enumerate((angles, rates)):
            msg = protocol.encode(f)
            frames[2 * k + j]["id"] = msg.arbitration_id
            frames[2 * k + j]["dlc"] = msg.dlc
            frames[2 * k + j]["data"] = np.frombuffer(bytes(msg.data), np.uint8)
        m = wire.through_wire(_Meas(k, dt_s))
        meas.append(m)
        raw[k] = (round(m.q_az_rad / s_q), round(m.q_el_rad / s_q),
                  round(m.omega_az_rad_s / s_w), round(m.omega_el_rad_s / s_w))
    return frames, np.arange(n, dtype=np.uint32), raw, meas


def per_tick(n_ticks: int, repeats: int = 3) -> dict[str, Any]:
    """µs per tick of wire + controller, and of the controller alone, per controller."""
    built = ensure_built(factory.nominal_model)
    kit = native.load(built.lib)
    preset = load_preset("bench")
    dt_s = preset.dt_s
    sc = scenarios.build(scenarios.ScenarioSpec("step"), dt_s)
    ref = presets_c.tick_reference(sc.reference, dt_s)
    frames, ticks, raw, meas = _frames(n_ticks, dt_s)
    out: dict[str, Any] = {"what": __doc__.split("\n\n")[1].replace("\n", " "),
                           "ticks": n_ticks, "repeats": repeats, "per_controller": {}}
    for port in laws_c.ports():  # the kit's C laws
        name = port.name
        wire_s, ctrl_s = math.inf, math.inf
        for _ in range(repeats):
            host = native.Host(kit, "bench", port.c_port, dt_s=dt_s, status_every_ticks=50,
                               reference=ref)
            t0 = time.perf_counter()
            results, _, sent = host.rx_batch(frames)
            wire_s = min(wire_s, time.perf_counter() - t0)
            host = native.Host(kit, "bench", port.c_port, dt_s=dt_s, status_every_ticks=50,
                               reference=ref)
            t0 = time.perf_counter()
            host.controller_batch(ticks, raw)
            ctrl_s = min(ctrl_s, time.perf_counter() - t0)
        assert (results >= 0).all() and len(sent) >= n_ticks, "the C DSP did not answer"
        py = factory.make_controller(preset, sc, name)
        n_py = min(n_ticks, 5000)
        t0 = time.perf_counter()
        for k in range(n_py):
            py.update(k * dt_s, meas[k])
        py_us = (time.perf_counter() - t0) / n_py * 1e6
        out["per_controller"][name] = {
            "wire_and_controller_us": wire_s / n_ticks * 1e6,
            "controller_us": ctrl_s / n_ticks * 1e6,
            "python_controller_update_us": py_us,
        }
    rbf = out["per_controller"]["smc_rbf"]["wire_and_controller_us"]
    out["target_smc_rbf_us"] = TARGET_SMC_RBF_US
    out["target_met"] = rbf <= TARGET_SMC_RBF_US
    return out


__all__ = ["TARGET_SMC_RBF_US", "per_tick"]
