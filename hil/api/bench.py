"""``Bench``: a bus opened once, many runs on it, each a :class:`hil.api.Run`.

    with Bench(bus="virtual", dsp="python", preset="bench") as bench:
        run = bench.run(scenario="step", duration_s=2.0, mode="lockstep")
        assert run.ended == "completed"

``dsp``: "python" (the software DSP, hil.loop.dsp_side), "c" (the DSP kit's C: in process
on in-process buses, ``stabilizer-dsp`` on SocketCAN), "external" (the bench: the plant side
only, against whatever DSP is on the bus, as ``hil run``). Every option of ``hil loop`` /
``hil run`` is a keyword, named as the flag without dashes (``duration_s``, ``faults``,
``watchdog_ms`` ...; hil.api.options.DEFAULTS lists them); the Bench's keywords are every
run's defaults, a run's own override them.

Between runs (hil.run.start_safe): with ``dsp="external"`` the DSP stays up from one run to
the next and expects the re-enable handshake after a safe state, so a run that ended in a
safe state makes the next run start in it (:attr:`Bench.carried`): zero torque until the
DSP sends REENABLE_REQUEST, then ENABLE. A software DSP starts afresh with each run, so its
Bench carries nothing unless made with ``carry_safe=True``; ``start_safe=True`` starts any
one run safe.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from types import TracebackType
from typing import Any

import can

from hil.api import compose
from hil.api.options import DEFAULTS, namespace
from hil.api.run import Run
from hil.errors import ConfigError
from hil.run.start_safe import StartSafe, carried_from

DSP_KINDS = ("python", "c", "external")


def drain(bus: can.BusABC) -> int:
    """Read and drop every frame waiting on ``bus`` (a previous run's last answers and
    heartbeats); returns how many.

    On a bus that hands a node its own frames back (udp_multicast: hil.bus.echo), a
    receive that found only our echo returns None with more frames waiting: draining
    stopped there, and a DSP heartbeat of the last run, left behind, made the next run
    start before a DSP restarted for it was listening. It goes on while echoes were
    dropped (``echoes_dropped`` grew).
    """
    n = 0
    while True:
        echoes = getattr(bus, "echoes_dropped", 0)
        if bus.recv(0.0) is not None:
            n += 1
        elif getattr(bus, "echoes_dropped", 0) == echoes:
            return n


class Bench:
    """A bus and a DSP kind for many runs; a context manager (the bus is shut on exit).

    Parameters
    ----------
    bus : "virtual", "udp", "vcan0", "can0" or a bus profile YAML path (configs/buses/).
    dsp : "python", "c" or "external" (see the module's docstring).
    preset : preset name (configs/presets/) or YAML path.
    out_dir : where the run directories go: ``out_dir/NNN-<scenario>`` per run (default
        ``runs/bench``); a run's ``out=`` names its own.
    carry_safe : a run that ended in a safe state makes the next start in it (default: True
        for ``dsp="external"``, which cannot be turned off: the bench DSP expects the
        re-enable handshake; False for the software DSPs, which start afresh each run).
    options : defaults of every run (bridge options: ``watchdog_ms``, ``reenable_after_ms``,
        ``wait_dsp_s``, ``spin_ms``, ``start_safe`` ...).
    """

    def __init__(self, bus: str = "virtual", dsp: str = "python", preset: str = "bench", *,
                 out_dir: str | Path = "runs/bench", carry_safe: bool | None = None,
                 **options: Any) -> None:
        if dsp not in DSP_KINDS:
            raise ConfigError(f"dsp must be one of {', '.join(DSP_KINDS)}, got {dsp!r}")
        if carry_safe not in (None, True, False):
            raise ConfigError(f"carry_safe must be True or False, got {carry_safe!r}")
        if dsp == "external" and carry_safe is False:
            raise ConfigError("carry_safe=False: a Bench on an external DSP always carries a "
                              "run's safe state into the next (the DSP expects the re-enable "
                              "handshake); a new Bench starts afresh")
        for name in ("bus", "dsp_impl"):
            if name in options:
                raise ConfigError(f"{name} is the Bench's own (Bench(bus=..., dsp=...))")
        namespace(**options)  # unknown names refused now, not at the first run
        from hil.config.bus_profile import load_bus_profile

        self.bus, self.dsp, self.preset = bus, dsp, preset
        self.profile = load_bus_profile(bus)
        self.out_dir = Path(out_dir)
        self.options = options
        self.runs: list[Run] = []
        self.carry_safe = dsp == "external" if carry_safe is None else carry_safe
        #: the safe state the last run ended in, which the next run starts in (carry_safe)
        self.carried: StartSafe | None = None
        self._count = itertools.count(1)
        self._plant_bus: can.BusABC | None = None
        self._buses: tuple[can.BusABC, can.BusABC] | None = None

    # -- lifecycle -------------------------------------------------------------------------
    def open(self) -> Bench:
        """Open the bus (once; :meth:`run` opens it if needed)."""
        if self._plant_bus is not None or self._buses is not None:
            return self
        if self.dsp == "external":
            from hil.bus.open import open_bus

            self._plant_bus = open_bus(self.profile)
        elif self.profile.host_dsp == "inline":
            from hil.run.bridge import inline_buses

            self._buses = inline_buses(self.profile)
        # else: the software DSP runs as a child process per run, which opens its own end
        # of the bus, as does the plant's run (hil.run.bridge.run_loop)
        return self

    def close(self) -> None:
        """Shut the bus."""
        for bus in ([self._plant_bus] if self._plant_bus else []) + list(self._buses or ()):
            bus.shutdown()
        self._plant_bus, self._buses = None, None

    def __enter__(self) -> Bench:
        return self.open()

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # -- runs ------------------------------------------------------------------------------
    def options_of(self, **options: Any) -> Any:
        """The Namespace of one run: DEFAULTS, the Bench's options, then ``options``."""
        for name in ("bus", "dsp_impl"):
            if name in options:
                raise ConfigError(f"{name} is the Bench's own (Bench(bus=..., dsp=...))")
        merged = {**self.options, **options}
        if "out" not in options:
            label = options.get("scenario", merged.get("scenario", DEFAULTS["scenario"]))
            merged["out"] = str(self.out_dir / f"{next(self._count):03d}-{label}")
        merged.setdefault("preset", self.preset)
        impl = self.dsp if self.dsp != "external" else DEFAULTS["dsp_impl"]
        return namespace(bus=self.bus, dsp_impl=impl, **merged)

    def run(self, **options: Any) -> Run:
        """One run on the open bus: ``scenario`` ("step", "road", "replay"), ``duration_s``,
        ``controller``, ``mismatch``, ``faults``, ``seed``, ``mode`` ("realtime",
        "lockstep") and every other option of the CLI. Returns its :class:`Run`; a bad
        option raises :class:`hil.errors.ConfigError` (one line) before anything runs."""
        args = self.options_of(**options)
        self.open()
        carried = self.carried if self.carry_safe else None
        if self.dsp == "external":
            assert self._plant_bus is not None
            drain(self._plant_bus)  # the last run's frames must not answer this run's ticks
            summary, out = compose.plant(args, bus=self._plant_bus, start_safe=carried)
        else:
            for bus in self._buses or ():
                drain(bus)
            summary, out = compose.loop(args, buses=self._buses, start_safe=carried)
        run = Run(summary, out, traffic_name=args.traffic)
        self.runs.append(run)
        if self.carry_safe:
            self.carried = carried_from(summary, out)
        return run


def simulate(**options: Any) -> Run:
    """The offline closed loop (``hil sim``): no bus, as fast as it goes. Keywords as for
    :meth:`Bench.run` (and ``quantize_wire``, ``dsp_impl``)."""
    args = namespace(**options)
    summary, out = compose.sim(args)
    return Run(summary, out)
