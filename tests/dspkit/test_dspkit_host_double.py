"""The kit's host build (double) against the Python laws: the same C source the firmware
compiles as float, here within 1e-6 rad of the Python spec in closed loop (hil sim
--dsp-impl c against --dsp-impl python, 10 s step and 10 s road, every law), and on the
recorded measurement sequences of test_dspkit_controllers far inside the float build's
tolerances.

Measured here (max |theta_C - theta_Python| over both axes and every tick of 10 s, bench):
pid 7.8e-16, smc 1.9e-16, smc_rbf 2.5e-16, smc_rbf_paper 9.2e-16 rad (step), 1.5e-17,
4.9e-17, 3.4e-17, 5.6e-17 rad (road, class E at 30 km/h); with --quantize-wire (smc_rbf,
step) 0: bit-identical. Without the wire rounding not bit-identical: the C takes dt = (tick -
tick_prev) * dt_s where Python takes t_s - t_prev_s, and orders some float64 operations
differently. The open-loop figures (double build on raw counts): max |dtau| / scale 5.1e-13
(pid), 6.1e-14 (smc), 3.5e-12 (smc_rbf), 1.4e-13 (smc_rbf_paper).
"""

from __future__ import annotations

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.dspkit import native, presets_c
from hil.errors import ConfigError
from hil.run import factory, sim

LAWS = ("pid", "smc", "smc_rbf", "smc_rbf_paper")
#: the issue's bound for the host build against the Python spec, inertial angles
BOUND_RAD = 1e-6


def _scenario(name: str, dt_s: float) -> scenarios.Scenario:
    spec = (scenarios.ScenarioSpec("step") if name == "step"
            else scenarios.ScenarioSpec("road", road_class="E", speed_kmh=30.0))
    return scenarios.build(spec, dt_s)


def _theta(preset_name: str, scen: str, law: str, impl: str, *,
           quantize_wire: bool = False) -> tuple[np.ndarray, dict]:
    preset = load_preset(preset_name)
    r = sim.run_offline(preset, _scenario(scen, preset.dt_s), law, None, dsp_impl=impl,
                        quantize_wire=quantize_wire)
    assert r.signals is not None and r.summary["dsp_impl"] == impl
    assert r.summary["ticks"] == 10_000
    return np.stack([r.signals["theta_az_rad"], r.signals["theta_el_rad"]]), r.summary


@pytest.mark.usefixtures("built")
@pytest.mark.parametrize("scen", ["step", "road"])
@pytest.mark.parametrize("law", LAWS)
def test_host_build_within_1e6_rad_of_python(scen: str, law: str) -> None:
    py, s_py = _theta("bench", scen, law, "python")
    c, s_c = _theta("bench", scen, law, "c")
    d = np.abs(c - py).max(axis=1)
    print(f"{law} {scen}: max |theta_C - theta_Python| (az, el) = {d[0]:.3g}, {d[1]:.3g} rad")
    assert d.max() <= BOUND_RAD, d
    assert (s_c["commands_clipped_by_controller"]
            == pytest.approx(s_py["commands_clipped_by_controller"], abs=2))
    if law == "smc_rbf":  # the comparison resolves laws: another's run is far outside it
        other, _ = _theta("bench", scen, "smc", "c")
        assert np.abs(other - py).max() > 100 * BOUND_RAD


@pytest.mark.usefixtures("built")
def test_host_build_through_the_wire_rounding() -> None:
    py, _ = _theta("bench", "step", "smc_rbf", "python", quantize_wire=True)
    c, _ = _theta("bench", "step", "smc_rbf", "c", quantize_wire=True)
    d = np.abs(c - py).max()
    print(f"smc_rbf step --quantize-wire: max |theta_C - theta_Python| = {d:.3g} rad")
    assert d <= BOUND_RAD


def test_law_without_a_port_or_reference_is_one_line() -> None:
    preset = load_preset("bench")
    sc = _scenario("step", preset.dt_s)
    with pytest.raises(ConfigError, match="the C DSP kit has"):
        factory.make_dsp_controller(preset, sc, "lqr", "c")
    with pytest.raises(ValueError, match="dsp_impl must be"):
        factory.make_dsp_controller(preset, sc, "pid", "fortran")


def test_double_build_on_recorded_measurements(built: object) -> None:
    """The controller alone on raw counts, as test_dspkit_controllers feeds the float build:
    the double build is far inside the float tolerances (1e-5 of the torque scale)."""
    from tests.dspkit.test_dspkit_controllers import _raw_counts

    kit = native.load(built.lib_double)  # type: ignore[attr-defined]
    assert kit.real == "double" and native.load(built.lib).real == "float"  # type: ignore
    preset = load_preset("bench")
    sc = _scenario("step", preset.dt_s)
    rec = sim.run_offline(preset, sc, "smc_rbf", None).signals
    ticks, raw, meas = _raw_counts(rec)
    for law in LAWS:
        py = factory.make_controller(preset, sc, law)
        want = np.array([py.update(int(k) * preset.dt_s, m) for k, m in zip(ticks, meas,
                                                                              strict=True)])
        host = native.Host(kit, preset.name, law, dt_s=preset.dt_s, status_every_ticks=50,
                           reference=presets_c.tick_reference(sc.reference, preset.dt_s))
        got = host.controller_batch(ticks, raw)
        assert got.dtype == np.float64
        scale = np.maximum(np.asarray(preset.controllers[law].get("tau_max_nm", [0, 0]),
                                      float), np.abs(want).max(axis=0))
        rel = (np.abs(got - want).max(axis=0) / scale).max()
        print(f"{law}: double build, max |dtau| / scale = {rel:.3g}")
        assert rel <= 1e-7
