"""``--executor dask`` on a LocalCluster (loopback): a killed worker loses no finished case.

Each test runs its cluster in a child process bounded by a timeout (the cluster's
processes go with it). They skip, with the reason, where dask[distributed] is not
installed; CI installs it (.ci/run: the ``cluster`` extra).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="dask[distributed] is not installed "
                    "(pip install -e '.[cluster]')")

REPO = Path(__file__).resolve().parents[2]
SPEC = """\
sweep: dask
chunk_size: 2
fixed: {scenario: road, road_class: D, speed_kmh: 20, duration_s: 1.5}
grid:
  controller: [smc, smc_rbf]
  seed: {range: [0, 6]}
"""

KILL_ONE_WORKER = textwrap.dedent("""
    import os, signal, sys, time
    from pathlib import Path
    from hil.campaign.sweep.campaign import run_sweep
    from hil.engine.executors import DaskExecutor
    from hil.campaign.sweep.spec import load_spec

    spec, out = load_spec(sys.argv[1]), Path(sys.argv[2])
    killed = []

    def kill_a_busy_worker(i, result):
        if killed:
            return
        pids = ex.worker_pids()
        for _ in range(200):  # the worker that holds a chunk right now
            busy = [w for w, tasks in ex.client.processing().items() if tasks]
            if busy:
                break
            time.sleep(0.01)
        victim = (busy or sorted(pids))[0]
        os.kill(pids[victim], signal.SIGKILL)
        killed.append("busy" if busy else "idle")

    with DaskExecutor(workers=2) as ex:
        res = run_sweep(spec, out, ex, figures=False, on_chunk=kill_a_busy_worker)
    print("killed", *killed, "ran", res.ran, "chunks", res.chunks)
""")


def run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run(args, cwd=REPO, env=env, timeout=timeout, capture_output=True,
                          text=True)


def test_a_killed_worker_loses_nothing_and_the_results_are_the_local_ones(tmp_path):
    spec = tmp_path / "dask.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    local = run([sys.executable, "-m", "hil", "sweep", str(spec), "--out",
                 str(tmp_path / "local"), "--no-figures", "--workers", "2"], timeout=300)
    assert local.returncode == 0, local.stderr
    dask = run([sys.executable, "-c", KILL_ONE_WORKER, str(spec), str(tmp_path / "dask")],
               timeout=300)
    assert dask.returncode == 0, dask.stderr[-3000:]
    # a worker died holding a chunk: the scheduler ran that chunk again elsewhere
    assert "killed busy ran 12 chunks 6" in dask.stdout, dask.stdout
    # every case once, bit for bit what the local pool computed
    for name in ("results.csv", "results.parquet"):
        a, b = tmp_path / "local" / name, tmp_path / "dask" / name
        if a.exists():
            assert b.read_bytes() == a.read_bytes(), name


def test_hil_sweep_executor_dask_on_one_worker(tmp_path):
    spec = tmp_path / "one.yaml"
    spec.write_text(SPEC.replace("range: [0, 6]", "range: [0, 2]"), encoding="utf-8")
    r = run([sys.executable, "-m", "hil", "sweep", str(spec), "--out", str(tmp_path / "o"),
             "--executor", "dask", "--workers", "1", "--no-figures"], timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "dask (LocalCluster on 127.0.0.1), 1 worker" in r.stderr
    assert "4 cases (0 already done, 4 run in 2 chunks)" in r.stdout


def test_a_bad_scheduler_address_is_one_line():
    r = run([sys.executable, "-m", "hil", "sweep", "configs/sweeps/smoke.yaml",
             "--executor", "dask", "--scheduler", "localhost:1"], timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "hil: error: --scheduler must be an address like tcp://HOST:PORT, got 'localhost:1'"]


TUNE_BOTH_WAYS = textwrap.dedent("""
    import importlib.util, sys
    from pathlib import Path
    from hil.engine.executors import DaskExecutor, LocalExecutor

    spec = importlib.util.spec_from_file_location("tune", Path("tools/tune.py"))
    tune = importlib.util.module_from_spec(spec)
    sys.modules["tune"] = tune  # a module the workers cannot import: sent by value
    spec.loader.exec_module(tune)
    cs = tune.CostSettings(step_duration_s=2.2, road_duration_s=0.2, road_window_s=(0.0, 0.2))
    with LocalExecutor(1) as ex:
        a = tune.tune("pid", maxiter=1, pop_per_dim=1, seed=5, cs=cs, executor=ex)
    with DaskExecutor(workers=2) as ex:
        b = tune.tune("pid", maxiter=1, pop_per_dim=1, seed=5, cs=cs, executor=ex)
    print("same" if (a["x_log10"], a["cost"]) == (b["x_log10"], b["cost"]) else "differ",
          a["nfev"], b["nfev"], 2 * len(tune.SPACES["pid"]))
""")


def test_tuning_on_dask_gives_the_local_result():
    r = run([sys.executable, "-c", TUNE_BOTH_WAYS], timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    same, na, nb, want = r.stdout.split()
    assert same == "same" and na == nb == want, r.stdout  # a first population and one more
