"""hil fmu-export refuses in one line (exit 2, no traceback); the FMU refuses, with
fmi2Error and its log message, what it cannot do (a step that is no whole number of ticks,
a non-finite torque, setting a value fixed at export)."""

from __future__ import annotations

import importlib.util
import shutil

import numpy as np
import pytest

from hil.cli.main import main as hil


def refused(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert hil(["fmu-export", *args]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hil: error: "), err
    return lines[0]


def test_without_fmpy_the_export_names_the_extra(capsys, monkeypatch, tmp_path):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "fmpy" else real(name, *a))
    line = refused(capsys, str(tmp_path / "p.fmu"))
    assert "FMPy" in line and ".[fmi]" in line
    assert not (tmp_path / "p.fmu").exists()


def test_a_bad_preset_is_one_line(capsys, tmp_path):
    line = refused(capsys, str(tmp_path / "p.fmu"), "--preset", "no-such-preset")
    assert "no-such-preset" in line


@pytest.mark.parametrize("where", ["missing-dir", "under-a-file", "a-directory", "no-suffix"])
def test_an_out_that_cannot_be_written_is_one_line(capsys, tmp_path, where):
    (tmp_path / "file").write_text("x")
    (tmp_path / "d.fmu").mkdir()
    out = {"missing-dir": tmp_path / "nope" / "p.fmu",
           "under-a-file": tmp_path / "file" / "p.fmu",
           "a-directory": tmp_path / "d.fmu",
           "no-suffix": tmp_path / "p.zip"}[where]
    line = refused(capsys, str(out))
    assert str(out) in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.fmu", "file"]


def test_a_road_longer_than_the_fmu_carries_is_refused_before_it_is_synthesised(capsys,
                                                                                 tmp_path):
    line = refused(capsys, str(tmp_path / "p.fmu"), "--scenario", "road", "--duration-s",
                   "86400")
    assert "hull table" in line and "--duration-s" in line


def test_a_flag_the_scenario_ignores_is_refused(capsys, tmp_path):
    line = refused(capsys, str(tmp_path / "p.fmu"), "--road-class", "E")
    assert "--scenario road" in line


# ---- the FMU's own refusals, through FMPy's low-level API ---------------------------------
@pytest.fixture(scope="module")
def slave(tmp_path_factory: pytest.TempPathFactory):
    pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
    if shutil.which("gcc") is None and shutil.which("cc") is None:  # pragma: no cover
        pytest.skip("no C compiler for the FMU's binary")
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    d = tmp_path_factory.mktemp("fmu")
    fmu = d / "p.fmu"
    assert hil(["fmu-export", str(fmu)]) == 0
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu), str(d / "x"))
    from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    logged: list[str] = []

    def logger(env, name, status, category, message):  # the FMU's text is the format
        logged.append(message.decode())

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
    s.instantiate(callbacks=callbacks, loggingOn=False)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    yield s, vr, logged, md
    s.terminate()
    s.freeInstance()


def test_a_step_of_no_whole_number_of_ticks_is_refused(slave):
    from fmpy.fmi1 import FMICallException

    s, vr, logged, md = slave
    dt = float(md.defaultExperiment.stepSize)
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.5 * dt)
    assert "whole number of the plant's ticks" in logged[-1]
    assert s.getReal([vr["theta_az"]]) == [0.0]  # nothing stepped


def test_a_non_finite_torque_is_refused_and_not_taken(slave):
    from fmpy.fmi1 import FMICallException

    s, vr, logged, _ = slave
    s.setReal([vr["tau_az_cmd"]], [100.0])
    with pytest.raises(FMICallException):
        s.setReal([vr["tau_az_cmd"], vr["tau_el_cmd"]], [1.0, float("nan")])
    assert "tau_el_cmd = nan refused" in logged[-1]
    assert s.getReal([vr["tau_az_cmd"], vr["tau_el_cmd"]]) == [100.0, 0.0]
    assert not np.isnan(s.getReal([vr["tau_el_cmd"]])[0])


def test_a_value_fixed_at_export_cannot_be_set_but_is_read(slave):
    from fmpy.fmi1 import FMICallException

    s, vr, logged, _ = slave
    with pytest.raises(FMICallException):
        s.setReal([vr["plant.body.m2_kg"]], [1.0])
    assert "fixed at export" in logged[-1]
    from hil.config.preset import load_preset

    assert s.getReal([vr["plant.body.m2_kg"]]) == [load_preset("bench").plant.body.m2_kg]
    assert s.getString([vr["scenario"]]) == [b"step"]



def test_the_fmi3_fmu_refuses_the_same(tmp_path):
    """FMI 3's wrapper: the same refusals, with its log callback's message."""
    pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
    if shutil.which("gcc") is None and shutil.which("cc") is None:  # pragma: no cover
        pytest.skip("no C compiler for the FMU's binary")
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

    fmu = tmp_path / "p3.fmu"
    assert hil(["fmu-export", str(fmu), "--fmi-version", "3"]) == 0
    md = read_model_description(str(fmu))
    logged: list[str] = []
    callback = fmi3LogMessageCallback(lambda env, status, cat, msg: logged.append(msg.decode()))
    s = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "x")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p3")
    s.instantiate(logMessage=callback)
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    dt = float(md.defaultExperiment.stepSize)
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.5 * dt)
    assert "whole number of the plant's ticks" in logged[-1]
    with pytest.raises(FMICallException):
        s.setFloat64([vr["tau_el_cmd"]], [float("inf")])
    assert "tau_el_cmd = inf refused" in logged[-1]
    with pytest.raises(FMICallException):
        s.setFloat64([vr["dt_s"]], [1.0])
    assert "fixed at export" in logged[-1]
    assert s.getFloat64([vr["dt_s"]]) == [dt]
    s.setFloat64([vr["tau_el_cmd"]], [1000.0])
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=2 * dt)
    assert s.getFloat64([vr["time"]]) == [2 * dt]
    assert s.getFloat64([vr["tau_el_applied"]])[0] > 0.0
    s.terminate()
    s.freeInstance()
