"""Hostile flags (issue 26, item 5): each is refused in one line on stderr, exit 2, naming
the flag, before anything runs. Through hil's own entry point (hil.cli.main.main, what the
console script calls) with argv as a shell gives it; two through the console script itself."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hil.cli.main import main

EXCITATION = "configs/excitation/road_E_30kmh.csv"


def _run(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusals (HilParser.error)
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv, words", [
    (["loop", "--reenable-after-ms", "-5"], ["--reenable-after-ms", ">= 0", "-5"]),
    (["dsp", "--reenable-after-ms", "nan"], ["--reenable-after-ms", "nan"]),
    (["dsp", "--idle-timeout-s", "-1"], ["--idle-timeout-s", "> 0"]),
    (["sim", "--duration-s", "0.0001"], ["--duration-s 0.0001", "shorter than one tick"]),
    (["loop", "--duration-s", "0.0004"], ["--duration-s 0.0004", "shorter than one tick"]),
    (["sim", "--faults", "drop=0.1"], ["hil sim: --faults is an option of hil loop, hil run"]),
    (["sim", "--bus", "udp"], ["hil sim: --bus is an option of hil loop, hil run"]),
    (["dsp", "--out", "somewhere"], ["hil dsp: --out is an option of", "hil sim", "hil loop"]),
    (["sim", "--scenario", "replay", "--excitation", EXCITATION, "--excitation-scale", "-1e6"],
     ["--excitation-scale must be > 0", "-1000000"]),
    (["sim", "--scenario", "replay", "--excitation", EXCITATION, "--excitation-scale=-1e6"],
     ["--excitation-scale must be > 0"]),
    (["loop", "--rate-hz", "-5"], ["--rate-hz", "-5"]),
    (["sim", "--duration-s", "abc"], ["--duration-s", "invalid float value: 'abc'",
                                      "hil sim --help"]),
    (["sim", "--bogus"], ["hil sim: unrecognized argument --bogus"]),
    (["sim", "stray"], ["hil sim: unexpected argument 'stray'"]),
])
def test_a_hostile_flag_is_refused_in_one_line_exit_2(capsys, argv, words):
    code, out, err = _run(capsys, argv)
    lines = err.splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("hil: error: "), err
    assert "usage:" not in err and "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert out == ""  # nothing ran, nothing was printed as if it had


def test_hil_sim_takes_quiet_as_hil_loop_does(capsys, tmp_path):
    # the same flags for all three commands that run a scenario
    code, out, err = _run(capsys, ["sim", "--quiet", "--duration-s", "0.01",
                                   "--out", str(tmp_path / "o")])
    assert code == 0, err
    assert "ended=completed (exit 0)" in out


def test_the_console_script_refuses_in_one_line(tmp_path):
    for argv in (["sim", "--faults", "drop=0.1"], ["dsp", "--out", str(tmp_path)]):
        proc = subprocess.run([sys.executable, "-m", "hil", *argv], capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
        assert proc.stderr.startswith("hil: error: "), proc.stderr
