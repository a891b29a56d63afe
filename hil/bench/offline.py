"""The offline closed loop (``hil sim``) in ticks/s, and the same trajectory by solve_ivp.

Two figures:

1. ``closed_loop``: ``hil.run.sim.run_offline`` of the step scenario with the SMC-RBF
   controller at 1 kHz, writing signals.csv as ``hil sim`` does: ticks per wall second
   (median over repeats) and the real-time factor (target >= 20x in pure Python); and
   ``compiled``, the same with ``--dsp-impl c`` (the law's C port in the DSP kit's double
   build and the C plant, a block of ticks per call: hil.dspkit.sim_block) writing
   signals.csv into a temporary run directory (recording included), target >= 50x.
2. ``vs_scipy``: the plant's trajectory of that run recomputed from the recorded
   zero-order-hold torque commands, (a) by our fixed-step RK4 (:class:`plant.Plant`) and
   (b) by ``scipy.integrate.solve_ivp`` (RK45) on the same ODE, the same motor-torque
   inputs (the current-loop lag solved exactly inside each tick, as the Plant does) and
   restarted at every tick boundary (the input's slope jumps there), and also as one call
   over the run stepping across those kinks (the variant that lets scipy take long
   steps). Both are scored against a reference solve_ivp(DOP853, rtol=1e-12) run;
   scipy's rtol is the loosest of a ladder whose max angle error is <= RK4's own
   (matched accuracy). The ratio is
   scipy time / our time for the same ticks (> 1: ours is faster). The controller is not
   in this comparison: it is the plant integration only.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

RTOL_LADDER = (1e-3, 1e-4, 1e-6, 1e-8, 1e-9, 1e-10, 1e-11)


#: real-time factor targets, by dsp_impl
TARGET_REALTIME = {"python": 20.0, "c": 50.0}


def closed_loop(duration_s: float = 10.0, repeats: int = 5, controller: str = "smc_rbf",
                rate_hz: float = 1000.0, *, dsp_impl: str = "python",
                record: bool = False) -> tuple[dict[str, Any], Any]:
    """Ticks/s of the offline step scenario; returns (figures, the last run's signals).
    ``record``: write the run directory (signals.csv, summary.json) into a temporary
    folder, as ``hil sim`` does, inside the timed wall time."""
    import dataclasses
    import tempfile
    from pathlib import Path

    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.run import sim

    preset = dataclasses.replace(load_preset("bench"), rate_hz=rate_hz)
    scenario = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=duration_s),
                               preset.dt_s)
    walls = []
    result = None
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            out = Path(tmp) / f"run{i}" if record else None
            result = sim.run_offline(preset, scenario, controller, out, dsp_impl=dsp_impl,
                                     keep_signals=not record)
            walls.append(result.summary["wall_time_s"])
    assert result is not None
    ticks = result.summary["ticks"]
    wall = statistics.median(walls)
    tps = ticks / wall
    target = TARGET_REALTIME[dsp_impl]
    law = ("the Python law, Python plant" if dsp_impl == "python" else
           "its C port in the kit's double build, the C plant")
    return {
        "what": f"hil.run.sim.run_offline, step scenario, {controller} ({law}), "
                f"preset bench, {rate_hz:g} Hz, {duration_s:g} s ({ticks} ticks), "
                + ("writing signals.csv and summary.json" if record else
                   "signals kept in memory, no run directory") + f"; median of {repeats} runs",
        "dsp_impl": dsp_impl,
        "records": record,
        "ticks": ticks,
        "repeats": repeats,
        "wall_s_median": wall,
        "ticks_per_s": tps,
        "us_per_tick": 1e6 / tps,
        "realtime_factor": tps / rate_hz,
        "target_realtime_factor": target,
        "target_met": tps / rate_hz >= target,
    }, (preset, result.signals)


def compiled_loop(duration_s: float = 10.0, repeats: int = 5) -> dict[str, Any]:
    """The ``compiled`` figure (closed_loop with dsp_impl "c", recording), or why it could
    not be measured here (no C compiler: ``{"skipped": reason}``)."""
    from hil.dspkit.build import DspKitError

    try:
        return closed_loop(duration_s, repeats, dsp_impl="c", record=True)[0]
    except DspKitError as exc:
        return {"skipped": str(exc)}


class _Replay:
    """The motor-torque inputs of a recorded run, tick by tick (ZOH commands -> lag)."""

    def __init__(self, params: Any, dt_s: float, tau_az: np.ndarray, tau_el: np.ndarray,
                 q_el_start: np.ndarray) -> None:
        from plant.actuators import az_motor_demand, el_motor_demand, lag_decay

        act = params.actuator
        self.lag = (act.az.lag_s, act.el.lag_s)
        d = (lag_decay(dt_s, self.lag[0]), lag_decay(dt_s, self.lag[1]))
        n = len(tau_az)
        self.u = np.empty((n, 2))
        self.tm0 = np.empty((n, 2))
        tm = [0.0, 0.0]
        for i in range(n):
            u1, _ = az_motor_demand(float(tau_az[i]), act.az)
            u2, _ = el_motor_demand(float(tau_el[i]), float(q_el_start[i]), act.el)
            self.u[i] = (u1, u2)
            self.tm0[i] = tm
            tm = [u1 + (tm[0] - u1) * d[0], u2 + (tm[1] - u2) * d[1]]

    def tm(self, i: int, s: float) -> tuple[float, float]:
        u1, u2 = self.u[i]
        t1, t2 = self.tm0[i]
        a = u1 + (t1 - u1) * math.exp(-s / self.lag[0]) if self.lag[0] > 0 else u1
        b = u2 + (t2 - u2) * math.exp(-s / self.lag[1]) if self.lag[1] > 0 else u2
        return a, b


def _rk4_replay(params: Any, dt_s: float, tau: np.ndarray) -> tuple[np.ndarray, float]:
    """Our Plant stepped with the recorded commands: (angles after each tick, wall s)."""
    from plant import Plant

    plant = Plant(params, dt_s=dt_s)
    n = len(tau)
    out = np.empty((n + 1, 2))
    cmds = tau.tolist()
    t0 = time.perf_counter()
    for i in range(n):
        plant.step(cmds[i][0], cmds[i][1])
        tr = plant.truth()
        out[i + 1] = (tr.q_az_rad, tr.q_el_rad)
    wall = time.perf_counter() - t0
    out[0] = (0.0, 0.0)
    return out, wall


def _ivp_replay(params: Any, dt_s: float, replay: _Replay, n: int, method: str, rtol: float,
                atol: float, per_tick: bool = True) -> tuple[np.ndarray, float, int]:
    """solve_ivp restarted at each tick (or one call over the run, ``per_tick=False``, the
    solver stepping across the ticks' input kinks): (angles after each tick, wall s, f
    evaluations)."""
    from scipy.integrate import solve_ivp

    from plant.dynamics import coefficients, derivative, flags

    k, fl = coefficients(params), flags(params)
    backlash = fl.backlash

    def make_fun(i: int | None):  # noqa: ANN202 - closure over the tick's inputs
        def fun(t: float, y: np.ndarray) -> list[float]:
            j = i if i is not None else min(max(int(t / dt_s), 0), n - 1)
            tm1, tm2 = replay.tm(j, t - j * dt_s)
            if backlash:
                q1, q2, w1, w2, qm, wm = y
                a1, a2, am = derivative(math, k, fl, q2, w1, w2, wm, qm - q1, tm1, tm2,
                                        0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                return [w1, w2, a1, a2, wm, am]
            q1, q2, w1, w2 = y
            a1, a2, _ = derivative(math, k, fl, q2, w1, w2, w1, 0.0, tm1, tm2,
                                   0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            return [w1, w2, a1, a2]

        return fun

    y = np.zeros(6 if backlash else 4)
    out = np.empty((n + 1, 2))
    out[0] = (0.0, 0.0)
    nfev = 0
    t0 = time.perf_counter()
    if not per_tick:
        t_eval = np.arange(n + 1) * dt_s
        sol = solve_ivp(make_fun(None), (0.0, n * dt_s), y, method=method, rtol=rtol, atol=atol,
                        t_eval=t_eval)
        wall = time.perf_counter() - t0
        return sol.y[:2].T.copy(), wall, int(sol.nfev)
    for i in range(n):
        sol = solve_ivp(make_fun(i), (i * dt_s, (i + 1) * dt_s), y, method=method, rtol=rtol,
                        atol=atol)
        y = sol.y[:, -1]
        nfev += sol.nfev
        out[i + 1] = y[:2]
    return out, time.perf_counter() - t0, nfev


def vs_scipy(preset: Any, signals: dict[str, np.ndarray], repeats: int = 3,
             ladder: tuple[float, ...] = RTOL_LADDER) -> dict[str, Any]:
    """Our RK4 against solve_ivp on the recorded run's ZOH torques (see module docstring)."""
    params, dt_s = preset.plant, preset.dt_s
    tau = np.column_stack([signals["tau_cmd_az_nm"], signals["tau_cmd_el_nm"]])
    n = len(tau)
    q_el_start = np.asarray(signals["q_el_rad"], dtype=float)  # row k: state at tick k
    replay = _Replay(params, dt_s, tau[:, 0], tau[:, 1], q_el_start)
    ours, _ = _rk4_replay(params, dt_s, tau)
    walls = [_rk4_replay(params, dt_s, tau)[1] for _ in range(repeats)]
    ours_wall = statistics.median(walls)
    ref, ref_wall, _ = _ivp_replay(params, dt_s, replay, n, "DOP853", 1e-12, 1e-14)
    rk4_err = float(np.max(np.abs(ours - ref)))
    variants = {
        name: _matched(params, dt_s, replay, n, ref, rk4_err, ladder, repeats, per_tick)
        for name, per_tick in (("per_tick_restart", True), ("one_call", False))
    }
    return {
        "what": "plant trajectory of the offline step run recomputed from its recorded ZOH "
                f"torque commands ({n} ticks of {dt_s * 1e3:g} ms): our RK4 (plant.Plant.step) "
                "vs scipy solve_ivp RK45 restarted at each tick on the same ODE and the same "
                "exactly-solved current-loop lag; both scored against solve_ivp DOP853 "
                "rtol=1e-12; scipy rtol = loosest of the ladder with max angle error <= RK4's; "
                f"median of {repeats} timings each",
        "ticks": n,
        "reference": {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14, "wall_s": ref_wall},
        "rk4_max_angle_error_rad": rk4_err,
        "ours_wall_s": ours_wall,
        "ours_us_per_tick": 1e6 * ours_wall / n,
        "scipy": {name: {**v, "us_per_tick": 1e6 * v["wall_s"] / n,
                         "speed_ratio_ours_over_scipy": v["wall_s"] / ours_wall}
                  for name, v in variants.items()},
    }


def _matched(params: Any, dt_s: float, replay: _Replay, n: int, ref: np.ndarray,
             rk4_err: float, ladder: tuple[float, ...], repeats: int,
             per_tick: bool) -> dict[str, Any]:
    """The loosest RK45 rtol of ``ladder`` whose max angle error is <= RK4's, timed."""
    tried = []
    chosen = None
    for rtol in ladder:
        sol, wall, nfev = _ivp_replay(params, dt_s, replay, n, "RK45", rtol, rtol * 1e-3,
                                      per_tick)
        err = float(np.max(np.abs(sol - ref)))
        tried.append({"rtol": rtol, "max_angle_error_rad": err, "wall_s": wall, "nfev": nfev})
        if err <= rk4_err:
            chosen = tried[-1]
            break
    matched = chosen is not None
    chosen = chosen or tried[-1]
    walls = [chosen["wall_s"]] + [
        _ivp_replay(params, dt_s, replay, n, "RK45", chosen["rtol"], chosen["rtol"] * 1e-3,
                    per_tick)[1] for _ in range(repeats - 1)]
    return {
        "method": "RK45",
        "rtol": chosen["rtol"],
        "atol": chosen["rtol"] * 1e-3,
        "max_angle_error_rad": chosen["max_angle_error_rad"],
        "nfev": chosen["nfev"],
        "accuracy_matched": matched,
        "rtol_ladder": tried,
        "wall_s": statistics.median(walls),
    }
