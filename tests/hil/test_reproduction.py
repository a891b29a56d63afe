"""The reproduction against independent derivations, and the committed table against a rerun.

- paper-literal SMC: with M cancelling, the loop is ë + γė + γΛe = −ν·sgn(s) (PAPER-NOTES),
  so its step is the second-order response of s² + γs + γΛ perturbed by a bounded force ν
  (plus gravity on elevation); its first torque is M(q0)·(ν + γΛ·step).
- paper-literal PID: the Routh criterion J < Kd·Kp/Ki, computed here from the printed gains
  and the hand-computed M, says it cannot settle.
- bench: every controller settles in the 10 s run within the actuators' joint limits, and
  the verdicts docs/REPRODUCTION.md prints are recomputed here from fresh runs.
"""

from __future__ import annotations

import math
import re
from functools import cache, lru_cache
from pathlib import Path

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.run import sim

REPO = Path(__file__).resolve().parents[2]
REPORT = REPO / "docs" / "REPRODUCTION.md"

# The paper's bodies (Sec. 3.2), for hand-computed inertias
M1, M2, R1, R2, G = 5200.0, 2088.15, 1.05, 5.12, 9.80
M11_Q0 = 0.5 * M1 * R1**2 + M2 * R1**2 + M2 * R1 * R2 + M2 * R2**2 / 3.0  # cos q2 = 1
M22 = M2 * R2**2 / 3.0
G2_Q0 = 0.5 * M2 * G * R2


@cache
def run(preset: str, controller: str, scenario: str = "step", road_class: str = "D",
        speed_kmh: float = 20.0):
    p = load_preset(preset)
    spec = scenarios.ScenarioSpec(scenario, road_class=road_class, speed_kmh=speed_kmh)
    return sim.run_offline(p, scenarios.build(spec, p.dt_s), controller, None)


def test_hand_computed_inertias_match_paper_notes():
    assert M11_Q0 == pytest.approx(34_641, abs=1)
    assert M22 == pytest.approx(18_247, abs=1)


# --------------------------------------------------------------------------- paper-literal SMC
LAM, GAM, NU = 80.0, 10.0, 10.0  # the printed gains
WN = math.sqrt(GAM * LAM)
ZETA = GAM / (2.0 * WN)
WD = WN * math.sqrt(1.0 - ZETA**2)


def impulse_response_l1() -> float:
    """∫|h| of 1/(s² + γs + γΛ): the largest deviation a force bounded by 1 can cause."""
    t = np.linspace(0.0, 3.0, 300_001)
    h = np.exp(-ZETA * WN * t) * np.sin(WD * t) / WD
    return float(np.sum(np.abs(h)) * (t[1] - t[0]))


@pytest.mark.parametrize("axis,step,force", [
    ("az", 0.2, NU),                       # only the sgn term
    ("el", 0.1, NU + G2_Q0 / M22),         # sgn term + uncompensated gravity G2/M22
])
def test_paper_smc_step_is_the_second_order_response(axis, step, force):
    r = run("paper-literal", "smc")
    t = r.signals["t_s"]
    th = r.signals[f"theta_{axis}_rad"]
    after = t >= 2.0
    overshoot_lin = math.exp(-math.pi * ZETA / math.sqrt(1.0 - ZETA**2))
    # a bounded force F moves the response by at most F·∫|h|; 1 kHz against ωn = 28 rad/s
    # adds well under 1 % of the step
    tol = force * impulse_response_l1() / step + 0.01
    m = r.summary["metrics"][axis]
    assert m["overshoot"] == pytest.approx(overshoot_lin, abs=tol)
    # the first peak comes at the damped half period π/ωd (the perturbation shifts it little)
    t_peak = float(t[after][np.argmax(th[after])] - 2.0)
    assert t_peak == pytest.approx(math.pi / WD, abs=0.02)
    # settling: no later than the linear envelope's 2 % time (the relay term ν·sgn(s) only
    # speeds up the tail below ν/(γΛ)), and not before the first peak
    t_lin = math.log(1.0 / (0.02 * math.sqrt(1.0 - ZETA**2))) / (ZETA * WN)
    assert math.pi / WD < m["settling_time_s"] <= t_lin


@lru_cache(maxsize=1)
def reduced_smc_step(dt_s: float = 1e-3, sub: int = 4, t_end_s: float = 4.0):
    """The paper-literal SMC step from the reduced model only: with τ = M(ν sgn s + γ s)
    held over each 1 kHz tick, M cancels and q̈ = ν sgn s + γ s − M⁻¹(Cq̇ + G), with Cq̇ and
    G from PAPER-NOTES (b = m2R1R2, c = m2R2²/3). Independent of plant/ and hil/."""
    b, c = M2 * R1 * R2, M2 * R2**2 / 3.0

    m11_0 = 0.5 * M1 * R1**2 + M2 * R1**2

    def acc(x, u):
        q1, q2, w1, w2 = x
        m11 = m11_0 + b * math.cos(q2) + c * math.cos(q2) ** 2
        cq1 = -(b * math.sin(q2) + c * math.sin(2 * q2)) * w1 * w2
        cq2 = (0.5 * b * math.sin(q2) + 0.5 * c * math.sin(2 * q2)) * w1 * w1
        g2 = 0.5 * M2 * G * R2 * math.cos(q2)
        # τ = M(q_k)·u_k held over the tick; M11 changes by < 1e-6 within one
        return (w1, w2, u[0] - cq1 / m11, u[1] - (cq2 + g2) / c)

    def axpy(x, a, k):
        return tuple(xi + a * ki for xi, ki in zip(x, k, strict=True))

    x = (0.0, 0.0, 0.0, 0.0)
    n = int(round(t_end_s / dt_s))
    th = np.zeros((n, 2))
    h = dt_s / sub
    for k in range(n):
        t = k * dt_s
        qd = (0.2, 0.1) if t >= 2.0 else (0.0, 0.0)
        th[k] = x[:2]
        u = []
        for i in range(2):
            s = -x[2 + i] + LAM * (qd[i] - x[i])
            u.append(NU * ((s > 0) - (s < 0)) + GAM * s)
        for _ in range(sub):
            k1 = acc(x, u)
            k2 = acc(axpy(x, 0.5 * h, k1), u)
            k3 = acc(axpy(x, 0.5 * h, k2), u)
            k4 = acc(axpy(x, h, k3), u)
            x = tuple(x[j] + h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]) for j in range(4))
    return np.arange(n) * dt_s, th


@pytest.mark.parametrize("axis,i,step", [("az", 0, 0.2), ("el", 1, 0.1)])
def test_paper_smc_step_matches_the_reduced_model(axis, i, step):
    """Tighter than the bound above: the same loop from M-cancelled dynamics alone."""
    t, th = reduced_smc_step()
    after = t >= 2.0
    band = 0.02 * step
    out = np.nonzero(after & (np.abs(th[:, i] - step) > band))[0]
    t_settle = float(t[out[-1] + 1] - 2.0)
    overshoot = float(np.max(th[after, i]) - step) / step
    m = run("paper-literal", "smc").summary["metrics"][axis]
    # same tick order and ZOH, so only the integration of Eq. 1 differs: a tick or two
    assert m["overshoot"] == pytest.approx(overshoot, abs=0.005)
    assert m["settling_time_s"] == pytest.approx(t_settle, abs=0.003)


def test_paper_smc_first_torque_is_m_times_nu_plus_gamma_lambda_step():
    r = run("paper-literal", "smc")
    t = r.signals["t_s"]
    k = int(np.argmax(t >= 2.0))
    # azimuth: at rest and on target before the step (no gravity on az), so s = Λ·0.2 > 0
    assert r.signals["tau_cmd_az_nm"][k] == pytest.approx(M11_Q0 * (NU + GAM * LAM * 0.2),
                                                          rel=1e-3)
    assert r.signals["tau_cmd_az_nm"][k] == pytest.approx(5.889e6, rel=1e-3)
    # elevation: M22 is constant; before the step the loop slides on s ≈ 0 against gravity,
    # so s jumps to ≈ Λ·0.1 = 8 rad/s: 1 % leaves room for |s_pre| < 0.09 rad/s
    assert r.signals["tau_cmd_el_nm"][k] == pytest.approx(M22 * (NU + GAM * LAM * 0.1),
                                                          rel=1e-2)


# --------------------------------------------------------------------------- paper-literal PID
def test_paper_pid_violates_routh_and_does_not_settle():
    kp, ki, kd = (1200.0, 900.0), (800.0, 600.0), (35.0, 17.0)
    # J s³ + Kd s² + Kp s + Ki is stable iff Kd·Kp > J·Ki
    j_max = [kd[i] * kp[i] / ki[i] for i in range(2)]
    assert j_max == pytest.approx([52.5, 25.5])
    assert M11_Q0 > 600 * j_max[0] and M22 > 600 * j_max[1]
    r = run("paper-literal", "pid")
    for ax in ("az", "el"):
        assert r.summary["metrics"][ax]["settling_time_s"] is None
    # with gravity and a gain 700x too small the gun falls onto its lower stop
    assert r.summary["plant"]["end_stop_hits"] >= 1
    assert np.min(r.signals["q_el_rad"]) == pytest.approx(math.radians(-9.0), abs=1e-6)


# --------------------------------------------------------------------------- bench
def joint_limits_by_hand() -> tuple[float, float]:
    """49.5 kN·m: N·η·T = 500·0.9·110; el: cylinder rating 80 kN × the largest torque arm
    r = a·b·sin φ / L over the travel (a = 0.52, b = 1.30, φ = 70° + q2)."""
    a, b = 0.52, 1.30
    q = np.radians(np.linspace(-9.0, 20.0, 2901))
    phi = np.radians(70.0) + q
    r = a * b * np.sin(phi) / np.sqrt(a * a + b * b - 2 * a * b * np.cos(phi))
    return 500 * 0.9 * 110.0, 80_000.0 * float(np.max(r))


@pytest.mark.parametrize("controller", ["smc_rbf_paper", "smc_rbf", "smc", "pid"])
def test_bench_step_settles_within_the_actuator_limits(controller):
    r = run("bench", controller)
    lim = joint_limits_by_hand()
    for i, ax in enumerate(("az", "el")):
        m = r.summary["metrics"][ax]
        assert m["settling_time_s"] is not None and m["settling_time_s"] < 8.0
        assert m["peak_torque_nm"] <= lim[i] * (1 + 1e-9)
    assert r.summary["plant"]["end_stop_hits"] == 0


def test_bench_gains_share_one_torque_limit():
    """A fair comparison: all three clip at the same joint limits (tools/tune.py)."""
    p = load_preset("bench")
    lims = {c: tuple(p.controllers[c]["tau_max_nm"])
            for c in ("smc_rbf_paper", "smc_rbf", "smc", "pid")}
    assert len(set(lims.values())) == 1
    az, el = lims["pid"]
    assert az == pytest.approx(49_500.0)
    assert 38_000 < el <= joint_limits_by_hand()[1]


# --------------------------------------------------------------------------- the committed table
def report_verdicts() -> dict[str, tuple[str, str]]:
    """{claim id: (ours, verdict)} from the claims table of docs/REPRODUCTION.md."""
    if not REPORT.is_file():
        pytest.skip("docs/REPRODUCTION.md not generated yet (hil reproduce)")
    out = {}
    for line in REPORT.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\| ([LB]\d) \| [^|]+ \| [^|]+ \| [^|]+ \| ([^|]+) \| ([^|]+) \|$", line)
        if m:
            out[m.group(1)] = (m.group(2).strip(), m.group(3).strip())
    return out


def both_axes(r) -> float | None:
    ts = [r.summary["metrics"][ax]["settling_time_s"] for ax in ("az", "el")]
    return None if None in ts else max(ts)


def test_table_settling_claim_matches_a_rerun():
    v = report_verdicts()
    for cid, preset in (("B1", "bench"), ("L1", "paper-literal")):
        tr = both_axes(run(preset, "smc_rbf_paper"))
        tp = both_axes(run(preset, "pid"))
        faster = tr is not None and (tp is None or tr < tp)
        ours, verdict = v[cid]
        assert (verdict in ("holds", "direction only")) == faster, (cid, ours, verdict)
        assert f"{tr:.3g} s" in ours
        if not faster or tp is None or abs(tr - 1.45) > 0.25 * 1.45 or abs(tp - 1.98) > 0.5:
            assert verdict != "holds"


@pytest.mark.parametrize("cid,axis", [("B2", "az"), ("B3", "el"), ("L2", "az"), ("L3", "el")])
def test_table_peak_torque_claims_match_a_rerun(cid, axis):
    preset = "bench" if cid.startswith("B") else "paper-literal"
    a = run(preset, "smc_rbf_paper").summary["metrics"][axis]["peak_torque_nm"]
    b = run(preset, "pid").summary["metrics"][axis]["peak_torque_nm"]
    red = (a - b) / b
    ours, verdict = report_verdicts()[cid]
    # within ±0.5 % is a tie (both at the same actuator limit): no reduction
    assert (verdict in ("holds", "direction only")) == (red < -0.005), (cid, ours, verdict)
    assert f"{100 * red:+.1f} %" in ours


def test_table_road_claim_e30_matches_a_rerun():
    """B7: the paper's SMC-RBF vs PID on E at 30 km/h, μθ against the inertial angle at
    t = 0."""
    mus = {}
    for c in ("smc_rbf_paper", "pid"):
        r = run("bench", c, "road", "E", 30.0)
        t = r.signals["t_s"]
        sel = (t >= 6.0 - 1e-12) & (t <= 10.0 + 1e-12)
        mus[c] = []
        for ax in ("az", "el"):
            hull0 = r.signals[f"theta_{ax}_rad"][0] - r.signals[f"q_{ax}_rad"][0]
            err = r.signals[f"ref_{ax}_rad"] - (r.signals[f"theta_{ax}_rad"] - hull0)
            mus[c].append(float(np.mean(np.abs(err[sel]))))
    wins = [mus["smc_rbf_paper"][i] < mus["pid"][i] for i in range(2)]
    expected = "holds" if all(wins) else ("partly" if any(wins) else "does not hold")
    ours, verdict = report_verdicts()["B7"]
    assert verdict == expected, (ours, mus)
    assert f"az {1e3 * mus['smc_rbf_paper'][0]:.3g} vs {1e3 * mus['pid'][0]:.3g}" in ours
