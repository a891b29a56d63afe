"""The compiled kit through cffi, its bindings taken from the C header itself.

hil.dspkit.build writes, beside each library, the kit's headers preprocessed the way that
library was compiled (``gcc -E -P``, ``-DDSPKIT_REAL_DOUBLE`` for the double build, the
DSPKIT_* integer macros kept): ``<lib>.cdef.h``. :class:`Native` hands that text to
``cffi.FFI.cdef`` (ABI mode: no compiled extension) and dlopens the library, so every
signature and every struct (``dspkit_host_t``, ``dspkit_frame_t``, the controller's state)
is the header's; nothing is mirrored by hand. A :class:`Host` is one ``dspkit_host_t`` (a
DSP node with its controller) that Python owns, configured as ``stabilizer-dsp`` configures
it. The batch calls take numpy arrays, so the tests push 10^5 frames through C in one call.

Two builds of one source (dspkit_real.h): ``lib`` (float, the firmware's arithmetic) and
``lib_double`` (double, the host's); :attr:`Native.real` says which one is loaded.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import cffi
import numpy as np

from . import proto_c
from .presets_c import NEVER, TickReference

N_REASONS = len(proto_c.REJECTIONS) + 1
REASONS = ("ok", *proto_c.REJECTIONS)  # index = DSPKIT_REJ_* (dspkit_reason_names)
#: dspkit_host.h / dspkit.h constants the Python side names before a library is loaded;
#: :class:`Native` checks each against the loaded header
HOST_KILLED = 2  # DSPKIT_HOST_KILLED
RX_PAIR = 1  # DSPKIT_RX_PAIR
FLAG_EXTENDED, FLAG_REMOTE, FLAG_ERROR, FLAG_FD = 1, 2, 4, 8  # DSPKIT_FLAG_*
_CHECKED = {"DSPKIT_HOST_KILLED": HOST_KILLED, "DSPKIT_RX_PAIR": RX_PAIR,
            "DSPKIT_FLAG_EXTENDED": FLAG_EXTENDED, "DSPKIT_FLAG_REMOTE": FLAG_REMOTE,
            "DSPKIT_FLAG_ERROR": FLAG_ERROR, "DSPKIT_FLAG_FD": FLAG_FD, "DSPKIT_NEVER": NEVER,
            "DSPKIT_N_REASONS": N_REASONS}

#: numpy twin of dspkit_frame_t for the batch calls (checked against the header on load)
FRAME_DTYPE = np.dtype({"names": ["id", "flags", "dlc", "data"],
                        "formats": ["<u4", "u1", "u1", ("u1", 8)],
                        "offsets": [0, 4, 5, 6], "itemsize": 16})


def cdef_path(lib_path: Path) -> Path:
    """Where the build put the preprocessed header of the library ``lib_path``."""
    return Path(lib_path).with_suffix(".cdef.h")


@dataclass(frozen=True, slots=True)
class TxFrame:
    """A frame the kit sends (copied out of C)."""

    id: int
    dlc: int
    data: bytes


class Native:
    """One loaded build of the kit (its header's cdef, its library)."""

    def __init__(self, lib_path: Path) -> None:
        self.path = Path(lib_path)
        self.ffi = ffi = cffi.FFI()
        ffi.cdef(cdef_path(self.path).read_text(encoding="utf-8"))
        self.lib = lib = ffi.dlopen(str(self.path))
        if lib.dspkit_host_size() != ffi.sizeof("dspkit_host_t"):  # pragma: no cover
            raise RuntimeError(f"{self.path}: dspkit_host_t is {lib.dspkit_host_size()} bytes, "
                               f"its header says {ffi.sizeof('dspkit_host_t')}")
        #: the kit's floating type in this build: "float" or "double"
        self.real = "double" if ffi.sizeof("dspkit_real_t") == 8 else "float"
        self.real_dtype = np.dtype(np.float64 if self.real == "double" else np.float32)
        for name, want in _CHECKED.items():
            if getattr(lib, name) != want:  # pragma: no cover - the generator writes both
                raise RuntimeError(f"{self.path}: {name} = {getattr(lib, name)}, not {want}")
        frame = {f: ffi.offsetof("dspkit_frame_t", f) for f in FRAME_DTYPE.names}
        if (frame != {f: FRAME_DTYPE.fields[f][1] for f in FRAME_DTYPE.names}
                or ffi.sizeof("dspkit_frame_t") != FRAME_DTYPE.itemsize):  # pragma: no cover
            raise RuntimeError(f"{self.path}: dspkit_frame_t is not FRAME_DTYPE: {frame}")
        got = tuple(ffi.string(lib.dspkit_reason_names[i]).decode() for i in range(N_REASONS))
        if got != REASONS:  # pragma: no cover - the generator writes both
            raise RuntimeError(f"{self.path}: reasons {got} != {REASONS}")

    def ptr(self, ctype: str, a: np.ndarray) -> Any:
        """``a``'s data as a ``ctype *`` (a C-contiguous array the caller keeps alive)."""
        if not a.flags["C_CONTIGUOUS"]:  # pragma: no cover - every caller makes it so
            raise ValueError("a C-contiguous array is needed")
        return self.ffi.cast(f"{ctype} *", a.ctypes.data)

    # -- stateless codec ----------------------------------------------------------------
    def decode(self, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(reason codes, raw signals (n, 8) in DBC order) of FRAME_DTYPE frames."""
        frames = np.ascontiguousarray(frames, dtype=FRAME_DTYPE)
        n = len(frames)
        reasons = np.zeros(n, np.int32)
        fields = np.zeros((n, 8), np.int32)
        self.lib.dspkit_batch_decode(n, self.ptr("dspkit_frame_t", frames),
                                     self.ptr("int32_t", reasons), self.ptr("int32_t", fields))
        return reasons, fields

    def encode(self, msg_idx: np.ndarray, fields: np.ndarray) -> np.ndarray:
        """Payloads (n, 8) of messages ``msg_idx`` (index in the DBC) from raw signals."""
        msg_idx = np.ascontiguousarray(msg_idx, np.int32)
        fields = np.ascontiguousarray(fields, np.int32).reshape(len(msg_idx), 8)
        data = np.zeros((len(msg_idx), 8), np.uint8)
        self.lib.dspkit_batch_encode(len(msg_idx), self.ptr("int32_t", msg_idx),
                                     self.ptr("int32_t", fields), self.ptr("uint8_t", data))
        return data


@cache
def load(lib_path: Path) -> Native:
    return Native(lib_path)


class Host:
    """One dspkit_host_t: the C DSP node and its controller, configured like stabilizer-dsp.

    Parameters
    ----------
    native : the loaded kit (either build).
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
        ffi, lib = native.ffi, native.lib
        self.h = ffi.new("dspkit_host_t *")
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
        self._rx = ffi.new("dspkit_frame_t *")
        self._tx = ffi.new("dspkit_frame_t[2]")
        self._n = ffi.new("int *")
        self._rx_fn = lib.dspkit_host_rx

    def rx(self, frame_id: int, flags: int, dlc: int, data: bytes) -> tuple[int, list[TxFrame]]:
        """One received frame: (dspkit_host_rx's result, the frames to send)."""
        rx = self._rx
        rx.id = frame_id
        rx.flags = flags
        rx.dlc = dlc
        payload = bytes(data[:8])
        self.native.ffi.memmove(rx.data, payload, len(payload))
        result = self._rx_fn(self.h, rx, self._tx, self._n)
        return result, [self._copy(self._tx[i]) for i in range(self._n[0])]

    def _copy(self, f: Any) -> TxFrame:
        return TxFrame(int(f.id), int(f.dlc), bytes(self.native.ffi.buffer(f.data)))

    def heartbeat(self, now_ms: int) -> TxFrame | None:
        tx = self.native.ffi.new("dspkit_frame_t *")
        sent = self.native.lib.dspkit_host_heartbeat(self.h, now_ms & 0xFFFFFFFF, tx)
        return self._copy(tx[0]) if sent else None

    def stat(self, what: str, reason: int = 0) -> int:
        code = getattr(self.native.lib, f"DSPKIT_STAT_{what.upper()}")
        return int(self.native.lib.dspkit_host_stat(self.h, code + reason))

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
        nat = self.native
        frames = np.ascontiguousarray(frames, dtype=FRAME_DTYPE)
        n = len(frames)
        results = np.zeros(n, np.int32)
        ticks = np.zeros(n, np.int64)
        cap = 2 * n if max_tx is None else max_tx
        tx = np.zeros(cap, FRAME_DTYPE)
        sent = nat.lib.dspkit_batch_rx(self.h, n, nat.ptr("dspkit_frame_t", frames),
                                       nat.ptr("int32_t", results), nat.ptr("int64_t", ticks),
                                       nat.ptr("dspkit_frame_t", tx), cap)
        return results, ticks, tx[:min(sent, cap)]

    def controller_batch(self, ticks: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """Torques (n, 2) in the build's real type of the controller alone on raw counts
        (n, 4)."""
        nat = self.native
        ticks = np.ascontiguousarray(ticks, np.uint32)
        raw = np.ascontiguousarray(raw, np.int32).reshape(len(ticks), 4)
        tau = np.zeros((len(ticks), 2), nat.real_dtype)
        nat.lib.dspkit_batch_controller(self.h, len(ticks), nat.ptr("uint32_t", ticks),
                                        nat.ptr("int32_t", raw), nat.ptr("dspkit_real_t", tau))
        return tau


__all__ = ["FLAG_ERROR", "FLAG_EXTENDED", "FLAG_FD", "FLAG_REMOTE", "FRAME_DTYPE", "HOST_KILLED",
           "Host", "N_REASONS", "Native", "REASONS", "RX_PAIR", "TxFrame", "cdef_path", "load"]
