"""One co-simulation instance of an FMU (FMI 2.0 or 3.0) through FMPy's low-level classes,
called with value-reference arrays built once.

FMPy's ``getReal([...])`` builds two ctypes arrays and a list per call and its ``_call``
wrapper checks the status in Python; at 1 kHz that is most of an FMU plant's tick. Here
the FMI functions are the library's own ctypes functions (FMPy has set their argument
types when it loaded them), each called on arrays made at start: a tick is one set, one
doStep and one get per value type, and the status is checked here, so that a failing FMU
is reported with its own log message (:class:`FmuStepError`).
"""

from __future__ import annotations

import ctypes
from collections import deque
from collections.abc import Sequence
from typing import Any

__all__ = ["FmuCallError", "Slave", "open_slave"]

OK_STATUS = (0, 1)  # fmi2OK / fmi3OK, Warning
STATUS_WORDS = ("ok", "warning", "discard", "error", "fatal", "pending")


class FmuCallError(RuntimeError):
    """An FMI call returned discard, error or fatal: ``function``, ``status`` and the FMU's
    last log messages in the text."""

    def __init__(self, function: str, status: int, log: Sequence[str]) -> None:
        word = STATUS_WORDS[status] if 0 <= status < len(STATUS_WORDS) else str(status)
        said = f": {' / '.join(log)}" if log else " (it logged nothing)"
        super().__init__(f"{function} returned {word}{said}")
        self.function = function
        self.status = status


class Slave:
    """One instance: :meth:`set_reals` / :meth:`do_step` / :meth:`get_reals` /
    :meth:`get_ints` on fixed value-reference arrays, :meth:`close` to free it."""

    def __init__(self, major: int, fmu: Any, dll: Any, log: deque[str]) -> None:
        self.major = major
        self._fmu = fmu  # keeps FMPy's object (callbacks, library) alive
        self._dll = dll
        self._c = fmu.component
        self.log = log
        self._closed = False
        if major == 2:
            self._set_real = dll.fmi2SetReal
            self._get_real = dll.fmi2GetReal
            self._do_step = dll.fmi2DoStep
        else:
            self._set_real = dll.fmi3SetFloat64
            self._get_real = dll.fmi3GetFloat64
            self._do_step = dll.fmi3DoStep
            self._flags = tuple(ctypes.c_bool() for _ in range(3))
            self._last_t = ctypes.c_double()
            self._flag_refs = tuple(ctypes.byref(f) for f in self._flags) + (
                ctypes.byref(self._last_t),)

    def _check(self, function: str, status: int) -> None:
        if status not in OK_STATUS:
            raise FmuCallError(function, status, list(self.log)[-3:])

    def vr_array(self, vrs: Sequence[int]) -> Any:
        return (ctypes.c_uint32 * len(vrs))(*vrs)

    def real_array(self, n: int) -> Any:
        return (ctypes.c_double * n)()

    def set_reals(self, vr: Any, values: Any) -> None:
        n = len(vr)
        if self.major == 2:
            status = self._set_real(self._c, vr, n, values)
        else:
            status = self._set_real(self._c, vr, n, values, n)
        if status not in OK_STATUS:
            self._check("setReal", status)

    def get_reals(self, vr: Any, out: Any) -> None:
        n = len(vr)
        if self.major == 2:
            status = self._get_real(self._c, vr, n, out)
        else:
            status = self._get_real(self._c, vr, n, out, n)
        if status not in OK_STATUS:
            self._check("getReal", status)

    def int_reader(self, kind: str, vrs: Sequence[int]) -> Any:
        """A callable returning the integer values of ``vrs`` (all of type ``kind``), its
        arrays built here once."""
        vr = self.vr_array(vrs)
        n = len(vrs)
        c = self._c
        if self.major == 2:
            out2 = (ctypes.c_int * n)()
            fn2 = self._dll.fmi2GetInteger

            def read2() -> list[int]:
                status = fn2(c, vr, n, out2)
                if status not in OK_STATUS:
                    self._check("fmi2GetInteger", status)
                return out2[:]

            return read2
        ctype = {"Int64": ctypes.c_int64, "Int32": ctypes.c_int32, "Int16": ctypes.c_int16,
                 "Int8": ctypes.c_int8, "UInt64": ctypes.c_uint64, "UInt32": ctypes.c_uint32,
                 "UInt16": ctypes.c_uint16, "UInt8": ctypes.c_uint8}[kind]
        out3 = (ctype * n)()
        fn3 = getattr(self._dll, f"fmi3Get{kind}")

        def read3() -> list[int]:
            status = fn3(c, vr, n, out3, n)
            if status not in OK_STATUS:
                self._check(f"fmi3Get{kind}", status)
            return out3[:]

        return read3

    def do_step(self, t_s: float, h_s: float) -> None:
        if self.major == 2:
            status = self._do_step(self._c, t_s, h_s, 1)
        else:
            r = self._flag_refs
            status = self._do_step(self._c, t_s, h_s, True, r[0], r[1], r[2], r[3])
            if status in OK_STATUS and self._flags[1].value:
                raise FmuCallError("fmi3DoStep (terminateSimulation)", 1,
                                   list(self.log)[-3:])
        if status not in OK_STATUS:
            self._check("doStep", status)

    def close(self) -> None:
        """Terminate and free the instance (once; errors of a dead FMU are ignored)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._fmu.terminate()
        except Exception:  # noqa: BLE001 - a failed FMU may refuse to terminate
            pass
        try:
            self._fmu.freeInstance()
        except Exception:  # noqa: BLE001
            pass


def open_slave(md: Any, unzip_dir: str, instance: str = "plant") -> Slave:
    """Instantiate and initialise (start time 0) the FMU of ``md`` unzipped in
    ``unzip_dir``; its log messages go to the slave's ``log``. FmuCallError on a refusal."""
    log: deque[str] = deque(maxlen=20)
    major = int(str(md.fmiVersion).split(".")[0])
    ident = md.coSimulation.modelIdentifier
    guid = md.guid if major == 2 else md.instantiationToken
    if major == 2:
        from fmpy.fmi2 import (
            FMU2Slave,
            defaultCallbacks,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        def logger2(env: Any, name: Any, status: int, category: Any, message: bytes) -> None:
            log.append(message.decode(errors="replace"))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger2)
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        fmu: Any = FMU2Slave(guid=guid, unzipDirectory=unzip_dir, modelIdentifier=ident,
                             instanceName=instance)
        fmu.instantiate(callbacks=callbacks, loggingOn=False)
        slave = Slave(2, fmu, fmu.dll, log)
        _init(slave, lambda: (fmu.setupExperiment(startTime=0.0),
                              fmu.enterInitializationMode(), fmu.exitInitializationMode()))
        return slave
    from fmpy.fmi3 import FMU3Slave

    def logger3(env: Any, status: int, category: Any, message: bytes) -> None:
        log.append(message.decode(errors="replace"))

    fmu = FMU3Slave(guid=guid, unzipDirectory=unzip_dir, modelIdentifier=ident,
                    instanceName=instance)
    fmu.instantiate(logMessage=logger3)
    slave = Slave(3, fmu, fmu.dll, log)
    _init(slave, lambda: (fmu.enterInitializationMode(startTime=0.0),
                          fmu.exitInitializationMode()))
    return slave


def _init(slave: Slave, calls: Any) -> None:
    from fmpy.fmi1 import FMICallException

    try:
        calls()
    except FMICallException as exc:
        slave.close()
        raise FmuCallError(exc.function, exc.status, list(slave.log)[-3:]) from None
