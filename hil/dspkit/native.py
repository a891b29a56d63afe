"""The compiled kit through ctypes: the host layer of hil/dspkit/c/host/dspkit_host.h.

:class:`Native` loads one build's ``libdspkit.so`` and declares its functions; a
:class:`Host` is one ``dspkit_host_t`` (a DSP node with its controller) in a buffer Python
owns, configured as ``stabilizer-dsp`` configures it. The batch calls take numpy arrays,
so the tests push 10^5 frames through C in one call.
"""

from __future__ import annotations

import ctypes
from collections import Counter
from ctypes import POINTER, c_char_p, c_double, c_float, c_int, c_size_t, c_uint8, c_uint32
from functools import cache
from pathlib import Path

import numpy as np

from . import proto_c
from .presets_c import NEVER, TickReference

N_REASONS = len(proto_c.REJECTIONS) + 1
REASONS = ("ok", *proto_c.REJECTIONS)  # index = DSPKIT_REJ_* (dspkit_reason_names)
HOST_KILLED = 2
RX_PAIR = 1
STAT = {"answered": 0, "clipped": 1, "state": 2, "flags": 3, "plant_finished": 4, "dead": 5,
        "last_tick": 6, "saturations": 7, "rejected": 16}


class Frame(ctypes.Structure):
    """dspkit_frame_t."""

    _fields_ = [("id", c_uint32), ("flags", c_uint8), ("dlc", c_uint8), ("data", c_uint8 * 8)]


#: numpy twin of dspkit_frame_t, for the batch calls
FRAME_DTYPE = np.dtype({"names": ["id", "flags", "dlc", "data"],
                        "formats": ["<u4", "u1", "u1", ("u1", 8)],
                        "offsets": [0, 4, 5, 6], "itemsize": ctypes.sizeof(Frame)})
FLAG_EXTENDED, FLAG_REMOTE, FLAG_ERROR, FLAG_FD = 1, 2, 4, 8


def _ptr(a: np.ndarray) -> ctypes.c_void_p:
    assert a.flags["C_CONTIGUOUS"]
    return ctypes.c_void_p(a.ctypes.data)


class Native:
    """One loaded build of the kit."""

    def __init__(self, lib_path: Path) -> None:
        self.path = Path(lib_path)
        lib = ctypes.CDLL(str(self.path))
        vp = ctypes.c_void_p
        sigs = {
            "dspkit_host_size": (c_size_t, []),
            "dspkit_host_init": (c_int, [vp, c_char_p, c_char_p]),
            "dspkit_host_timing": (None, [vp, c_float, c_uint32]),
            "dspkit_host_reference": (None, [vp, c_uint32, c_double, c_double, c_double,
                                             c_double]),
            "dspkit_host_reenable": (None, [vp, c_uint32]),
            "dspkit_host_faults": (None, [vp, c_uint32, c_uint32, c_uint32]),
            "dspkit_host_start": (None, [vp]),
            "dspkit_host_rx": (c_int, [vp, POINTER(Frame), POINTER(Frame), POINTER(c_int)]),
            "dspkit_host_heartbeat": (c_int, [vp, c_uint32, POINTER(Frame)]),
            "dspkit_host_stat": (c_uint32, [vp, c_int]),
            "dspkit_batch_decode": (None, [c_uint32, vp, vp, vp]),
            "dspkit_batch_encode": (None, [c_uint32, vp, vp, vp]),
            "dspkit_batch_rx": (c_uint32, [vp, c_uint32, vp, vp, vp, vp, c_uint32]),
            "dspkit_batch_controller": (None, [vp, c_uint32, vp, vp, vp]),
        }
        for name, (res, args) in sigs.items():
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        self.lib = lib
        names = (c_char_p * N_REASONS).in_dll(lib, "dspkit_reason_names")
        got = tuple(n.decode() for n in names)
        if got != REASONS:  # pragma: no cover - the generator writes both
            raise RuntimeError(f"{self.path}: reasons {got} != {REASONS}")

    # -- stateless codec ----------------------------------------------------------------
    def decode(self, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(reason codes, raw signals (n, 8) in DBC order) of FRAME_DTYPE frames."""
        frames = np.ascontiguousarray(frames, dtype=FRAME_DTYPE)
        n = len(frames)
        reasons = np.zeros(n, np.int32)
        fields = np.zeros((n, 8), np.int32)
        self.lib.dspkit_batch_decode(n, _ptr(frames), _ptr(reasons), _ptr(fields))
        return reasons, fields

    def encode(self, msg_idx: np.ndarray, fields: np.ndarray) -> np.ndarray:
        """Payloads (n, 8) of messages ``msg_idx`` (index in the DBC) from raw signals."""
        msg_idx = np.ascontiguousarray(msg_idx, np.int32)
        fields = np.ascontiguousarray(fields, np.int32).reshape(len(msg_idx), 8)
        data = np.zeros((len(msg_idx), 8), np.uint8)
        self.lib.dspkit_batch_encode(len(msg_idx), _ptr(msg_idx), _ptr(fields), _ptr(data))
        return data


@cache
def load(lib_path: Path) -> Native:
    return Native(lib_path)


class Host:
    """One dspkit_host_t: the C DSP node and its controller, configured like stabilizer-dsp.

    Parameters
    ----------
    native : the loaded kit.
    preset, controller : names compiled into it (a preset's ``name``; "pid", "smc", ...).
    dt_s, status_every_ticks : the run's tick and status period in ticks.
    reference : the scenario's reference in ticks (presets_c.tick_reference).
    reenable_after_ticks, kill_at_tick, stall_ticks : as presets_c computes them (NEVER).
    """

    def __init__(self, native: Native, preset: str, controller: str, *, dt_s: float,
                 status_every_ticks: int, reference: TickReference,
                 reenable_after_ticks: int = NEVER, kill_at_tick: int = NEVER,
                 stall_ticks: tuple[int, int] = (NEVER, NEVER)) -> None:
        self.native = native
        lib = native.lib
        self._buf = ctypes.create_string_buffer(lib.dspkit_host_size())
        self.h = ctypes.cast(self._buf, ctypes.c_void_p)
        rc = lib.dspkit_host_init(self.h, preset.encode(), controller.encode())
        if rc == -3:
            raise ValueError(f"the C kit {native.path}: preset {preset} has no gains for "
                             f"controller {controller!r}")
        if rc != 0:
            what = "preset" if rc == -1 else "controller"
            raise ValueError(f"the C kit {native.path} has no {what} "
                             f"{preset if rc == -1 else controller!r}")
        lib.dspkit_host_timing(self.h, dt_s, status_every_ticks)
        r = reference
        lib.dspkit_host_reference(self.h, r.step_tick, *r.qd_before_rad, *r.qd_after_rad)
        lib.dspkit_host_reenable(self.h, reenable_after_ticks)
        lib.dspkit_host_faults(self.h, kill_at_tick, *stall_ticks)
        lib.dspkit_host_start(self.h)
        self._rx = Frame()
        self._tx = (Frame * 2)()
        self._n = c_int(0)
        self._n_ref = ctypes.byref(self._n)
        self._rx_fn = lib.dspkit_host_rx

    def rx(self, frame_id: int, flags: int, dlc: int, data: bytes) -> tuple[int, list[Frame]]:
        """One received frame: (dspkit_host_rx's result, the frames to send)."""
        rx = self._rx
        rx.id = frame_id
        rx.flags = flags
        rx.dlc = dlc
        ctypes.memmove(rx.data, data, min(len(data), 8))
        result = self._rx_fn(self.h, rx, self._tx, self._n_ref)
        return result, [self._tx[i] for i in range(self._n.value)]

    def heartbeat(self, now_ms: int) -> Frame | None:
        tx = Frame()
        sent = self.native.lib.dspkit_host_heartbeat(self.h, now_ms & 0xFFFFFFFF, tx)
        return tx if sent else None

    def stat(self, what: str, reason: int = 0) -> int:
        return int(self.native.lib.dspkit_host_stat(self.h, STAT[what] + reason))

    def rejected(self) -> Counter:
        out: Counter = Counter()
        for code in range(1, N_REASONS):
            n = self.stat("rejected", code)
            if n:
                out[REASONS[code]] = n
        return out

    def rx_batch(self, frames: np.ndarray, max_tx: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(results, tick reference after each frame, frames sent) for FRAME_DTYPE frames."""
        frames = np.ascontiguousarray(frames, dtype=FRAME_DTYPE)
        n = len(frames)
        results = np.zeros(n, np.int32)
        ticks = np.zeros(n, np.int64)
        cap = 2 * n if max_tx is None else max_tx
        tx = np.zeros(cap, FRAME_DTYPE)
        sent = self.native.lib.dspkit_batch_rx(self.h, n, _ptr(frames), _ptr(results),
                                              _ptr(ticks), _ptr(tx), cap)
        return results, ticks, tx[:min(sent, cap)]

    def controller_batch(self, ticks: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """Torques (n, 2) float32 of the controller alone on raw counts (n, 4)."""
        ticks = np.ascontiguousarray(ticks, np.uint32)
        raw = np.ascontiguousarray(raw, np.int32).reshape(len(ticks), 4)
        tau = np.zeros((len(ticks), 2), np.float32)
        self.native.lib.dspkit_batch_controller(self.h, len(ticks), _ptr(ticks), _ptr(raw),
                                                _ptr(tau))
        return tau


__all__ = ["FLAG_ERROR", "FLAG_EXTENDED", "FLAG_FD", "FLAG_REMOTE", "FRAME_DTYPE", "Frame",
           "HOST_KILLED", "Host", "N_REASONS", "Native", "REASONS", "RX_PAIR", "load"]
