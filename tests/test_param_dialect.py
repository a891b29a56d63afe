"""One dialect of parameter checks (issue 21 item 5): every loader refuses an unknown key
in paramspec's one form, ``<location> <dotted key> is not a known key (expected one of
...)``, and the faults' and the mismatch's values in ``<key> must be <what>, got <value>``,
from their declarations."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest

from hil.errors import ConfigError
from paramspec import Spec, SpecError, check, from_text, known_keys

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def _preset(tmp_path: Path, old: str, new: str) -> str:
    text = (ROOT / "configs" / "presets" / "bench.yaml").read_text(encoding="utf-8")
    assert old in text
    return _write(tmp_path, "p.yaml", text.replace(old, new, 1))


def _load_preset(path: str) -> None:
    from hil.config.preset import load_preset

    load_preset(path)


def _bus(path: str) -> None:
    from hil.config.bus_profile import load_bus_profile

    load_bus_profile(path)


def _sweep(path: str) -> None:
    from hil.campaign.sweep.spec import load_spec

    load_spec(Path(path))


def _faults(text: str) -> None:
    from hil.config.faults import parse_faults

    parse_faults(text)


def _mismatch(text: str) -> None:
    from hil.config.mismatch import parse_mismatch

    parse_mismatch(text)


#: case -> (what builds the input from tmp_path, the loader, the location, the dotted key)
CASES: dict[str, tuple[Callable[[Path], str], Callable[[str], None], str, str]] = {
    "preset top key": (lambda t: _preset(t, "rate_hz:", "rate_hz_x: 1\nrate_hz:"),
                       _load_preset, "p.yaml: ", "rate_hz_x"),
    "preset bridge key": (lambda t: _preset(t, "bridge:", "bridge:\n  watchdog_msec: 3"),
                          _load_preset, "p.yaml: ", "bridge.watchdog_msec"),
    "preset plant key": (lambda t: _preset(t, "plant: {}", "plant: {body: {m_kg: 3}}"),
                         _load_preset, "p.yaml: ", "plant.body.m_kg"),
    "preset gains key": (lambda t: _preset(t, "  pid:\n", "  pid:\n    Kp1: 1\n"),
                         _load_preset, "p.yaml: ", "controllers.pid.Kp1"),
    "preset mismatch key": (lambda t: _preset(t, "plant: {}", "plant: {}\nmismatch: {mass: 2}"),
                            _load_preset, "p.yaml: ", "mismatch.mass"),
    "a key that is not text": (lambda t: _preset(t, "rate_hz:", "7: 1\nrate_hz:"),
                               _load_preset, "p.yaml: ", "7"),
    "bus profile": (lambda t: _write(t, "b.yaml", "interface: virtual\nchannel: a\nbitrat: 5\n"),
                    _bus, "b.yaml: ", "bitrat"),
    "sweep top key": (lambda t: _write(t, "s.yaml", "grids: {}\n"), _sweep, "s.yaml: ", "grids"),
    "sweep factor": (lambda t: _write(t, "s.yaml", "grid: {seeds: [1]}\n"), _sweep, "s.yaml: ",
                     "grid.seeds"),
    "fault file": (lambda t: _write(t, "f.yaml", "dorp: 0.1\n"), _faults, "f.yaml: ", "dorp"),
    "fault flag": (lambda t: "drop=0.1,dorp=0.1", _faults, "--faults ", "dorp"),
    "mismatch flag": (lambda t: "inertia=1.3,drag=2", _mismatch, "--mismatch ", "drag"),
    "mismatch file": (lambda t: _write(t, "m.yaml", "inertai: 1.3\n"), _mismatch, "m.yaml: ",
                      "mismatch.inertai"),
}


@pytest.mark.parametrize("case", CASES)
def test_every_loader_refuses_an_unknown_key_in_the_one_form(tmp_path, case):
    make, load, where, key = CASES[case]
    with pytest.raises(ConfigError) as exc:
        load(make(tmp_path))
    msg = str(exc.value)
    assert "\n" not in msg
    pattern = rf"(^|/){re.escape(where)}{re.escape(key)} is not a known key \(expected one of \w"
    assert re.search(pattern, msg), msg


def test_no_second_unknown_key_form_is_left_in_the_code():
    """The old forms (``unknown key X (expected one of: ...)``, ``unknown item 'X' (known:
    ...)``, ``unknown factor X``) are gone from every package that checks parameters."""
    old = re.compile(r"unknown (key|item|factor) \{|expected one of: \{")
    found = [f"{p.relative_to(ROOT)}:{i}" for pkg in ("hil", "plant", "paramspec", "protocol")
             for p in sorted((ROOT / pkg).rglob("*.py"))
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if old.search(line)]
    assert not found, found


def test_known_keys_names_the_first_key_written_and_lists_a_set_sorted():
    with pytest.raises(SpecError) as exc:
        known_keys({"b": 1, "zz": 2, "aa": 3}, {"b", "a", "c"}, "sec")
    assert str(exc.value) == "sec.zz is not a known key (expected one of a, b, c)"
    with pytest.raises(SpecError) as exc:
        known_keys({"x": 1}, ("c", "a"))
    assert (exc.value.key, str(exc.value)) == ("x", "x is not a known key (expected one of c, a)")
    with pytest.raises(SpecError, match=r"^1 is not a known key"):
        known_keys({1: 1}, ["1"])  # YAML's 1: is an int, never the name "1"
    known_keys({"a": 1}, {"a"})  # a known key passes


@pytest.mark.parametrize("spec, text, value", [
    (Spec(), " 1.5 ", 1.5), (Spec(kind="integer"), "7", 7), (Spec(kind="flag"), "True", True),
    (Spec(kind="choice", choices=("rx", "tx")), " rx", "rx"),
])
def test_from_text_gives_the_declared_type(spec, text, value):
    got = from_text(spec, text)
    assert got == value and type(got) is type(value)
    assert check(spec, "k", got) == value


@pytest.mark.parametrize("spec, text, message", [
    (Spec(kind="integer"), "1.5", "seed must be an integer, got '1.5'"),
    (Spec(low=0.0, low_strict=True), "abc", "seed must be a number, got 'abc'"),
    (Spec(kind="flag"), "yes", "seed must be true or false, got 'yes'"),
])
def test_text_that_is_not_the_declared_type_is_refused_by_the_check(spec, text, message):
    with pytest.raises(SpecError) as exc:
        check(spec, "seed", from_text(spec, text))
    assert str(exc.value) == message


@pytest.mark.parametrize("flag, text, message", [
    ("--faults", "drop=1.5", "--faults drop must be in [0, 1] (a probability), got 1.5"),
    ("--faults", "delay=nan", "--faults delay must be finite, got nan"),
    ("--faults", "seed=x", "--faults seed must be an integer, got 'x'"),
    ("--faults", "direction=up", "--faults direction must be one of rx, tx, both, got 'up'"),
    ("--faults", "dsp_stall_for_s=0", "--faults dsp_stall_for_s must be > 0, got 0.0"),
    ("--faults", "dsp_kill_at_s=-3", "--faults dsp_kill_at_s must be >= 0, got -3.0"),
    ("--faults", "delay_ticks=5-2",
     "--faults delay_ticks must be N or N-M ticks with 1 <= N <= M, got 5-2"),
    ("--faults", "delay_ticks=0-2",
     "--faults delay_ticks[0] must be an integer >= 1 (N or N-M ticks), got 0"),
    ("--faults", "drop", "--faults drop must be given as drop=value, got 'drop'"),
    ("--faults", "=0.1", "--faults '=0.1' must be key=value, got no key"),
    ("--mismatch", "friction=0",
     "--mismatch friction must be in (0, 1e+06) (a factor on the plant), got 0.0"),
    ("--mismatch", "lag=inf", "--mismatch lag must be finite, got inf"),
])
def test_flag_values_are_checked_by_their_declarations(flag, text, message):
    with pytest.raises(ConfigError) as exc:
        (_faults if flag == "--faults" else _mismatch)(text)
    assert str(exc.value) == message


def test_a_preset_mismatch_section_names_the_dotted_key(tmp_path):
    path = _preset(tmp_path, "plant: {}", "plant: {}\nmismatch: {inertia: -1}")
    with pytest.raises(ConfigError) as exc:
        _load_preset(path)
    assert str(exc.value) == (f"{path}: mismatch.inertia must be in (0, 1e+06) (a factor on "
                              "the plant), got -1")


def test_the_faults_and_mismatch_tables_have_a_row_per_declared_field():
    from dataclasses import fields

    from hil.config.faults import FaultSpec
    from hil.config.mismatch import Mismatch

    text = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    for cls, prefix in ((FaultSpec, ""), (Mismatch, "mismatch.")):
        for f in fields(cls):
            assert f"| `{prefix}{f.name}` |" in text, (cls.__name__, f.name)
