"""The figures of summary.md: μθ per controller and per factor, and the worst cases.

- ``mu_by_controller.png``: the distribution of μθ (Eq. 17) over the cases, per axis and
  controller (box: quartiles, whiskers 5-95 %, points beyond);
- ``mu_by_<factor>.png``: the same split by each factor that varies (boxes per level for a
  few levels, a scatter against the value for a continuous factor);
- ``worst_cases.png``: each controller's worst case (by μθ az + el) re-run through the
  scalar reference (``hil sim``'s loop), its error over time on both axes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hil.engine.runner import scalar_run

from .cases import Case
from .spec import SweepSpec

__all__ = ["make_figures"]

COLOURS = {"smc_rbf": "tab:red", "smc": "tab:green", "pid": "tab:blue"}
MU = (("az.mean_abs_error_rad", "azimuth"), ("el.mean_abs_error_rad", "elevation"))


def _colour(c: str, i: int) -> str:
    return COLOURS.get(c, f"C{i + 3}")


def _values(cols: dict[str, list[Any]], column: str, rows: list[int]) -> np.ndarray:
    v = [cols[column][i] for i in rows]
    return np.array([x for x in v if x is not None and math.isfinite(x)], dtype=float) * 1e3


def make_figures(spec: SweepSpec, cases: list[Case], cols: dict[str, list[Any]],
                 controllers: list[str], worst: dict[str, int], directory: Path
                 ) -> dict[str, str]:
    """Write the PNGs into ``directory``/figures; {title: path relative to directory}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = Path(directory) / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}
    rows_of = {c: [i for i, x in enumerate(cols["controller"]) if x == c] for c in controllers}
    box = {"whis": (5, 95), "showfliers": True, "flierprops": {"markersize": 2}}

    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
    for ax, (col, name) in zip(axs, MU, strict=True):
        data = [_values(cols, col, rows_of[c]) for c in controllers]
        ax.boxplot([d if d.size else [np.nan] for d in data], tick_labels=controllers, **box)
        ax.set_title(f"μθ {name}")
        ax.set_ylabel("mrad")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{spec.name}: μθ over {len(cases)} cases")
    fig.tight_layout()
    fig.savefig(fig_dir / "mu_by_controller.png", dpi=110)
    plt.close(fig)
    out["μθ by controller"] = "figures/mu_by_controller.png"

    for factor in spec.varied:
        if factor == "controller":
            continue
        values = cols[factor]
        levels = sorted({v for v in values if v is not None}, key=lambda v: (str(type(v)), v))
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in levels)
        fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
        for ax, (col, name) in zip(axs, MU, strict=True):
            if numeric and len(levels) > 12:
                for k, c in enumerate(controllers):
                    r = [i for i in rows_of[c] if cols[col][i] is not None]
                    ax.scatter([values[i] for i in r], [cols[col][i] * 1e3 for i in r], s=4,
                               alpha=0.5, color=_colour(c, k), label=c)
                ax.set_xlabel(factor)
                ax.legend(fontsize=7)
            else:
                width = 0.8 / max(1, len(controllers))
                for k, c in enumerate(controllers):
                    data = [_values(cols, col, [i for i in rows_of[c] if values[i] == lv])
                            for lv in levels]
                    pos = np.arange(len(levels)) + (k - (len(controllers) - 1) / 2) * width
                    bp = ax.boxplot([d if d.size else [np.nan] for d in data], positions=pos,
                                    widths=width * 0.9, patch_artist=True, **box)
                    for patch in bp["boxes"]:
                        patch.set_facecolor(_colour(c, k))
                        patch.set_alpha(0.5)
                    ax.plot([], [], color=_colour(c, k), label=c)
                ax.set_xticks(np.arange(len(levels)), [f"{v:g}" if numeric else str(v)
                                                       for v in levels])
                ax.set_xlabel(factor)
                ax.legend(fontsize=7)
            ax.set_title(f"μθ {name}")
            ax.set_ylabel("mrad")
            ax.grid(alpha=0.3)
        fig.tight_layout()
        name = "mu_by_" + factor.replace(".", "_") + ".png"
        fig.savefig(fig_dir / name, dpi=110)
        plt.close(fig)
        out[f"μθ by {factor}"] = f"figures/{name}"

    if worst:
        fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        for k, (c, row) in enumerate(worst.items()):
            case = cases[cols["index"][row]]
            _, sig = scalar_run(case)
            for ax, axis in zip(axs, ("az", "el"), strict=True):
                ax.plot(sig["t_s"], sig[f"err_{axis}_rad"] * 1e3, color=_colour(c, k), lw=0.8,
                        label=f"{c}: #{case.index} {case.label()}")
        for ax, axis in zip(axs, ("azimuth", "elevation"), strict=True):
            ax.set_ylabel(f"error {axis} (mrad)")
            ax.grid(alpha=0.3)
        axs[0].legend(fontsize=6)
        axs[1].set_xlabel("t (s)")
        fig.suptitle("worst case of each controller (by μθ az + el), scalar reference")
        fig.tight_layout()
        fig.savefig(fig_dir / "worst_cases.png", dpi=110)
        plt.close(fig)
        out["worst cases"] = "figures/worst_cases.png"
    return out
