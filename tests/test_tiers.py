"""The test tiers (tests/conftest.py): what plain ``pytest`` runs, what a path, ``-m`` or
``--all-tiers`` adds, and that every row of the tables names a test that exists."""

from __future__ import annotations

import ast
import re
import shutil
from pathlib import Path

import pytest

from tests import conftest

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parent.parent


def test_the_longest_pattern_wins_and_fast_takes_a_test_out():
    table = {"t/vm/": "vm", "t/b.py": "bench", "t/b.py::test_x": "fast",
             "t/c.py::test_m[step-* bench-*]": "fast", "t/c.py::test_m": "slow"}
    assert conftest.longest_match("t/vm/test_a.py::test_q", table) == ("t/vm/", "vm")
    assert conftest.longest_match("t/b.py::test_y", table)[1] == "bench"
    assert conftest.longest_match("t/b.py::test_x", table)[1] == "fast"
    assert conftest.longest_match("t/b.py::test_xy", table)[1] == "bench"  # not a prefix
    assert conftest.longest_match("t/c.py::test_m[step-pid bench-c]", table)[1] == "fast"
    assert conftest.longest_match("t/c.py::test_m[road-pid bench-c]", table)[1] == "slow"
    assert conftest.longest_match("t/d.py::test_m", table) is None
    assert conftest.longest_match("t/vmx/test_a.py::t", table) is None


def _defined(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.ClassDef)}


@pytest.mark.parametrize("table", ["TIERS", "XDIST_GROUPS"])
def test_every_row_names_a_folder_file_or_test_that_exists(table):
    """A renamed test would otherwise leave its row behind and change tier unseen."""
    for pattern in getattr(conftest, table):
        path, _, rest = pattern.partition("::")
        assert "*" not in path, pattern
        assert (ROOT / path).exists(), f"{table}: {pattern}: no {path}"
        if rest:
            name = re.split(r"[\[:]", rest)[0]
            assert name in _defined(ROOT / path), f"{table}: {pattern}: no {name} in {path}"


#: in the small project's tests: under pytest-xdist each has its row's xdist group
GROUP_CHECK = """
def check(request, group):
    mark = request.node.get_closest_marker("xdist_group")
    if request.config.pluginmanager.hasplugin("xdist"):
        assert mark is not None and mark.args == (group,), mark
    else:
        assert mark is None
"""


@pytest.fixture
def tree(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> pytest.Pytester:
    """A small project with this conftest, the markers and one test per tier (run in this
    process without the installed plugins, which each inner run would import anew)."""
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")
    (pytester.path / "tests").mkdir()
    shutil.copy(Path(conftest.__file__), pytester.path / "tests" / "conftest.py")
    markers = "\n".join(f"    {m}: tier" for m in conftest.TIER_MARKERS)
    pytester.makeini(f"[pytest]\ntestpaths = tests\nmarkers =\n{markers}\n")
    files = {
        "tests/vm/test_guest.py": GROUP_CHECK + "def test_boot(request):\n"
                                  "    check(request, 'vm')\n",
        "tests/hil/test_bench.py": GROUP_CHECK
        + "def test_bench_json_has_every_section_and_no_errors(request):\n"
          "    check(request, 'udp-multicast')\n"
          "def test_frame_bits_by_hand(request):\n"
          "    check(request, 'udp-multicast')\n",
        "tests/hil/test_marked.py": "import pytest\n@pytest.mark.slow\ndef test_long(): pass\n"
                                    "def test_short(): pass\n",
        "tests/new/test_brand_new.py": "def test_new(): pass\n",
    }
    for rel, text in files.items():
        p = pytester.path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    return pytester


def _ran(result: pytest.RunResult) -> set[str]:
    return {m.group(1).rsplit("::", 1)[-1] for m in
            re.finditer(r"^(\S+::\S+) PASSED", result.stdout.str(), re.M)}


FAST = {"test_frame_bits_by_hand", "test_short", "test_new"}


def test_plain_pytest_runs_the_fast_tier_and_a_new_file_lands_there(tree):
    result = tree.runpytest("-v")
    assert _ran(result) == FAST
    result.assert_outcomes(passed=3, deselected=3)
    assert "tiers: fast" in result.stdout.str()


def test_a_path_runs_the_tiers_it_names_and_only_there(tree):
    assert _ran(tree.runpytest("-v", "tests/vm")) == {"test_boot"}
    assert _ran(tree.runpytest("-v", "tests/hil/test_bench.py")) == {
        "test_bench_json_has_every_section_and_no_errors", "test_frame_bits_by_hand"}
    assert _ran(tree.runpytest("-v", "tests/hil/test_marked.py::test_long")) == {"test_long"}
    assert _ran(tree.runpytest("-v", "tests/hil")) == {"test_frame_bits_by_hand",
                                                       "test_short"}


def test_m_and_all_tiers_choose_alone(tree):
    assert _ran(tree.runpytest("-v", "-m", "vm")) == {"test_boot"}
    assert _ran(tree.runpytest("-v", "-m", "slow or bench")) == {
        "test_long", "test_bench_json_has_every_section_and_no_errors"}
    assert _ran(tree.runpytest("-v", "--all-tiers")) == FAST | {
        "test_boot", "test_long", "test_bench_json_has_every_section_and_no_errors"}


def test_under_xdist_the_tests_that_must_not_run_at_once_share_a_group(tree):
    result = tree.runpytest("-p", "xdist", "-v", "--all-tiers")
    result.assert_outcomes(passed=6)
    assert {"test_boot", "test_frame_bits_by_hand"} <= _ran(result)
