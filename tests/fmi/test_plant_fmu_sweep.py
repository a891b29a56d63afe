"""A sweep with an FMU as the plant (``plant_fmu`` in the spec): its cases run on the scalar
loop one by one, said once, and score as the built-in plant's cases do (our FMU imported
back, on the noise-free paper-literal preset)."""

from __future__ import annotations

import io
import shutil

import pytest

from hil.campaign.sweep import results
from hil.campaign.sweep.campaign import run_sweep
from hil.campaign.sweep.progress import Progress
from hil.campaign.sweep.spec import load_spec
from hil.cli.main import main as hil
from hil.engine.executors import LocalExecutor
from hil.errors import ConfigError

pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
if shutil.which("gcc") is None and shutil.which("cc") is None:  # pragma: no cover
    pytest.skip("no C compiler for the FMU's binary", allow_module_level=True)

SPEC = """\
sweep: fmu
fixed: {{preset: paper-literal, duration_s: 1.0{extra}}}
grid:
  controller: [pid, smc_rbf_paper]
"""


def quiet() -> Progress:
    return Progress(1, stream=io.StringIO(), tty=False)


def sweep(tmp_path, name: str, extra: str, engine: str = "batched") -> tuple[list, list]:
    spec_path = tmp_path / f"{name}.yaml"
    spec_path.write_text(SPEC.format(extra=extra))
    with LocalExecutor(1) as ex:
        res = run_sweep(load_spec(spec_path), tmp_path / name, ex, progress=quiet(),
                        figures=False, engine=engine)
    return list(results.iter_rows(tmp_path / name / "results.csv")), res.notes


def test_fmu_cases_run_one_by_one_said_once_and_score_as_the_builtin(tmp_path):
    fmu = tmp_path / "paper.fmu"
    assert hil(["fmu-export", str(fmu), "--preset", "paper-literal"]) == 0
    rows, notes = sweep(tmp_path, "fmu", f", plant_fmu: {fmu}")
    assert notes == [f"plant FMU {fmu}: no batched FMU plant, 2 cases run one by one on the "
                     "scalar loop"]
    ref, ref_notes = sweep(tmp_path, "builtin", "", engine="scalar")
    assert ref_notes == []
    assert [r["controller"] for r in rows] == ["pid", "smc_rbf_paper"]
    for a, b in zip(rows, ref, strict=True):
        assert a["plant_fmu"] == str(fmu) and b["plant_fmu"] in (None, "")
        assert a["ended"] == b["ended"]
        for m in ("az.mean_abs_error_rad", "el.mean_abs_error_rad", "el.peak_torque_nm"):
            assert a[m] == pytest.approx(b[m], rel=0, abs=1e-9), m
        assert a["case"] != b["case"]  # the FMU is part of the key
    assert rows[0]["el.mean_abs_error_rad"] > 0


def test_a_sweep_refuses_an_fmu_with_a_factor_it_would_ignore(tmp_path):
    fmu = tmp_path / "paper.fmu"
    assert hil(["fmu-export", str(fmu), "--preset", "paper-literal"]) == 0
    p = tmp_path / "bad.yaml"
    p.write_text(SPEC.format(extra=f", plant_fmu: {fmu}, mismatch.friction: 2.0"))
    with pytest.raises(ConfigError, match="mismatch.friction scales the built-in plant"):
        load_spec(p).cases()
    p.write_text(SPEC.format(extra=f", plant_fmu: {tmp_path / 'none.fmu'}"))
    with pytest.raises(ConfigError, match="none.fmu: no such file"):
        load_spec(p).cases()
