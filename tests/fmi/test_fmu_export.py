"""hil fmu-export: the FMU passes FMPy's validation and, run in FMPy on the torques of a
recorded ``hil sim`` run, gives that run's angles (the C tick is plant.Plant's to the bit).

The torques fed are the signals' ``tau_cmd_*_nm``: row k's is the command the plant held
over tick k (after the bridge's saturation), and row k's angles are the plant at t = k·dt,
before that tick, which is FMPy's output at time k·dt.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
if shutil.which("gcc") is None and shutil.which("cc") is None:  # pragma: no cover
    pytest.skip("no C compiler for the FMU's binary", allow_module_level=True)

from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from hil.cli.main import main as hil  # noqa: E402
from hil.config.preset import load_preset  # noqa: E402
from hil.config.scenarios import ScenarioSpec, build  # noqa: E402
from hil.fmi.description import BINARY_DIRS  # noqa: E402
from hil.fmi.variables import PORTS  # noqa: E402
from hil.record.signals_file import read_signals  # noqa: E402
from plant import Plant  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
STEP_S = 2.5  # the step of Eq. 16 is at 2 s
ROAD_S = 1.5
ROAD = ("--scenario", "road", "--road-class", "E", "--speed-kmh", "30", "--seed", "7",
        "--duration-s", str(ROAD_S))
# recorded column -> FMU output that must equal it
SAME = {"theta_az_rad": "theta_az", "theta_el_rad": "theta_el", "q_az_rad": "q_az",
        "q_el_rad": "q_el", "q_enc_az_rad": "q_az_enc", "q_enc_el_rad": "q_el_enc",
        "tau_applied_az_nm": "tau_az_applied", "tau_applied_el_nm": "tau_el_applied",
        "hull_yaw_rad": "hull_yaw", "hull_pitch_rad": "hull_pitch"}


def export(tmp: Path, name: str, *args: str) -> Path:
    out = tmp / name
    assert hil(["fmu-export", str(out), *args]) == 0
    return out


def record(tmp: Path, name: str, *args: str) -> dict[str, np.ndarray]:
    out = tmp / name
    assert hil(["sim", "--out", str(out), *args]) == 0
    return read_signals(out / "signals.csv")


def torques(sig: dict[str, np.ndarray]) -> np.ndarray:
    u = np.zeros(sig["t_s"].size, dtype=[("time", float), ("tau_az_cmd", float),
                                          ("tau_el_cmd", float)])
    u["time"] = sig["t_s"]
    u["tau_az_cmd"] = sig["tau_cmd_az_nm"]
    u["tau_el_cmd"] = sig["tau_cmd_el_nm"]
    return u


def run(fmu: Path, sig: dict[str, np.ndarray], **kw: object) -> np.ndarray:
    t = sig["t_s"]
    return simulate_fmu(str(fmu), input=torques(sig), stop_time=float(t[-1]),
                        output_interval=float(t[1] - t[0]), **kw)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fmu")


@pytest.fixture(scope="module")
def step_run(tmp: Path) -> dict[str, np.ndarray]:
    return record(tmp, "step", "--duration-s", str(STEP_S))


@pytest.fixture(scope="module")
def road_run(tmp: Path) -> dict[str, np.ndarray]:
    return record(tmp, "road", *ROAD)


@pytest.fixture(scope="module", params=["2", "3"], ids=["fmi2", "fmi3"])
def version(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.fixture(scope="module")
def step(tmp: Path, version: str, step_run) -> tuple[Path, dict[str, np.ndarray]]:
    return export(tmp, f"step{version}.fmu", "--fmi-version", version), step_run


@pytest.fixture(scope="module")
def road(tmp: Path, version: str, road_run) -> tuple[Path, dict[str, np.ndarray]]:
    return export(tmp, f"road{version}.fmu", "--fmi-version", version, *ROAD), road_run


def source_files(z: zipfile.ZipFile) -> list[str]:
    """The compilation units an importer reads: FMI 2's <SourceFiles>, FMI 3's
    sources/buildDescription.xml."""
    md = ET.fromstring(z.read("modelDescription.xml"))
    if md.get("fmiVersion") == "2.0":
        return [f.get("name") for f in md.iter("File")]
    bd = ET.fromstring(z.read("sources/buildDescription.xml"))
    return [f.get("name") for f in bd.iter("SourceFile")]


def test_the_fmu_passes_fmpys_validation(step, road):
    for fmu, _ in (step, road):
        assert validate_fmu(str(fmu)) == []


def test_the_fmu_holds_its_binary_its_sources_and_the_names_of_the_issue(road, version):
    fmu, _ = road
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        listed = set(source_files(z))
        md = ET.fromstring(z.read("modelDescription.xml"))
    assert md.get("fmiVersion") == f"{version}.0"
    assert f"{BINARY_DIRS[version]}/stabilizer_plant.so" in names
    assert "resources/hull_motion.csv" in names
    assert listed and {f"sources/{n}" for n in listed} <= names
    d = read_model_description(str(fmu))
    by = {v.name: v for v in d.modelVariables}
    want = {"tau_az_cmd": ("input", "N.m"), "tau_el_cmd": ("input", "N.m"),
            "q_az_enc": ("output", "rad"), "q_el_enc": ("output", "rad"),
            "omega_az_gyro": ("output", "rad/s"), "omega_el_gyro": ("output", "rad/s"),
            "theta_az": ("output", "rad"), "theta_el": ("output", "rad")}
    for name, (causality, unit) in want.items():
        assert (by[name].causality, by[name].unit) == (causality, unit), name
    assert {u.name for u in d.unitDefinitions} >= {"N.m", "rad", "rad/s"}
    assert float(d.defaultExperiment.stepSize) == load_preset("bench").dt_s
    assert float(d.defaultExperiment.stopTime) == ROAD_S
    # the road is fixed at export, shown as constants
    assert by["road.class"].start == "E" and by["road.seed"].start == "7"
    assert by["road.class"].variability == "constant"
    assert float(by["plant.body.m2_kg"].start) == load_preset("bench").plant.body.m2_kg


def test_the_binary_needs_no_python(step, version):
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("no readelf to list the binary's libraries")
    fmu, _ = step
    d = Path(fmu).parent / f"unzipped-step{version}"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    lib = d / BINARY_DIRS[version] / "stabilizer_plant.so"
    dyn = subprocess.run([readelf, "-d", str(lib)],
                         capture_output=True, text=True, check=True).stdout
    needed = [ln for ln in dyn.splitlines() if "NEEDED" in ln]
    assert needed and not any("python" in ln for ln in needed)


@pytest.mark.parametrize("case", ["step", "road"])
def test_fmpy_on_the_recorded_torques_gives_the_recorded_run(case, request, version):
    fmu, sig = request.getfixturevalue(case)
    res = run(fmu, sig)
    assert res.size == sig["t_s"].size
    np.testing.assert_array_equal(res["time"], sig["t_s"])
    for col, out in SAME.items():
        assert np.all(np.isfinite(sig[col])), col
        np.testing.assert_allclose(res[out], sig[col], rtol=0, atol=1e-12, err_msg=out)
    # not a run that stands still: the step moved the gun, the road moved the hull
    assert np.ptp(sig["theta_az_rad"]) > 0.1 if case == "step" else \
        np.ptp(sig["hull_pitch_rad"]) > 1e-3


def test_the_gyros_are_the_plants_noise_free_measurement(road):
    """The FMU's gyros: plant.Plant's measurement with the gyro noise off (bias kept),
    checked against a Plant driven here by the same torques; and the recorded (noisy)
    gyros differ from them by noise of the preset's size."""
    fmu, sig = road
    res = run(fmu, sig)
    preset = load_preset("bench")
    sensors = preset.plant.sensors
    quiet = dataclasses.replace(preset.plant, sensors=dataclasses.replace(
        sensors, az=dataclasses.replace(sensors.az, gyro_noise_std_rad_s=0.0),
        el=dataclasses.replace(sensors.el, gyro_noise_std_rad_s=0.0)))
    spec = ScenarioSpec(name="road", road_class="E", speed_kmh=30.0, seed=7, duration_s=ROAD_S)
    plant = Plant(quiet, preset.dt_s, build(spec, preset.dt_s).excitation)
    gyro = []
    for k in range(sig["t_s"].size):
        m = plant.measure()
        gyro.append((m.omega_az_rad_s, m.omega_el_rad_s))
        plant.step(sig["tau_cmd_az_nm"][k], sig["tau_cmd_el_nm"][k])
    gyro_arr = np.array(gyro)
    np.testing.assert_array_equal(res["omega_az_gyro"], gyro_arr[:, 0])
    np.testing.assert_array_equal(res["omega_el_gyro"], gyro_arr[:, 1])
    noise = sig["omega_gyro_az_rad_s"] - res["omega_az_gyro"]
    std = sensors.az.gyro_noise_std_rad_s
    assert 0.9 * std < np.std(noise) < 1.1 * std


def test_a_step_of_several_ticks_is_those_ticks_with_the_torque_held(step):
    """doStep(n·dt) = n ticks with the input held: the torque of every other row, held for
    two ticks, gives at even rows what one-tick steps on that held sequence give."""
    fmu, sig = step
    held = {k: v.copy() for k, v in sig.items()}
    for col in ("tau_cmd_az_nm", "tau_cmd_el_nm"):
        held[col][1::2] = held[col][0::2][: held[col][1::2].size]
    one = run(fmu, held)
    t = sig["t_s"]
    two = simulate_fmu(str(fmu), input=torques(held), stop_time=float(t[-1]),
                       output_interval=2 * float(t[1] - t[0]))
    assert two.size < one.size
    rows = np.rint(two["time"] / float(t[1] - t[0])).astype(int)
    np.testing.assert_array_equal(two["time"], one["time"][rows])
    for out in ("theta_az", "theta_el", "q_el_enc"):
        np.testing.assert_array_equal(two[out], one[out][rows], err_msg=out)


@pytest.mark.parametrize("how", ["gcc", "fmpy-cmake"])
def test_the_sources_build_the_same_fmu(step, tmp, how, version):
    """A source-code FMU: its sources/ alone, compiled as an importer would (the files of
    <SourceFiles> and the FMI headers: by hand with -std=c99, or by FMPy's own CMake build
    of a source-code FMU), run as the shipped binary does."""
    from hil.fmi.export import fmi_headers

    fmu, sig = step
    d = (tmp / f"rebuilt-{how}-{version}").resolve()
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
        files = [str(d / "sources" / name) for name in source_files(z)]
    lib = d / BINARY_DIRS[version] / "stabilizer_plant.so"
    lib.unlink()
    if how == "gcc":
        cc = shutil.which("gcc") or shutil.which("cc")
        subprocess.run([cc, "-std=c99", "-O2", "-fPIC", "-shared", f"-I{fmi_headers()}",
                        *files, "-o", str(lib), "-lm"], check=True, capture_output=True)
    else:
        if shutil.which("cmake") is None:
            pytest.skip("no cmake for FMPy's build of a source-code FMU")
        from fmpy.build import build_platform_binary

        build = tmp / f"cmake-{how}-{version}"
        build.mkdir()
        build_platform_binary(d, build_dir=build)
    assert lib.is_file()
    res = run(d, sig)
    ref = run(fmu, sig)
    for out in ("theta_az", "theta_el", "q_az_enc", "omega_el_gyro"):
        np.testing.assert_array_equal(res[out], ref[out])


def test_every_port_is_in_the_model_description(step):
    fmu, _ = step
    variables = read_model_description(str(fmu)).modelVariables
    names = [v.name for v in variables if v.causality != "independent"]  # FMI 3's time
    assert names[: len(PORTS)] == [p.name for p in PORTS]


def test_another_plant_structure_rate_and_mismatch_are_exported_as_hil_sim_runs_them(tmp):
    """The paper's plant (ideal joint-torque elevation: no linkage) with azimuth backlash
    on (the motor-side state rows), at 500 Hz, with a mismatch: the FMU is still the run."""
    text = (ROOT / "configs" / "presets" / "paper-literal.yaml").read_text(encoding="utf-8")
    text = text.replace("preset: paper-literal", "preset: backlash-test").replace(
        "plant: {}", "plant: {actuator: {az: {gear_ratio: 100.0, rotor_inertia_kg_m2: 0.02, "
                     "backlash: {enabled: true, half_gap_rad: 5.0e-4, "
                     "stiffness_nm_rad: 2.0e+6, damping_nm_s_rad: 2.0e+4}}}}")
    assert "backlash" in text
    preset = tmp / "backlash-test.yaml"
    preset.write_text(text, encoding="utf-8")
    args = ("--preset", str(preset), "--rate-hz", "500", "--mismatch",
            "inertia=1.3,friction=2,lag=1.5")
    fmu = export(tmp, "backlash.fmu", *args)
    sig = record(tmp, "backlash", *args, "--duration-s", str(STEP_S),
                 "--controller", "smc_rbf_paper")
    md = read_model_description(str(fmu))
    assert float(md.defaultExperiment.stepSize) == 0.002
    by = {v.name: v.start for v in md.modelVariables}
    paper = load_preset(str(preset)).plant.body
    assert by["mismatch.inertia"] == "1.3" and by["plant.actuator.az.backlash.enabled"] == "true"
    assert float(by["plant.body.m1_kg"]) == paper.m1_kg * 1.3  # the values after the mismatch
    res = run(fmu, sig)
    for col, out in SAME.items():
        assert np.all(np.isfinite(sig[col])), col
        np.testing.assert_allclose(res[out], sig[col], rtol=0, atol=1e-12, err_msg=out)
    assert np.ptp(sig["tau_applied_az_nm"]) > 0.0


def test_past_the_end_of_its_table_the_hull_holds_as_plant_plant_does(road):
    fmu, sig = road
    preset = load_preset("bench")
    spec = ScenarioSpec(name="road", road_class="E", speed_kmh=30.0, seed=7, duration_s=ROAD_S)
    hull = build(spec, preset.dt_s).excitation
    plant = Plant(preset.plant, preset.dt_s, hull)
    ticks = int(round((ROAD_S + 0.3) / preset.dt_s))
    assert ticks * preset.dt_s > hull.t_s[-1] + 0.25
    theta = []
    for _ in range(ticks + 1):
        t = plant.truth()
        theta.append((t.theta_el_rad, t.hull_pitch_rad))
        plant.step(0.0, 500.0)
    u = np.zeros(2, dtype=[("time", float), ("tau_az_cmd", float), ("tau_el_cmd", float)])
    u["time"] = (0.0, ticks * preset.dt_s)
    u["tau_el_cmd"] = 500.0
    res = simulate_fmu(str(fmu), input=u, stop_time=ticks * preset.dt_s,
                       output_interval=preset.dt_s)
    want = np.array(theta)
    np.testing.assert_array_equal(res["theta_el"], want[:, 0])
    np.testing.assert_array_equal(res["hull_pitch"], want[:, 1])
    assert np.all(res["hull_pitch"][-100:] == res["hull_pitch"][-1])  # held
