"""The benchmark's scope pair (hil.bench.scope_pair): the same run without and with the
scope attached, each way with the scope really serving its run directory, and its table.
Figures are not judged here (the benchmark's, not a test's)."""

from __future__ import annotations

import pytest

from hil.bench import scope_pair
from hil.bench.markdown import _scope_pair


@pytest.mark.slow
def test_each_way_runs_the_same_run_with_the_scope_it_names(tmp_path, monkeypatch):
    pytest.importorskip("bokeh")
    started: list[str] = []
    import hil.scope.launch as launch  # scope_pair looks start_scope up there at each call

    original = launch.start_scope

    def spy(run_dir, **kw):
        proc = original(run_dir, **kw)
        started.append(str(run_dir))
        assert scope_pair._page_open(proc.url, timeout_s=0.1) is False  # no page yet
        return proc

    monkeypatch.setattr(launch, "start_scope", spy)
    res = scope_pair.scope_pair(tmp_path, 0.5, rate_hz=100.0, ways=("none", "scope"))
    none, scope = res["runs"]
    assert none["scope"] == "none" and scope["scope"] == scope_pair.WAYS["scope"]
    assert started == [scope["run_dir"]]  # a scope on the second run's directory only
    for x in (none, scope):
        assert x["ticks"] == 50 and x["ended"] == "completed" and x["floor"]["overruns"] >= 0
    assert "scope_cpu_s" not in none and scope["scope_cpu_s"] >= 0.0  # the scope's own CPU
    table = "\n".join(_scope_pair(res))
    assert table.count("\n|") >= 3 and "hil scope attached, no page open" in table


def test_a_way_the_machine_cannot_do_is_said_not_measured():
    res = {"what": "w", "runs": [{"scope": "x", "skipped": "no chromium on PATH"}]}
    assert "not measured: no chromium on PATH" in "\n".join(_scope_pair(res))
    assert "Not measured: bokeh" in "\n".join(_scope_pair({"what": "w", "skipped": "bokeh"}))
