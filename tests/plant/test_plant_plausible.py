"""Plausible ranges (plant/plausible.py): both presets inside, every row's edge found, the
override honoured, and docs/plant.md's table the module's own."""

from __future__ import annotations

import math
from operator import attrgetter
from pathlib import Path

import pytest

from plant import plausible
from plant.params import BENCH, PAPER, ParamError, params_from_dict

ROOT = Path(__file__).resolve().parents[2]


def nested(dotted: str, value: object) -> dict:
    out: dict = {}
    node = out
    parts = dotted.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return out


def overlay(*items: tuple[str, object]) -> dict:
    out: dict = {}
    for dotted, value in items:
        node = out
        parts = dotted.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def keys_of(row: plausible.Range) -> list[str]:
    return [row.key.replace("*", a) for a in plausible.AXES] if "*" in row.key else [row.key]


def enabling(row: plausible.Range) -> list[tuple[str, object]]:
    """What makes ``row`` apply on BENCH (a disabled backlash's rows do not)."""
    return [(row.when, True)] if row.when == "actuator.az.backlash.enabled" else []


def companions(key: str, side: str, value: float) -> list[tuple[str, object]]:
    """Other keys moved with ``key`` so its value alone is what is out of range (a Coulomb
    level above the static one, an upper stop below the lower one, are invalid)."""
    if key.endswith(".coulomb_nm") and side == "above":
        return [(key.replace("coulomb_nm", "static_nm"), value)]
    if key == "travel.el_max_rad" and side == "below":
        return [("travel.el_min_rad", -math.inf)]
    if key == "travel.el_min_rad" and side == "above":
        return [("travel.el_max_rad", math.inf)]
    return []


@pytest.mark.parametrize("base", [BENCH, PAPER], ids=["BENCH", "PAPER"])
def test_both_presets_are_plausible(base):
    assert plausible.findings(base) == []
    assert plausible.check_plausible(base) == []


def test_every_row_names_a_real_parameter_and_holds_the_bench_value():
    for row in plausible.RANGES:
        for key in keys_of(row):
            params = params_from_dict(overlay(*enabling(row)))
            value = attrgetter(key)(params)
            assert isinstance(value, (int, float)), key
            assert row.holds(value), (key, value, row.describe())


@pytest.mark.parametrize("row", plausible.RANGES, ids=[r.key for r in plausible.RANGES])
@pytest.mark.parametrize("side", ["below", "above"])
def test_just_outside_each_row_is_found_and_just_inside_is_not(row, side):
    edge = row.low if side == "below" else row.high
    step = max(abs(edge) * 0.01, 1e-9)
    outside = edge - step if side == "below" else edge + step
    inside = edge
    if isinstance(row.low, int) and isinstance(row.high, int):  # encoder bits
        outside = int(edge - 1 if side == "below" else edge + 1)
        if outside in row.also:
            outside = int(edge - 2 if side == "below" else edge + 2)
    # the end stops on PAPER's ideal joint: BENCH's linkage refuses a travel past ±90°
    base = PAPER if row.key.startswith("travel.") else BENCH
    tested = 0
    for key in keys_of(row):
        extra = companions(key, side, outside)
        try:
            bad = params_from_dict(overlay(*enabling(row), *extra, (key, outside)), base=base)
        except ParamError:
            continue  # not even valid (efficiency > 1): params.py refuses it already
        tested += 1
        found = plausible.findings(bad)
        assert [f.key for f in found] == [key], (key, outside)
        assert found[0].range is row
        with pytest.raises(plausible.ImplausibleError) as exc:
            plausible.check_plausible(bad)
        assert exc.value.key == key and isinstance(exc.value, ValueError)
        assert plausible.check_plausible(bad, allow=True) == found
        ok = params_from_dict(overlay(*enabling(row), *extra, (key, inside)), base=base)
        assert plausible.findings(ok) == [], (key, inside)
    # only where the range's edge is params.py's own bound (>= 0, efficiency <= 1) is there
    # no valid value beyond it
    assert tested or (side == "below" and row.low == 0) or (side == "above" and row.high == 1.0)


def test_the_special_values_stay_allowed():
    ideal = params_from_dict(overlay(
        ("actuator.az.motor_torque_max_nm", math.inf), ("actuator.el.force_max_n", math.inf),
        ("friction.az.stribeck_rad_s", math.inf), ("sensors.el.encoder_bits", 0)))
    assert plausible.findings(ideal) == []
    # no end stops: PAPER's ideal joint (BENCH's linkage needs the travel bounded)
    free = params_from_dict(overlay(("travel.el_min_rad", -math.inf),
                                    ("travel.el_max_rad", math.inf)), base=PAPER)
    assert plausible.findings(free) == []


def test_a_disabled_backlash_is_not_checked_an_enabled_one_is():
    off = params_from_dict(nested("actuator.az.backlash.stiffness_nm_rad", 1.0))
    assert plausible.findings(off) == []
    on = params_from_dict(overlay(("actuator.az.backlash.enabled", True),
                                  ("actuator.az.backlash.stiffness_nm_rad", 1.0)))
    assert [f.key for f in plausible.findings(on)] == ["actuator.az.backlash.stiffness_nm_rad"]


def test_the_message_names_key_value_range_and_reason():
    bad = params_from_dict(nested("body.m1_kg", 1e300))
    (f,) = plausible.findings(bad)
    assert f.message() == ("body.m1_kg = 1e+300 kg is outside the plausible range "
                           "[520, 52000] kg (" + f.range.reason + ")")
    assert "10x either way" in f.range.reason


def test_every_finding_is_reported_not_only_the_first():
    bad = params_from_dict(overlay(("body.m1_kg", 1e300), ("sensors.az.encoder_bits", 40)))
    assert [f.key for f in plausible.findings(bad)] == ["body.m1_kg", "sensors.az.encoder_bits"]


def test_docs_table_is_the_modules_own():
    doc = (ROOT / "docs" / "plant.md").read_text(encoding="utf-8")
    assert plausible.markdown_table() in doc
