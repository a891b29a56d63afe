"""The sliding-mode law of the batched twins in C (hil/engine/c/batch_smc.c).

:class:`NativeSmcLaw` runs what :meth:`.smc.BatchSlidingMode._compute` does after
the estimator, for plain SMC, smc_rbf (the per-axis relative-rate network) and
smc_rbf_paper (the paper's network on [e1, e2, q1, q2]), in one C call per tick: the numpy
twin's arithmetic is ~60 small array operations per tick at smc_rbf's 10 nodes, mostly
numpy's per-call overhead at 1000 runs. It is built on plant/batch/c/lanes.h like
BatchPlant's C kernel (one to eight runs per vector, as the CPU allows). It takes the
twin's numbers from the twin's ``native_numbers()`` and keeps the state in the twin's own
arrays (the networks' ``w``, ``sig``, ``frozen``, counters, the paper's Ŵ), updated in
place, so the twin's attributes read the same either way.
tests/engine/test_controllers.py holds it to the scalar controllers within 1e-9
(kernel "c").
"""

from __future__ import annotations

import ctypes
import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from plant.batch import native

__all__ = ["NETWORKS", "NativeSmcLaw", "SWITCH_KINDS"]

SOURCE = Path(__file__).resolve().parent.parent / "c" / "batch_smc.c"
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


#: the law's kind -> batch_smc.c's use_net
NETWORKS = {"none": 0, "smc_rbf": 1, "paper": 2}


def _state_ptr(a: np.ndarray, dtype: Any) -> int:
    """The address of a state array the C updates in place (checked: its type, contiguous)."""
    if a.dtype != dtype or not a.flags.c_contiguous or not a.flags.writeable:
        raise ValueError(f"a network state array is {a.dtype}, not a contiguous {dtype}")
    return native.ptr(a)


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
        g = dict(twin.native_numbers())
        self.use_net = NETWORKS[g["network"]]
        base = dict(tv=0.0, v0=0.0, tlim1=math.inf, tlim2=math.inf, kexp1=0.0, gain1=0.0,
                    pmax1=0.0, kexp2=0.0, gain2=0.0, pmax2=0.0)
        self._G = np.array([float({**base, **g}[k]) for k in GAINS])
        self._kind = SWITCH_KINDS[g["switching"]]
        self._robust = int(g["robust"])
        self._tick = _Tick()
        self._nets = (_Net * 2)()
        self._paper = _Paper()
        if self.use_net == NETWORKS["paper"]:
            c = np.asarray(g["centres"], dtype=float)
            k = -0.5 / (g["width"] * g["width"])  # as batch_rbf_layer
            self._ca = np.ascontiguousarray(-2.0 * k * c)
            self._cb = np.ascontiguousarray((4 * k) * (c * c))
            pp = self._paper
            pp.nodes, pp.k = c.size, k
            pp.ca, pp.cb = native.ptr(self._ca), native.ptr(self._cb)
            pp.ig1, pp.ig2 = g["ig1"], g["ig2"]
            pp.kappa, pp.e_mod = g["kappa"], int(g["e_mod"])
            pp.wmax = math.inf if g["wmax"] is None else float(g["wmax"])
        self._centres = [np.ascontiguousarray(net.centres[:, 0], dtype=float)
                         for net in g.get("networks", ())]
        self.reset()

    def reset(self) -> None:
        """Point the C at the twin's (just reset) state arrays."""
        twin, n = self.twin, self.twin.n
        self._rate = np.zeros((4, n))  # v1, v2, last q1, q2
        self._a_rate = native.ptr(self._rate)
        self._a_g = native.ptr(self._G)
        self._a_tick = ctypes.addressof(self._tick)
        self._a_nets = ctypes.addressof(self._nets)
        self._a_paper = ctypes.addressof(self._paper)
        self._first = True
        if self.use_net == NETWORKS["paper"]:
            pp = self._paper
            pp.have_prev = 0
            w1, w2 = twin.weight_columns()
            self._sig = np.zeros(w1.shape)  # σ of the last tick
            self._s_prev = np.zeros((2, n))  # s of the last tick
            pp.w1, pp.w2 = _state_ptr(w1, float), _state_ptr(w2, float)
            pp.sig = native.ptr(self._sig)
            pp.s1p, pp.s2p = native.ptr(self._s_prev[0]), native.ptr(self._s_prev[1])
        elif self.use_net == NETWORKS["smc_rbf"]:
            for cn, net, centres in zip(self._nets, twin.networks, self._centres, strict=True):
                # the twin's own arrays (fresh from its reset), updated in place by the C
                cn.nodes = centres.size
                cn.centres = native.ptr(centres)
                for name, dtype in (("w", float), ("sig", float), ("p_raw", float),
                                    ("s", float), ("norm2", float), ("frozen", bool),
                                    ("updates", np.int64), ("frozen_ticks", np.int64)):
                    setattr(cn, name, _state_ptr(getattr(net, name), dtype))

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
