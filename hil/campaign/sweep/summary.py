"""summary.md of a finished campaign: per controller the spread and the worst case.

Read from results.csv (one pass, one value per case and column kept). Per controller and
metric: how many cases have a value, mean, standard deviation, best, worst and which case
was worst (larger is worse for every metric here; a step that never settles is counted
apart and is worse than any settling time). Then μθ by the level of each factor that
varies over a few levels, the worst case of each controller re-run through the scalar
reference for the figures (:mod:`.figures`), and the campaign's timing.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hil.config.scenarios import commands_step
from hil.controllers import registry

from .cases import Case
from .results import RESULTS_CSV, iter_rows
from .spec import SweepSpec

__all__ = ["SUMMARY_METRICS", "load_columns", "write_summary"]

#: (column, label, display scale, unit)
SUMMARY_METRICS: tuple[tuple[str, str, float, str], ...] = (
    ("az.mean_abs_error_rad", "μθ az", 1e3, "mrad"),
    ("el.mean_abs_error_rad", "μθ el", 1e3, "mrad"),
    ("az.max_abs_error_rad", "max error az", 1e3, "mrad"),
    ("el.max_abs_error_rad", "max error el", 1e3, "mrad"),
    ("az.settling_time_s", "settling az", 1.0, "s"),
    ("el.settling_time_s", "settling el", 1.0, "s"),
    ("az.overshoot", "overshoot az", 100.0, "%"),
    ("el.overshoot", "overshoot el", 100.0, "%"),
    ("az.peak_torque_nm", "peak torque az", 1e-3, "kN·m"),
    ("el.peak_torque_nm", "peak torque el", 1e-3, "kN·m"),
    ("saturated_time_az_s", "saturated az", 1.0, "s"),
    ("saturated_time_el_s", "saturated el", 1.0, "s"),
    ("safe_state_entries", "safe-state entries", 1.0, ""),
    ("end_stop_hits", "end-stop hits", 1.0, ""),
)
MU = ("az.mean_abs_error_rad", "el.mean_abs_error_rad")
STEP_ONLY = ("settling_time_s", "overshoot")
MAX_LEVELS = 12


def load_columns(directory: Path, columns: Sequence[str]) -> dict[str, list[Any]]:
    """The chosen columns of results.csv as lists (in case order)."""
    out: dict[str, list[Any]] = {c: [] for c in columns}
    for row in iter_rows(Path(directory) / RESULTS_CSV):
        for c in columns:
            out[c].append(row[c])
    return out


def _fmt(v: float | None, scale: float = 1.0) -> str:
    if v is None or not math.isfinite(v):
        return "n/a" if v is None else str(v)
    return f"{v * scale:.4g}"


def _stats_table(cols: dict[str, list[Any]], idx: np.ndarray, labels: dict[int, str]
                 ) -> list[str]:
    lines = ["| metric | cases | mean | std | best | worst | worst case |",
             "|---|---|---|---|---|---|---|"]
    for col, label, scale, unit in SUMMARY_METRICS:
        rows = idx
        if col.endswith(STEP_ONLY):  # only a step has them; None there is "never settled"
            rows = np.array([i for i in idx if commands_step(cols["scenario"][i])], dtype=int)
        vals = [cols[col][i] for i in rows]
        have = [(v, int(i)) for v, i in zip(vals, rows, strict=True) if v is not None]
        name = f"{label} ({unit})" if unit else label
        missing = len(vals) - len(have)
        if not have and not (col.endswith("settling_time_s") and vals):
            continue  # not a metric of this scenario (settling of a hold, ...)
        if not have:
            lines.append(f"| {name} | 0 ({missing} never settle) | | | | never | "
                         f"{labels[int(rows[0])]} |")
            continue
        x = np.array([v for v, _ in have], dtype=float)
        worst = max(have, key=lambda p: (p[0], -p[1]))
        extra = ""
        if col.endswith("settling_time_s") and missing:
            extra = f" ({missing} never settle)"
            worst_case = labels[next(int(i) for v, i in zip(vals, rows, strict=True)
                                     if v is None)]
            worst_txt = "never"
        else:
            same = float(x.min()) == float(x.max())
            worst_case = "(all equal)" if same and len(have) > 1 else labels[worst[1]]
            worst_txt = _fmt(worst[0], scale)
        lines.append(f"| {name} | {len(have)}{extra} | {_fmt(float(x.mean()), scale)} | "
                     f"{_fmt(float(x.std()), scale)} | {_fmt(float(x.min()), scale)} | "
                     f"{worst_txt} | {worst_case} |")
    return lines


def worst_by_mu(cols: dict[str, list[Any]], idx: np.ndarray) -> int | None:
    """The case (row number) of ``idx`` with the largest μθ az + μθ el (diverged first)."""
    best: tuple[float, int] | None = None
    for i in idx:
        a, e = cols[MU[0]][i], cols[MU[1]][i]
        score = math.inf if a is None or e is None else a + e
        if best is None or score > best[0]:
            best = (score, int(i))
    return None if best is None else best[1]


def _by_factor(spec: SweepSpec, cols: dict[str, list[Any]], controllers: list[str]
               ) -> list[str]:
    out: list[str] = []
    for factor in spec.varied:
        if factor == "controller":
            continue
        levels = sorted({v for v in cols[factor]}, key=lambda v: (v is None, str(type(v)), v))
        if len(levels) > MAX_LEVELS:
            continue
        out += [f"### μθ by {factor} (mean, mrad: az / el)", "",
                f"| {factor} | " + " | ".join(controllers) + " |",
                "|---|" + "---|" * len(controllers)]
        for lv in levels:
            cells = []
            for c in controllers:
                rows = [i for i, (f, cc) in enumerate(zip(cols[factor], cols["controller"],
                                                          strict=True)) if f == lv and cc == c]
                mu = [[cols[m][i] for i in rows if cols[m][i] is not None] for m in MU]
                cells.append(" / ".join(_fmt(float(np.mean(v)), 1e3) if v else "n/a"
                                        for v in mu))
            out.append(f"| {lv} | " + " | ".join(cells) + " |")
        out.append("")
    return out


def write_summary(spec: SweepSpec, cases: Sequence[Case], directory: Path, *,
                  figures: bool = True, timing: dict[str, Any] | None = None,
                  notes: Sequence[str] = ()) -> list[str]:
    """Write summary.md (and the figures) of a complete campaign; the files written.

    ``notes``: lines said once under the head (the controllers run on the scalar loop,
    engine.fallback_notes)."""
    directory = Path(directory)
    need = ["index", "controller", "scenario", *spec.varied, *(m for m, *_ in SUMMARY_METRICS)]
    cols = load_columns(directory, list(dict.fromkeys(need)))
    labels = {i: f"#{cases[cols['index'][i]].index} {cases[cols['index'][i]].label()}"
              for i in range(len(cols["index"]))}
    order = {n: k for k, n in enumerate(registry.NAMES)}
    controllers = sorted(set(cols["controller"]), key=lambda c: order.get(c, 99))
    lines = [f"# Sweep {spec.name}", ""]
    if spec.description:
        lines += [spec.description.strip(), ""]
    lines += [f"{len(cases)} cases from {spec.path.name} (engine {spec.engine}); one row each "
              "in results.csv / results.parquet (columns: every factor, every metric of "
              "summary.json). Varied: " + (", ".join(spec.varied) or "nothing") + ".", ""]
    if notes:
        lines += [f"- {n}" for n in notes] + [""]
    if timing:
        lines += [f"This run: {timing['ran']} cases in {timing['chunks']} chunks on "
                  f"{timing['executor']}, {timing['wall_s']:.1f} s wall "
                  f"({timing['compute_s']:.1f} s in the chunks).", ""]
    worst: dict[str, int] = {}
    for c in controllers:
        idx = np.array([i for i, x in enumerate(cols["controller"]) if x == c])
        label = _label(c)
        lines += [f"## {label} ({c}): {idx.size} cases", ""]
        lines += _stats_table(cols, idx, labels) + [""]
        w = worst_by_mu(cols, idx)
        if w is not None:
            worst[c] = w
            lines += [f"Worst case by μθ (az + el): {labels[w]}.", ""]
    lines += _by_factor(spec, cols, controllers)
    files = []
    if figures:
        from .figures import make_figures

        figs = make_figures(spec, cases, cols, controllers, worst, directory)
        if figs:
            lines += ["## Figures", ""] + [f"![{t}]({p})" for t, p in figs.items()] + [""]
            files += [str(directory / p) for p in figs.values()]
    path = directory / "summary.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return [str(path), *files]


def _label(name: str) -> str:
    """The controller's label (its registry row's), or its name where it no longer
    resolves (a results.csv read back without its module)."""
    try:
        return registry.resolve(name).label
    except ValueError:
        return name


def by_controller(cols: dict[str, list[Any]], column: str) -> dict[str, list[float]]:
    """Column values (finite, not None) per controller."""
    out: dict[str, list[float]] = defaultdict(list)
    for c, v in zip(cols["controller"], cols[column], strict=True):
        if v is not None and math.isfinite(v):
            out[c].append(v)
    return out
