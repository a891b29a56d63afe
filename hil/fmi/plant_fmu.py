"""Any FMI 2.0 / 3.0 co-simulation FMU as the plant: ``--plant-fmu FILE.fmu`` (docs/fmi.md).

:func:`load_plant_fmu` checks an FMU once, before a run starts (FMPy there, FMI 2 or 3, a
co-simulation interface, a binary for this platform, the ports of the map with causality,
type and unit, one step of the preset's tick taken), each refusal one ConfigError line.
:class:`FmuPlant` is then the plant a run steps: the interface the loops use of
:class:`plant.Plant` (``dt_s``, ``step``, ``measure``, ``truth``, ``applied_torques``, the
counters). A step the FMU fails (doStep error, discard or fatal; a NaN or infinite
output) raises :class:`PlantFmuError` with the FMU's own log message; the runs catch it
and end as a dying DSP does (hil/run: zero torque, cause ``plant_fmu``).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import weakref
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hil.errors import ConfigError, PlantFault
from hil.fmi.plant_map import COUNTERS, HULL_PORTS, Binding, bind, read_map
from hil.fmi.slave import FmuCallError, Slave, open_slave
from plant.excitation import HullMotion
from plant.plant import HullSampler, Measurement, PlantTruth

__all__ = ["FmuPlant", "FmuSource", "PlantFmuError", "load_plant_fmu"]

BINARY_DIRS = {2: "linux64", 3: "x86_64-linux"}
EXTRA = "pip install -e '.[fmi]'"
_OUT_PORTS = ("q_az_enc", "q_el_enc", "omega_az_gyro", "omega_el_gyro", "theta_az",
              "theta_el", "q_az", "q_el", "tau_az_applied", "tau_el_applied") + HULL_PORTS


class PlantFmuError(PlantFault):
    """The plant FMU failed at plant time ``t_s`` (``str``: what, with its log message)."""


@dataclass
class FmuSource:
    """A checked plant FMU: what :func:`hil.run.factory.make_plant` builds a plant from."""

    path: Path
    md: Any  # FMPy's ModelDescription
    binding: Binding
    unzip_dir: str
    major: int
    map_path: Path | None = None
    notes: list[str] = field(default_factory=list)

    def describe(self) -> dict[str, Any]:
        """summary.json's ``plant_fmu``: the file, the version, the ports used and the notes
        (conversions, the ports it lacks and what stands in for them)."""
        ports = self.binding.ports
        theta = {axis: (ports[f"theta_{axis}"].name if f"theta_{axis}" in ports
                        else f"{ports[f'q_{axis}'].name} + hull" if f"q_{axis}" in ports
                        else f"{ports[f'q_{axis}_enc'].name} (encoder) + hull")
                 for axis in ("az", "el")}
        return {"file": str(self.path), "fmi_version": str(self.md.fmiVersion),
                "model": self.md.modelName, "map": str(self.map_path) if self.map_path else None,
                "ports": {p: v.name for p, v in ports.items()},
                "metrics_theta_from": theta,  # what the metrics scored as the true angle
                "notes": list(self.binding.notes) + self.notes}

    def plant(self, dt_s: float, excitation: HullMotion | None) -> FmuPlant:
        return FmuPlant(self, dt_s, excitation)


def _fail(path: Path, what: str) -> ConfigError:
    return ConfigError(f"--plant-fmu {path}: {what}")


def load_plant_fmu(path: Path, map_path: Path | None, dt_s: float,
                   excitation: HullMotion | None = None) -> FmuSource:
    """The FMU at ``path`` checked to serve as the plant at a tick of ``dt_s``; ConfigError
    (one line) naming what it lacks."""
    try:
        import fmpy
    except ImportError:
        raise ConfigError(f"--plant-fmu runs the FMU through FMPy, which is not installed: "
                          f"{EXTRA}") from None
    path = Path(path)
    if not path.is_file():
        raise _fail(path, "no such file")
    names = read_map(map_path)
    version = _fmi_version(path)
    if not version.startswith(("2.", "3.")):
        raise _fail(path, f"FMI {version}: only FMI 2.0 and 3.0 co-simulation FMUs are "
                          "supported")
    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as exc:  # noqa: BLE001 - FMPy raises anything for a bad file
        raise _fail(path, f"not a readable FMU ({type(exc).__name__}: "
                          f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    if md.coSimulation is None:
        raise _fail(path, "no co-simulation interface (model exchange only): a plant FMU must "
                          "be exported for co-simulation")
    major = int(version[0])
    ident = md.coSimulation.modelIdentifier
    binary = f"binaries/{BINARY_DIRS[major]}/{ident}.so"
    with zipfile.ZipFile(path) as zf:
        has = set(zf.namelist())
    if binary not in has:
        there = sorted({n.split("/")[1] for n in has if n.startswith("binaries/") and
                        n.count("/") >= 2 and n.split("/")[1]})
        raise _fail(path, f"no binary for this platform ({binary}; it has "
                          f"{', '.join(there) or 'none'}): build it from its sources "
                          "(fmpy.build.build_platform_binary) if it carries them")
    binding = bind(f"--plant-fmu {path}", md, names)
    unzip_dir = tempfile.mkdtemp(prefix="hil-plant-fmu-")
    src = FmuSource(path, md, binding, unzip_dir, major, map_path)
    weakref.finalize(src, shutil.rmtree, unzip_dir, True)
    fmpy.extract(str(path), unzip_dir)
    _probe(src, dt_s, excitation)
    if excitation is not None and not any(binding.has(p) for p in HULL_PORTS):
        src.notes.append("the scenario moves the hull, and the FMU has no hull port: it is "
                         "not applied (the recorded hull is zero)")
    step = md.defaultExperiment.stepSize if md.defaultExperiment else None
    if step is not None and abs(float(step) - dt_s) > 1e-12 * dt_s:
        src.notes.append(f"the FMU's default step is {float(step):g} s; it runs at the "
                         f"preset's tick, {dt_s:g} s (accepted by a trial step)")
    return src


def _fmi_version(path: Path) -> str:
    """The ``fmiVersion`` of the model description in the zip at ``path`` (read before FMPy
    parses it: FMI 1.0 is refused by its version, whatever else its file holds)."""
    import xml.etree.ElementTree as ET

    try:
        with zipfile.ZipFile(path) as zf, zf.open("modelDescription.xml") as f:
            for _, elem in ET.iterparse(f, events=("start",)):
                return str(elem.get("fmiVersion", "?"))
    except (zipfile.BadZipFile, KeyError, ET.ParseError, OSError) as exc:
        raise _fail(path, f"not an FMU (a zip with a modelDescription.xml): "
                          f"{type(exc).__name__}: {exc}") from None
    raise _fail(path, "its modelDescription.xml is empty")


def _probe(src: FmuSource, dt_s: float, excitation: HullMotion | None) -> None:
    """Instantiate, initialise and take one step of ``dt_s`` on a throw-away instance."""
    try:
        p = FmuPlant(src, dt_s, excitation)
    except PlantFmuError as exc:
        raise _fail(src.path, f"cannot be instantiated and initialised: {exc}") from None
    try:
        p.step(0.0, 0.0)
    except PlantFmuError as exc:
        raise _fail(src.path, f"refuses a step of {dt_s:g} s (the preset's tick; "
                              f"--rate-hz sets it): {exc}") from None
    finally:
        p.close()


class FmuPlant:
    """The plant as an FMU instance, stepped one tick at a time (module docstring)."""

    def __init__(self, src: FmuSource, dt_s: float, excitation: HullMotion | None) -> None:
        self.dt_s = float(dt_s)
        self.source = src
        b = src.binding
        self.tick = 0
        self.t_s = 0.0
        try:
            self._slave: Slave = open_slave(src.md, src.unzip_dir)
        except FmuCallError as exc:
            raise PlantFmuError(0.0, str(exc)) from None
        except Exception as exc:  # noqa: BLE001 - FMPy: library not loadable, no instance
            raise PlantFmuError(0.0, f"{type(exc).__name__}: {exc}") from None
        weakref.finalize(self, self._slave.close)
        s = self._slave
        self._tau_vr = s.vr_array([b.ports["tau_az_cmd"].vr, b.ports["tau_el_cmd"].vr])
        self._tau = s.real_array(2)
        self._tau_scale = (b.ports["tau_az_cmd"].factor, b.ports["tau_el_cmd"].factor)
        hull_in = [p for p in HULL_PORTS if b.has(p, "input")]
        self._hull_in = [HULL_PORTS.index(p) for p in hull_in]
        self._hull_in_scale = [(b.ports[p].factor, b.ports[p].offset) for p in hull_in]
        self._hull_vr = s.vr_array([b.ports[p].vr for p in hull_in])
        self._hull_vals = s.real_array(len(hull_in))
        self._sampler = HullSampler(excitation) if hull_in else None
        outs = [p for p in _OUT_PORTS if b.has(p, "output")]
        self._out_ports = outs
        self._out_vr = s.vr_array([b.ports[p].vr for p in outs])
        self._out = s.real_array(len(outs))
        self._conv = [(i, b.ports[p].factor, b.ports[p].offset) for i, p in enumerate(outs)
                      if b.ports[p].factor != 1.0 or b.ports[p].offset != 0.0]
        self._idx = {p: i for i, p in enumerate(outs)}
        kinds: dict[str, list[str]] = {}
        for p in COUNTERS:
            if b.has(p):
                kinds.setdefault(b.ports[p].kind, []).append(p)
        self._counters = [(ports, s.int_reader(kind, [b.ports[p].vr for p in ports]))
                          for kind, ports in kinds.items()]
        self._stop = False
        self.saturations_az = 0
        self.saturations_el = 0
        self.end_stop_hits = 0
        self._sat = (False, False)
        self._cmd = (0.0, 0.0)
        self._hull_now: tuple[float, ...] = (0.0,) * 7
        try:
            self._set_hull(0.0)
        except FmuCallError as exc:
            raise PlantFmuError(0.0, str(exc)) from None
        self._read(0.0, 0.0)

    @property
    def saturations(self) -> int:
        return self.saturations_az + self.saturations_el

    def close(self) -> None:
        self._slave.close()

    # -- the tick ---------------------------------------------------------------------------
    def _set_hull(self, t_s: float) -> None:
        if self._sampler is None:
            return
        h = self._sampler.at(t_s)
        self._hull_now = h
        vals = self._hull_vals
        for j, (i, (f, o)) in enumerate(zip(self._hull_in, self._hull_in_scale, strict=True)):
            vals[j] = f * h[i] + o
        self._slave.set_reals(self._hull_vr, vals)

    def step(self, tau_cmd_az_nm: float, tau_cmd_el_nm: float) -> None:
        """One tick of dt_s with the torque demands held (inputs set, doStep, outputs read);
        PlantFmuError if the FMU fails (the plant then stays at its last good tick)."""
        t = self.t_s
        t_next = (self.tick + 1) * self.dt_s
        tau = self._tau
        tau[0] = tau_cmd_az_nm * self._tau_scale[0]
        tau[1] = tau_cmd_el_nm * self._tau_scale[1]
        try:
            self._slave.set_reals(self._tau_vr, tau)
            self._slave.do_step(t, self.dt_s)
            self._set_hull(t + self.dt_s)  # plant.Plant's sample time of the hull, to the bit
        except FmuCallError as exc:
            raise PlantFmuError(t, f"the plant FMU failed in the step from t = {t:.6g} s: "
                                f"{exc}") from None
        self._read(t_next, t)
        self._cmd = (float(tau_cmd_az_nm), float(tau_cmd_el_nm))
        self.tick += 1
        self.t_s = t_next

    def _read(self, t_s: float, step_from_s: float) -> None:
        """The outputs at ``t_s``; a failure is dated ``step_from_s``, the start of the
        step that made them (the tick whose step failed, as for a doStep error)."""
        s, out = self._slave, self._out
        try:
            s.get_reals(self._out_vr, out)
        except FmuCallError as exc:
            raise PlantFmuError(step_from_s, f"the plant FMU failed at t = {t_s:.6g} s: "
                                f"{exc}") from None
        vals = out[:]
        for i, f, o in self._conv:
            vals[i] = f * vals[i] + o
        total = sum(vals)
        if total != total or total in (math.inf, -math.inf):
            bad = [p for p, v in zip(self._out_ports, vals, strict=True) if not math.isfinite(v)]
            said = list(s.log)[-3:]
            log = f": {' / '.join(said)}" if said else " (it logged nothing)"
            raise PlantFmuError(step_from_s, f"the plant FMU gave {', '.join(bad)} = "
                                f"{vals[self._idx[bad[0]]]!r} at t = {t_s:.6g} s{log}")
        if self._counters:
            try:
                self._read_counters()
            except FmuCallError as exc:
                raise PlantFmuError(step_from_s, f"the plant FMU failed at t = {t_s:.6g} s: "
                                    f"{exc}") from None
        self._vals = vals

    def _read_counters(self) -> None:
        got: dict[str, int] = {}
        for ports, read in self._counters:
            got.update(zip(ports, read(), strict=True))
        if "saturations_az" in got:
            self._sat = (got["saturations_az"] > self.saturations_az, self._sat[1])
            self.saturations_az = got["saturations_az"]
        if "saturations_el" in got:
            self._sat = (self._sat[0], got["saturations_el"] > self.saturations_el)
            self.saturations_el = got["saturations_el"]
        if "end_stop_hits" in got:
            self._stop = got["end_stop_hits"] > self.end_stop_hits
            self.end_stop_hits = got["end_stop_hits"]

    # -- what the loops read ------------------------------------------------------------------
    def _get(self, port: str, default: float) -> float:
        i = self._idx.get(port)
        return default if i is None else self._vals[i]

    def _hull(self) -> tuple[float, ...]:
        """The hull applied now: the FMU's hull outputs, else the hull fed in, else zero."""
        h = self._hull_now
        return tuple(self._get(p, h[i]) for i, p in enumerate(HULL_PORTS))

    def measure(self) -> Measurement:
        v, ix = self._vals, self._idx
        return Measurement(tick=self.tick, t_s=self.t_s, q_az_rad=v[ix["q_az_enc"]],
                           q_el_rad=v[ix["q_el_enc"]], omega_az_rad_s=v[ix["omega_az_gyro"]],
                           omega_el_rad_s=v[ix["omega_el_gyro"]])

    def applied_torques(self) -> tuple[float, float]:
        return (self._get("tau_az_applied", self._cmd[0]),
                self._get("tau_el_applied", self._cmd[1]))

    def truth(self) -> PlantTruth:
        """The FMU's true values where it has them; else (said in ``plant_fmu.notes``) the
        relative angles from the true inertial ones or the encoders, the inertial ones from
        the relative ones plus the hull, the rates from the gyros."""
        H = self._hull()
        v, ix = self._vals, self._idx
        enc = (v[ix["q_az_enc"]], v[ix["q_el_enc"]])
        gyro = (v[ix["omega_az_gyro"]], v[ix["omega_el_gyro"]])
        q, th = [], []
        for a, (axis, hull) in enumerate((("az", H[0]), ("el", H[3]))):
            qi = ix.get(f"q_{axis}")
            ti = ix.get(f"theta_{axis}")
            qa = v[qi] if qi is not None else (v[ti] - hull if ti is not None else enc[a])
            q.append(qa)
            th.append(v[ti] if ti is not None else qa + hull)
        tau = self.applied_torques()
        return PlantTruth(
            tick=self.tick, t_s=self.t_s, q_az_rad=q[0], q_el_rad=q[1],
            dq_az_rad_s=gyro[0] - H[1], dq_el_rad_s=gyro[1] - H[4],
            theta_az_rad=th[0], theta_el_rad=th[1], omega_az_rad_s=gyro[0],
            omega_el_rad_s=gyro[1], hull_yaw_rad=H[0], hull_pitch_rad=H[3],
            tau_az_nm=tau[0], tau_el_nm=tau[1], tau_cmd_az_nm=self._cmd[0],
            tau_cmd_el_nm=self._cmd[1], saturated_az=self._sat[0], saturated_el=self._sat[1],
            at_end_stop=self._stop, motor_az_rad=q[0])
