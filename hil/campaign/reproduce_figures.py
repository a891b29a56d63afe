"""The figures of docs/REPRODUCTION.md, like the paper's Figs. 4-6 (hil reproduce)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hil.campaign.paper_cases import CONTROLLERS, LABEL, ROAD_CASES, Runs, road_label, short_case

# one line style per controller, so that equal traces (SMC-RBF = SMC on paper-literal)
# stay visible: the wide solid one underneath, dashed and dotted over it
STYLES = {"smc_rbf_paper": {"color": "tab:orange", "ls": "-", "lw": 1.0, "marker": "o",
                            "markevery": 0.1, "markersize": 3},
          "smc_rbf": {"color": "tab:red", "ls": "-", "lw": 2.4},
          "smc": {"color": "tab:green", "ls": "--", "lw": 1.4},
          "pid": {"color": "tab:blue", "ls": ":", "lw": 1.6}}


def relative(path: Path, rel_to: Path | None) -> str:
    """``path`` relative to ``rel_to`` (the markdown's folder) where it can be."""
    if rel_to is None:
        return str(path)
    try:
        return str(path.resolve().relative_to(rel_to.resolve()))
    except ValueError:
        return str(path.resolve())


def make_figures(runs: Runs, fig_dir: Path, rel_to: Path | None = None) -> dict[str, str]:
    """Figs. 4/5 (angle, error, torque of the step; az and el) and Fig. 6 (μθ bars) per
    preset, as PNG; returns {title: path relative to ``rel_to``}."""
    import matplotlib.pyplot as plt

    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}

    def rel(path: Path) -> str:
        return relative(path, rel_to)

    for name, (title, fig) in build_figures(runs).items():
        fig.tight_layout()
        path = fig_dir / name
        fig.savefig(path, dpi=90)
        plt.close(fig)
        out[title] = rel(path)
    return out


def build_figures(runs: Runs) -> dict[str, tuple[str, Any]]:
    """{file name: (title, matplotlib Figure)} of :func:`make_figures`, not yet saved."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    figs: dict[str, tuple[str, Any]] = {}
    for p in runs.dt_s:
        for i, ax in enumerate(("az", "el")):
            fig, axs = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
            for c in CONTROLLERS:
                sig = runs.step_signals.get((p, c))
                if sig is None:
                    continue
                t = sig["t_s"][::5]
                axs[0].plot(t, sig[f"theta_{ax}_rad"][::5], label=LABEL[c], **STYLES[c])
                axs[1].plot(t, sig[f"err_{ax}_rad"][::5], **STYLES[c])
                axs[2].plot(t, sig[f"tau_applied_{ax}_nm"][::5] / 1e3, **STYLES[c])
            sig0 = next((runs.step_signals[(p, c)] for c in CONTROLLERS
                         if (p, c) in runs.step_signals), None)
            if sig0 is not None:
                axs[0].plot(sig0["t_s"][::5], sig0[f"ref_{ax}_rad"][::5], color="k", ls="-.",
                            lw=0.8, label="command")
            axs[0].set_ylabel("inertial angle (rad)")
            axs[1].set_ylabel("error (rad)")
            axs[2].set_ylabel("applied torque (kN·m)")
            axs[2].set_xlabel("t (s)")
            lim = 0.5 if i == 0 else 0.3
            lows = [float(np.nanmin(runs.step_signals[(p, c)][f"theta_{ax}_rad"]))
                    for c in CONTROLLERS if (p, c) in runs.step_signals]
            low = max(-0.3, min([-0.05, *lows]) * 1.1)  # show a falling gun, within reason
            axs[0].set_ylim(low, lim)
            axs[1].set_ylim(-lim / 2, lim)
            axs[0].legend(loc="lower right", fontsize=8)
            name = "azimuth" if ax == "az" else "elevation"
            fig.suptitle(f"{p}: step (Eq. 16), {name} (cf. paper Fig. {4 + i})")
            for a in axs:
                a.grid(alpha=0.3)
            figs[f"{p}_step_{ax}.png"] = (f"{p} step {name}", fig)
        fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
        cases = [road_label(c, v) for c, v in ROAD_CASES]
        x = np.arange(len(cases))
        present = [c for c in CONTROLLERS if (p, cases[0], c) in runs.metrics]
        width = 0.8 / len(present)
        for k, ax in enumerate(("az", "el")):
            for j, c in enumerate(present):
                vals = [runs.mu(p, lab, c, ax) for lab in cases]
                vals = [np.nan if v is None else 1e3 * v for v in vals]
                bars = axs[k].bar(x + (j - (len(present) - 1) / 2) * width, vals, width,
                                  color=STYLES[c]["color"], label=LABEL[c])
                # the values printed: a linear axis from zero shows the ratio, the label the
                # value
                axs[k].bar_label(bars, labels=["n/a" if v != v else f"{v:.3g}" for v in vals],
                                 fontsize=6, rotation=90, padding=2)
            axs[k].set_xticks(x, [short_case(lab) for lab in cases])
            axs[k].set_ylabel(f"μθ {ax} (mrad)")
            axs[k].set_ylim(0.0, axs[k].get_ylim()[1] * 1.15)
            axs[k].grid(alpha=0.3, axis="y")
        axs[0].legend(fontsize=8)
        fig.suptitle(f"{p}: μθ (Eq. 17, 6–10 s) per road case (cf. paper Fig. 6)")
        figs[f"{p}_road_mu.png"] = (f"{p} road mu_theta", fig)
    return figs
