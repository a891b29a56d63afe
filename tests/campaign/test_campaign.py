"""A whole campaign: rows on disk as chunks return, resume, and the same files either way.

The interrupted campaign is a real ``hil sweep`` process sent SIGINT or SIGTERM after its
first chunk is on disk; resumed, it must write the very bytes of results.csv and
results.parquet that an uninterrupted run writes. Every subprocess is bounded by a timeout.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.campaign.sweep import results
from hil.campaign.sweep.campaign import plan_chunks, run_sweep
from hil.campaign.sweep.progress import Progress, format_duration
from hil.campaign.sweep.spec import load_spec
from hil.engine.executors import LocalExecutor, make_executor
from hil.errors import ConfigError

SPEC = """\
sweep: tiny
chunk_size: {chunk}
fixed: {{scenario: road, road_class: E, speed_kmh: 30, duration_s: {duration}}}
grid:
  controller: [pid, smc_rbf]
  seed: {{range: [0, {seeds}]}}
sample:
  n: 2
  seed: 3
  factors:
    mismatch.friction: {{loguniform: [0.5, 2.0]}}
"""


def spec_file(tmp_path: Path, chunk: int = 3, duration: float = 0.3, seeds: int = 4) -> Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(SPEC.format(chunk=chunk, duration=duration, seeds=seeds), encoding="utf-8")
    return p


def quiet() -> Progress:
    import io

    return Progress(1, stream=io.StringIO(), tty=False)


def test_chunks_keep_a_group_together_and_are_nearly_equal(tmp_path):
    cases = load_spec(spec_file(tmp_path, chunk=5, seeds=6)).cases()  # 2 x 12 cases
    chunks = plan_chunks(cases, 5)
    assert [len(c) for c in chunks] == [4, 4, 4, 4, 4, 4]
    assert all(len({x.controller for x in c}) == 1 for c in chunks)
    assert sorted(x.index for c in chunks for x in c) == list(range(24))


def test_a_campaign_writes_rows_summary_and_figures(tmp_path):
    spec = load_spec(spec_file(tmp_path))
    out = tmp_path / "out"
    seen = []
    with LocalExecutor(1) as ex:
        res = run_sweep(spec, out, ex, progress=quiet(),
                        on_chunk=lambda i, r: seen.append(len(list(results.iter_rows(
                            out / "journal.csv")))))
    assert res.cases == res.ran == 16 and res.chunks == 6
    assert seen == [3, 6, 8, 11, 14, 16]  # each chunk on disk before the next one runs
    rows = list(results.iter_rows(out / "results.csv"))
    assert [r["index"] for r in rows] == list(range(16))
    assert all(r["ended"] == "completed" and r["az.mean_abs_error_rad"] > 0 for r in rows)
    summary = (out / "summary.md").read_text()
    assert "## SMC-RBF (smc_rbf): 8 cases" in summary and "worst case" in summary
    assert (out / "figures" / "worst_cases.png").stat().st_size > 1000
    if results.have_pyarrow():
        import pyarrow.parquet as pq

        table = pq.read_table(out / "results.parquet")
        assert table.column_names == list(results.COLUMNS)
        assert table.to_pylist() == rows  # the same values, bit for bit
    # a second start in the same directory is refused; --resume has nothing left to do
    with pytest.raises(ConfigError, match="holds a campaign already"):
        run_sweep(spec, out, LocalExecutor(1), progress=quiet())
    again = run_sweep(spec, out, LocalExecutor(1), resume=True, progress=quiet(),
                      figures=False)
    assert again.ran == 0 and again.skipped == 16


def test_resume_skips_the_journal_and_ignores_a_cut_line(tmp_path):
    spec = load_spec(spec_file(tmp_path))
    full, part = tmp_path / "full", tmp_path / "part"
    run_sweep(spec, full, LocalExecutor(1), progress=quiet(), figures=False)

    class Stop(Exception):
        pass

    def stop_after_two(i, _r):
        if i == 1:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(spec, part, LocalExecutor(1), progress=quiet(), on_chunk=stop_after_two)
    journal = part / "journal.csv"
    with open(journal, "a") as fh:  # a write cut short by a crash
        fh.write("17,abc,pid,bench,road,E,30.0,1")
    assert len(results.Journal(part).done()) == 6
    res = run_sweep(spec, part, LocalExecutor(1), resume=True, progress=quiet(),
                    figures=False)
    assert res.skipped == 6 and res.ran == 10
    assert (part / "results.csv").read_bytes() == (full / "results.csv").read_bytes()


def test_progress_line_counts_rate_and_time_left():
    import io

    now = [0.0]
    buf = io.StringIO()
    p = Progress(100, 20, stream=buf, tty=True, clock=lambda: now[0])
    now[0] = 10.0
    p.update(30)
    line = buf.getvalue().split("\r")[-1]
    assert "50/100 cases" in line and "3 cases/s" in line and "17 s left" in line
    assert format_duration(3725) == "1:02:05" and format_duration(65) == "1:05"


def test_unknown_executor_and_stray_scheduler_are_config_errors():
    with pytest.raises(ConfigError, match="--executor must be one of local, dask"):
        make_executor("ray")
    with pytest.raises(ConfigError, match="--scheduler needs --executor dask"):
        make_executor("local", scheduler="tcp://127.0.0.1:1")


def test_the_local_pool_maps_in_order():
    with LocalExecutor(2) as ex:
        assert ex.map(abs, [-3, 1, -2, 5]) == [3, 1, 2, 5]
        assert sorted(ex.as_completed(abs, [-1, -2])) == [(0, 1), (1, 2)]


def hil_sweep(*args: str) -> list[str]:
    return [sys.executable, "-m", "hil", "sweep", *args]


def _as_a_background_job() -> None:
    """A shell's background job (or nohup) starts with SIGINT ignored; hil sweep must stop
    on it all the same (it did not: it ran to the end)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize(("workers", "signame"), [("1", "SIGINT"), ("2", "SIGTERM")])
def test_sigint_then_resume_writes_the_uninterrupted_files(tmp_path, workers, signame):
    spec = spec_file(tmp_path, chunk=2, duration=1.0, seeds=5)  # 20 cases, 10 chunks
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    subprocess.run(hil_sweep(str(spec), "--out", str(whole), "--workers", "2",
                             "--no-figures"), check=True, timeout=300, env=env,
                   capture_output=True)
    proc = subprocess.Popen(hil_sweep(str(spec), "--out", str(cut), "--workers", workers,
                                      "--no-figures"), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=_as_a_background_job)
    try:
        deadline = time.monotonic() + 240
        journal = cut / "journal.csv"
        while time.monotonic() < deadline:
            if journal.is_file() and len(journal.read_text().splitlines()) >= 3:
                break
            if proc.poll() is not None:
                pytest.fail(f"finished before the interrupt: {proc.communicate()}")
            time.sleep(0.05)
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert f"hil sweep --resume {cut} continues" in err and "Traceback" not in err
    done = len(results.Journal(cut).done())
    assert 2 <= done < 20 and not (cut / "results.csv").exists()
    r = subprocess.run(hil_sweep("--resume", str(cut), "--workers", "2", "--no-figures"),
                       timeout=300, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"{done} already done" in r.stdout
    for name in ("results.csv", "results.parquet"):
        if name.endswith("parquet") and not results.have_pyarrow():
            continue
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name


def test_without_pyarrow_the_csv_is_written_with_a_note(tmp_path, monkeypatch):
    monkeypatch.setattr(results, "have_pyarrow", lambda: False)
    spec = load_spec(spec_file(tmp_path, seeds=1))
    res = run_sweep(spec, tmp_path / "o", LocalExecutor(1), progress=quiet(), figures=False)
    assert res.note and "pyarrow is not installed" in res.note
    assert (tmp_path / "o" / "results.csv").is_file()
    assert not (tmp_path / "o" / "results.parquet").exists()


def test_the_kernel_choice_reaches_every_chunk_and_the_record(tmp_path, monkeypatch):
    """kernel="numpy" and kernel="c" reach every batch of the campaign, run the same cases
    to within 1e-9 (the builds differ only in rounding), and campaign.json says which."""
    import json
    import math

    from hil.engine import runner as engine
    from plant.batch import native

    if not native.native_available():
        pytest.skip(f"no C kernel here: {native.unavailable_reason()}")
    seen: list[str] = []
    real = engine.run_group

    def spy(cases, timings=None, kernel="auto"):
        seen.append(kernel)
        return real(cases, timings, kernel)

    monkeypatch.setattr(engine, "run_group", spy)  # one worker: the chunks run in-process
    spec = load_spec(spec_file(tmp_path, duration=0.2, seeds=2))
    rows = {}
    for kernel in ("numpy", "c"):
        seen.clear()
        out = tmp_path / kernel
        with LocalExecutor(1) as ex:
            res = run_sweep(spec, out, ex, progress=quiet(), figures=False, kernel=kernel)
        assert seen and set(seen) == {kernel} and len(seen) == res.chunks
        assert json.loads((out / "campaign.json").read_text())["kernel"] == kernel
        rows[kernel] = list(results.iter_rows(out / "results.csv"))
    metrics = [k for k, v in rows["c"][0].items() if k.endswith("_rad") and
               isinstance(v, float)]
    assert metrics
    for a, b in zip(rows["numpy"], rows["c"], strict=True):
        for k in metrics:
            assert math.isclose(a[k], b[k], rel_tol=1e-9, abs_tol=1e-15), (k, a[k], b[k])


def test_a_kernel_that_cannot_run_is_one_line_before_anything_starts(tmp_path, capsys,
                                                                      monkeypatch):
    from hil.campaign.sweep.campaign import check_kernel
    from hil.cli.main import main
    from plant.batch import native

    with pytest.raises(ConfigError, match="kernel must be one of auto, c, numpy"):
        check_kernel("fortran")
    monkeypatch.setattr(native, "unavailable_reason",
                        lambda: "no C compiler (gcc or cc, or set CC) for the C batch kernel")
    out = tmp_path / "never"
    assert main(["sweep", str(spec_file(tmp_path)), "--kernel", "c", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "kernel c: no C compiler" in err and "auto or numpy" in err, err
    assert not out.exists()  # refused before the directory or a worker
