"""stabilizer-dsp's own flags (issue 26, item 5): a bad value is refused in one line on
stderr with exit 2 before any bus is opened, as hil's flags are; a good one is taken."""

from __future__ import annotations

import subprocess

import pytest

from hil.dspkit import build


def _dsp(built: build.Built, *argv: str) -> subprocess.CompletedProcess:
    # no such interface: a run that got past the flags ends at the bus (exit 3), not here
    return subprocess.run([str(built.exe), "--interface", "no-such-can9", *argv],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("argv, words", [
    (["--dt-s", "-1"], ["--dt-s", "> 0", "'-1'"]),
    (["--dt-s", "abc"], ["--dt-s", "'abc'"]),
    (["--dt-s", "0.001x"], ["--dt-s", "'0.001x'"]),
    (["--dt-s", "0"], ["--dt-s"]),
    (["--dt-s", "nan"], ["--dt-s"]),
    (["--dt-s", "1e999"], ["--dt-s"]),
    (["--idle-timeout-s", "-2"], ["--idle-timeout-s"]),
    (["--kill-at-tick", "-1"], ["--kill-at-tick", "'-1'"]),
    (["--status-every", "0"], ["--status-every"]),
    (["--no-such-flag"], ["--no-such-flag"]),
    (["stray"], ["'stray'"]),
])
def test_a_bad_flag_is_one_line_exit_2(built: build.Built, argv, words) -> None:
    p = _dsp(built, *argv)
    lines = p.stderr.splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and lines[0].startswith("stabilizer-dsp: error: "), p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_a_good_dt_s_gets_past_the_flags(built: build.Built) -> None:
    p = _dsp(built, "--dt-s", "0.001", "--idle-timeout-s", "0.5")
    assert p.returncode == 3, p.stderr  # the bus, not the flags
    assert "--dt-s" not in p.stderr
