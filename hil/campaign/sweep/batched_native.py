"""The sliding-mode law of the batched twins in C (hil/campaign/sweep/c/batch_smc.c).

:class:`NativeSmcLaw` runs what :meth:`.batched_smc.BatchSlidingMode._compute` does after
the estimator, for plain SMC, smc_rbf (the per-axis relative-rate network) and
smc_rbf_paper (the paper's network on [e1, e2, q1, q2]), in one C call per tick: the numpy
twin's arithmetic is ~60 small array operations per tick at smc_rbf's 10 nodes, mostly
numpy's per-call overhead at 1000 runs. It is built on
plant/batch/c/lanes.h like BatchPlant's C kernel (four runs per AVX2 vector where the CPU
has it) and keeps its state in the numpy twin's own arrays (the networks' ``w``, ``sig``,
``frozen``, counters …), updated in place, so the twin's attributes read the same either
way. tests/campaign/test_batched_controllers.py holds it to the scalar controllers within
1e-9 (kernel "c").
"""

from __future__ import annotations

import ctypes
import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from plant.batch import native

__all__ = ["NativeSmcLaw", "SWITCH_KINDS"]

SOURCE = Path(__file__).resolve().parent / "c" / "batch_smc.c"
SWITCH_KINDS = {"sgn": 0, "sat": 1, "tanh": 2}
GAINS = ("l1", "l2", "g1", "g2", "n1", "n2", "p1", "p2", "r1", "r2", "m11_0", "b", "c",
         "rotor_az", "m22", "tv", "v0", "tlim1", "tlim2", "kexp1", "gain1", "pmax1", "kexp2",
         "gain2", "pmax2")  # batch_smc.c's G_* order


class _Paper(ctypes.Structure):
    _fields_ = [("nodes", ctypes.c_long), ("ca", ctypes.c_void_p), ("cb", ctypes.c_void_p),
                ("k", ctypes.c_double), ("ig1", ctypes.c_double), ("ig2", ctypes.c_double),
                ("kappa", ctypes.c_double), ("e_mod", ctypes.c_int), ("wmax", ctypes.c_double),
                ("have_prev", ctypes.c_int), *((name, ctypes.c_void_p) for name in (
                    "w1", "w2", "sig", "s1p", "s2p"))]


class _Tick(ctypes.Structure):
    _fields_ = [("dt", ctypes.c_double), ("qd1", ctypes.c_double), ("qd2", ctypes.c_double),
                ("dqd1", ctypes.c_double), ("dqd2", ctypes.c_double), ("first", ctypes.c_int)]


class _Net(ctypes.Structure):
    _fields_ = [("nodes", ctypes.c_long), *((name, ctypes.c_void_p) for name in (
        "centres", "w", "sig", "p_raw", "s", "norm2", "frozen", "updates", "frozen_ticks"))]


@cache
def _tick_fn(lanes: int) -> Any:
    lib = native.load_lanes(SOURCE, lanes)
    if lib.batch_smc_lanes() != lanes:  # pragma: no cover - a stale or foreign build
        raise native.NativeUnavailable(f"{lib._name} is not the {lanes}-lane build")
    fn = lib.batch_smc_tick
    P = ctypes.c_void_p
    fn.argtypes = [ctypes.c_long, P, ctypes.c_int, ctypes.c_int, ctypes.c_int, P,
                   *([P] * 18)]
    fn.restype = None
    return fn


def available() -> bool:
    """Whether the C law builds and loads here."""
    try:
        _tick_fn(native.best_lanes())
    except native.NativeUnavailable:
        return False
    return True


class NativeSmcLaw:
    """The C law of one batched sliding-mode twin (``twin``: a BatchPlainSmc, a
    BatchSmcRbfNet with its network on, or a BatchPaperSmcRbf), reading its gains and
    keeping the networks' state in the twin's arrays."""

    def __init__(self, twin: Any) -> None:
        self.lanes = native.best_lanes()
        self._fn = _tick_fn(self.lanes)
        self.twin = twin
        n = twin.n
        model = twin.mass_model.model
        nets = getattr(twin, "networks", None)
        self.paper = hasattr(twin, "_centres")  # BatchPaperSmcRbf
        self.use_net = 2 if self.paper else int(nets is not None)
        g = dict(l1=twin._l1, l2=twin._l2, g1=twin._g1, g2=twin._g2, n1=twin._n1, n2=twin._n2,
                 p1=twin._p1, p2=twin._p2, r1=twin._r1, r2=twin._r2,
                 m11_0=model.m11_0_kg_m2, b=model.m11_cos_kg_m2, c=model.m11_cos2_kg_m2,
                 rotor_az=model.rotor_az_kg_m2, m22=model.m22_kg_m2 + model.rotor_el_kg_m2,
                 tv=0.0, v0=0.0, tlim1=math.inf, tlim2=math.inf, kexp1=0.0, gain1=0.0,
                 pmax1=0.0, kexp2=0.0, gain2=0.0, pmax2=0.0)
        if self.use_net == 1:
            g.update(tv=twin._tv, v0=twin._v0, tlim1=twin._tlim[0], tlim2=twin._tlim[1])
            for ax, net in enumerate(nets, start=1):
                g.update({f"kexp{ax}": net.k_exp, f"gain{ax}": net.gain,
                          f"pmax{ax}": net.p_max})
        self._G = np.array([float(g[k]) for k in GAINS])
        self._kind = SWITCH_KINDS[twin._sw]
        self._robust = int(twin._robust)
        self._out = np.empty((6, n))  # s1, s2, p1, p2, tau1, tau2 of the last tick
        self._tick = _Tick()
        self._nets = (_Net * 2)()
        self._paper = _Paper()
        if self.paper:
            c = twin._centres[:, 0]
            k = -0.5 / (twin._b * twin._b)  # as batch_rbf_layer
            self._ca = np.ascontiguousarray(-2.0 * k * c)
            self._cb = np.ascontiguousarray((4 * k) * (c * c))
            pp = self._paper
            pp.nodes, pp.k = c.size, k
            pp.ca, pp.cb = native.ptr(self._ca), native.ptr(self._cb)
            pp.ig1, pp.ig2 = twin._ig1, twin._ig2
            pp.kappa, pp.e_mod = twin._kappa, int(twin._wb == "e")
            pp.wmax = math.inf if twin._wmax is None else float(twin._wmax)
        self.reset()

    def reset(self) -> None:
        """Point the C at the twin's (just reset) state arrays."""
        twin, n = self.twin, self.twin.n
        self._rate = np.zeros((4, n))  # v1, v2, last q1, q2
        self._a_rate = native.ptr(self._rate)
        self._a_g = native.ptr(self._G)
        self._a_tick = ctypes.addressof(self._tick)
        self._a_nets = ctypes.addressof(self._nets)
        self._first = True
        self._a_paper = ctypes.addressof(self._paper)
        if self.paper:
            pp = self._paper
            pp.have_prev = 0
            self._sig = np.zeros(twin._w1.shape)  # σ of the last tick
            self._s_prev = np.zeros((2, n))  # s of the last tick
            twin._w1 = np.ascontiguousarray(twin._w1)
            twin._w2 = np.ascontiguousarray(twin._w2)
            pp.w1, pp.w2 = native.ptr(twin._w1), native.ptr(twin._w2)
            pp.sig = native.ptr(self._sig)
            pp.s1p, pp.s2p = native.ptr(self._s_prev[0]), native.ptr(self._s_prev[1])
            return
        if self.use_net != 1:
            return
        for cn, net in zip(self._nets, twin.networks, strict=True):
            # the C updates these in place: give it arrays of its own types, kept by the twin
            net.frozen = np.ascontiguousarray(net.frozen, dtype=bool)
            net.s = np.array(net.s, dtype=float)
            net.norm2 = np.array(net.norm2, dtype=float)
            net.p_raw = np.array(net.p_raw, dtype=float)
            net._centres_c = np.ascontiguousarray(net.centres[:, 0], dtype=float)
            cn.nodes = net._centres_c.size
            for name, arr in (("centres", net._centres_c), ("w", net.w), ("sig", net.sig),
                              ("p_raw", net.p_raw), ("s", net.s), ("norm2", net.norm2),
                              ("frozen", net.frozen), ("updates", net.updates),
                              ("frozen_ticks", net.frozen_ticks)):
                if not arr.flags.c_contiguous:  # pragma: no cover - the twin's own arrays
                    raise ValueError(f"network array {name} is not contiguous")
                setattr(cn, name, native.ptr(arr))

    def compute(self, dt: float, ref: tuple[float, float, float, float], q1: np.ndarray,
                q2: np.ndarray, est: Any) -> tuple[np.ndarray, ...]:
        """(s1, s2, p1, p2, tau1, tau2) of this tick (views of one fresh block)."""
        n = self.twin.n
        tk = self._tick
        tk.dt, (tk.qd1, tk.qd2, tk.dqd1, tk.dqd2) = dt, ref
        tk.first = int(self._first)
        self._first = False
        ins = [np.ascontiguousarray(a, dtype=float) for a in (
            q1, q2, est.theta_az_rad, est.theta_el_rad, est.omega_az_rad_s,
            est.omega_el_rad_s)]
        out = np.empty((6, n))
        a_out, row, p = native.ptr(out), 8 * n, native.ptr
        a_r = self._a_rate
        self._fn(n, self._a_g, self._kind, self._robust, self.use_net, self._a_tick,
                 *(p(a) for a in ins), a_r, a_r + row, a_r + 2 * row, a_r + 3 * row,
                 self._a_nets, self._a_paper, *(a_out + i * row for i in range(6)))
        self._paper.have_prev = 1
        return tuple(out)

    @property
    def rate_hat_rad_s(self) -> tuple[np.ndarray, np.ndarray]:
        """The relative-rate filter's output of the last tick (copies)."""
        return self._rate[0].copy(), self._rate[1].copy()
