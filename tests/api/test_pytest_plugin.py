"""The pytest plugin, through pytest's own pytester: a suite in a temporary directory that
passes, one that fails with the figure in its message, a marker that skips with its reason,
and the JUnit XML naming each test's run directories."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

pytest_plugins = ["pytester"]
pytestmark = pytest.mark.slow  # five pytest subprocesses: ~100 s on the loaded 2-core VM

PASSING = """
from hil.api.asserts import assert_commands_on_time, assert_no_safe_state

def test_a_short_step(hil_bench):
    run = hil_bench.run(duration_s=0.3, mode="lockstep")
    assert run.ended == "completed"
    assert_no_safe_state(run)
    assert_commands_on_time(run)
    assert len(run.signals) == 300
"""

FAILING = """
from hil.api.asserts import assert_mu_theta_below

def test_an_impossible_bound(hil_bench):
    run = hil_bench.run(duration_s=0.3, mode="lockstep", scenario="road")
    assert_mu_theta_below(run, 1e-12, axes=("el",))
"""

MARKED = """
import pytest

@pytest.mark.hil_needs(bus="can0", dsp="external")
def test_on_the_bench_only(hil_bench):
    raise AssertionError("must not run on the virtual bus")

@pytest.mark.hil_needs(dsp=("python", "c"))
def test_on_a_software_dsp(hil_bench):
    assert hil_bench.dsp in ("python", "c")
"""


def test_a_passing_suite_passes(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_passing=PASSING)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)


def test_a_failing_suite_names_the_figure_the_bound_and_the_run(
        pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_failing=FAILING)
    out = pytester.path / "runs"
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--hil-out", str(out))
    result.assert_outcomes(failed=1)
    text = result.stdout.str()
    assert "el mu_theta" in text and "mrad >= bound 1e-09 mrad" in text
    run_dir = out / "test_an_impossible_bound" / "01-road"
    assert f"run {run_dir.resolve()}" in text.replace("\n", "")
    assert (run_dir / "summary.json").is_file()
    assert "hil runs" in text  # the report's section naming the run directories


def test_the_marker_skips_with_its_reason(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_marked=MARKED)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-rs")
    result.assert_outcomes(passed=1, skipped=1)
    result.stdout.fnmatch_lines(["*needs --hil-bus can0 (this session: --hil-bus virtual)*"])


def test_the_junit_xml_names_the_run_directory(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_passing=PASSING)
    xml = pytester.path / "junit.xml"
    out = pytester.path / "runs"
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", f"--junitxml={xml}",
                                           "--hil-out", str(out))
    result.assert_outcomes(passed=1)
    props = [p.attrib for p in ET.parse(xml).iter("property")]
    dirs = [p["value"] for p in props if p["name"] == "hil_run_dir"]
    assert dirs == [str((out / "test_a_short_step" / "01-step").resolve())]
    assert (out / "test_a_short_step" / "01-step" / "traffic.log").is_file()


def test_a_bad_option_is_a_usage_error(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_passing=PASSING)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--hil-bus", "nosuchbus")
    assert result.ret != 0
    assert "Traceback" not in result.stdout.str() + result.stderr.str()
    assert "hil: " in result.stdout.str() + result.stderr.str()
