"""Adding a gain is one declaration (issue 21 item 5): a field declared on a gains class
reaches the validation, the kit's C struct (compiled, its value read back from C), the
preset initializer and the docs table, with nothing else written."""

from __future__ import annotations

import ctypes
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import pytest

from hil.controllers import HoldReference, PidController, PidGains
from hil.controllers.checks import Pair
from hil.dspkit import gains_c
from hil.dspkit.build import find_compiler
from paramspec import markdown_table, param


@dataclass(frozen=True)
class PidGainsPlus(PidGains):
    """PidGains as it would read with one more line in hil/controllers/gains.py."""

    Kff: Pair = param((0.5, 0.25), shape="pair", low=0.0, unit="N·m·s²/rad",
                      doc="acceleration feed-forward", c_type="real")


def test_the_new_gain_is_validated_with_the_dotted_message() -> None:
    assert PidGainsPlus.from_dict({"Kff": 2}).Kff == (2.0, 2.0)
    assert PidGainsPlus.from_dict({"Kff": [1, 3]}).Kff == (1.0, 3.0)
    with pytest.raises(ValueError, match=r"^controllers\.pid\.Kff\[1\] must be >= 0, got -1$"):
        PidGainsPlus.from_dict({"Kff": [1, -1]})
    with pytest.raises(ValueError, match=r"^controllers\.pid\.Kff must be a number"):
        PidGainsPlus.from_dict({"Kff": "x"})
    with pytest.raises(ValueError, match=r"controllers\.pid\.Kff is not a known key"):
        PidGains.from_dict({"Kff": 1})  # and the real PidGains does not have it


def test_the_new_gain_is_a_row_of_the_docs_table() -> None:
    row = "| `controllers.pid.Kff` | [0.5, 0.25] | (az, el) >= 0 | N·m·s²/rad | acceleration"
    assert row in markdown_table(PidGainsPlus, "controllers.pid")
    assert "Kff" not in markdown_table(PidGains, "controllers.pid")


def test_the_new_gain_is_a_member_of_the_c_struct_with_its_value(tmp_path: Path) -> None:
    """The generated header, compiled with the preset initializer of these gains: the
    struct has Kff[2] beside every member the laws use, and C reads the values back."""
    cc = find_compiler()
    g = PidGainsPlus.from_dict({"Kff": [1.5, 0.125], "Kp": [7, 8], "tau_max_nm": 9})
    header = gains_c.header([PidGainsPlus])
    assert "dspkit_real_t Kff[2];" in header
    assert "Kff" not in gains_c.header([PidGains])
    ctrl = PidController(g, HoldReference(), None, 1e-3)
    fields = gains_c.initializer(g, ctrl)
    assert ".Kff = {DSPKIT_R(1.5), DSPKIT_R(0.125)}" in fields
    src_dir = Path(str(resources.files("hil.dspkit").joinpath("c")))
    tmp = tmp_path
    (tmp / "dspkit_gains.h").write_text(header, encoding="utf-8")
    (tmp / "probe.c").write_text(
        '#include <math.h>\n#include "dspkit_gains.h"\n'
        "static const dspkit_pid_gains_t G = {\n    " + ",\n    ".join(fields) + "\n};\n"
        "double probe(int i) {\n"
        "    const double v[] = {G.Kff[0], G.Kff[1], G.Kp[0], G.Kp[1], G.tau_max_nm[0],\n"
        "                        G.anti_windup, G.derivative};\n"
        "    return v[i];\n}\n", encoding="utf-8")
    lib = tmp / "probe.so"
    subprocess.run([*cc.split(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-DDSPKIT_REAL_DOUBLE", "-shared", "-fPIC", f"-I{src_dir}", f"-I{tmp}",
                    str(tmp / "probe.c"), "-o", str(lib)], check=True, capture_output=True)
    probe = ctypes.CDLL(str(lib)).probe
    probe.restype, probe.argtypes = ctypes.c_double, [ctypes.c_int]
    got = [probe(i) for i in range(7)]
    # conditional = index 0, gyro = index 0 (the choices' order is the C enum's)
    assert got == [1.5, 0.125, 7.0, 8.0, 9.0, 0.0, 0.0]


def test_every_member_the_laws_read_is_generated() -> None:
    """The laws' C sources did not change: each g->member they read is in the header."""
    import re

    from hil.dspkit import presets_c

    header = gains_c.header(presets_c.gains_types())
    declared = set(re.findall(r"\b(\w+)(?:\[[^\]]*\])?;", header))
    src = Path(str(resources.files("hil.dspkit").joinpath("c")))
    used: set[str] = set()
    for path in sorted(src.glob("ctrl_*.c")):
        used |= set(re.findall(r"\bg->(\w+)", path.read_text(encoding="utf-8")))
    assert used and used <= declared, sorted(used - declared)
