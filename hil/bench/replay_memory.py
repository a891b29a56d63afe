"""Memory of a replay against the length of its file (issue 26, item 1).

``hil sim --scenario replay --duration-s RUN`` on a generated file of ``short`` and of
``long`` seconds at ``rate_hz`` (60 s and 3600 s at 1 kHz in the full benchmark, all eight
columns as ``plant.excitation.write_hull_motion_csv`` writes them), each in its own process
(hil.bench.memory.MeasuredChild): max RSS of each and their ratio (target: long <= 1.3 x
short). The reader streams the file and stops past the run's end (plant.excitation_csv),
so the ratio says whether the memory follows the run or the file.

The files are sines with their exact derivatives (pitch 0.7 Hz 10 mrad, yaw 0.3 Hz 20
mrad, a_z 1.9 Hz 0.8 m/s²: within every check of plant.excitation_checks), written one
10 s period at a time (a one-hour 1 kHz file is ~0.4 GB) and deleted after the runs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hil.bench.memory import run_child

TARGET_RATIO = 1.3
PERIOD_S = 10.0  # the generated motion's period
_HEADER = ("t_s,pitch_rad,pitch_rate_rad_s,pitch_acc_rad_s2,yaw_rad,yaw_rate_rad_s,"
           "yaw_acc_rad_s2,accel_z_m_s2")


def write_sine_file(path: Path, duration_s: float, rate_hz: float) -> int:
    """Writes ``duration_s`` of hull motion at ``rate_hz`` to ``path``; returns its bytes.

    The three sines repeat every :data:`PERIOD_S` (7, 3 and 19 cycles), so one period's
    seven motion columns are formatted once and only ``t_s`` per row (np.savetxt of all
    eight took minutes for an hour at 1 kHz on the shared machine)."""
    n = int(round(duration_s * rate_hz)) + 1
    per = int(round(PERIOD_S * rate_hz))
    t = np.arange(per) / rate_hz
    w_p, w_y, w_z = 2 * math.pi * 0.7, 2 * math.pi * 0.3, 2 * math.pi * 1.9
    sp, cp, sy, cy = np.sin(w_p * t), np.cos(w_p * t), np.sin(w_y * t), np.cos(w_y * t)
    cols = np.column_stack((0.01 * sp, 0.01 * w_p * cp, -0.01 * w_p**2 * sp, 0.02 * sy,
                            0.02 * w_y * cy, -0.02 * w_y**2 * sy, 0.8 * np.sin(w_z * t)))
    motion = [",".join(f"{v:.6e}" for v in row) for row in cols.tolist()]
    with path.open("w", encoding="utf-8") as f:
        f.write(f"# bench: {duration_s:g} s of sines at {rate_hz:g} Hz (hil.bench."
                f"replay_memory)\n{_HEADER}\n")
        for lo in range(0, n, per):
            f.write("".join(f"{k / rate_hz:.6f},{motion[k - lo]}\n"
                            for k in range(lo, min(n, lo + per))))
    return path.stat().st_size


def replay_rss(out_root: Path, run_s: float, short_file_s: float, long_file_s: float,
               rate_hz: float) -> dict[str, Any]:
    """Max RSS of a ``run_s`` replay of a ``short_file_s`` and a ``long_file_s`` file."""
    out_root.mkdir(parents=True, exist_ok=True)
    runs: dict[str, Any] = {}
    for name, file_s in (("short", short_file_s), ("long", long_file_s)):
        path = out_root / f"memory-replay-{name}.csv"
        try:
            size = write_sine_file(path, file_s, rate_hz)
            runs[name] = {"file_s": file_s, "file_bytes": size, **run_child(
                ["sim", "--scenario", "replay", "--excitation", str(path), "--duration-s",
                 f"{run_s:g}", "--out", str(out_root / f"memory-replay-{name}"), "--force"])}
        finally:
            path.unlink(missing_ok=True)
    ratio = runs["long"]["max_rss_kib"] / max(1, runs["short"]["max_rss_kib"])
    return {"what": f"max RSS of hil sim --scenario replay --duration-s {run_s:g} (its own "
                    f"process) on a {short_file_s:g} s and a {long_file_s:g} s file at "
                    f"{rate_hz:g} Hz (target: long <= {TARGET_RATIO:g} x short)",
            "run_s": run_s, "rate_hz": rate_hz, **runs, "ratio_long_over_short": ratio,
            "target_ratio": TARGET_RATIO, "target_met": ratio <= TARGET_RATIO}


def render(r: dict[str, Any]) -> list[str]:
    """The markdown of :func:`replay_rss`'s result (BENCHMARKS.md section 8)."""
    out = ["### Replay of a long file", "", r["what"] + ".", "",
           "| file | file size | max RSS | wall | exit |", "|---|---|---|---|---|"]
    for k in ("short", "long"):
        x = r[k]
        out.append(f"| {x['file_s']:g} s at {r['rate_hz']:g} Hz | "
                   f"{x['file_bytes'] / 2**20:.1f} MiB | {x['max_rss_kib']} KiB | "
                   f"{x['wall_s']:.1f} s | {x['exit_code']} |")
    met = "met" if r["target_met"] else "**missed**"
    out += ["", f"Replay long file / short file: {r['ratio_long_over_short']:.3f} (target <= "
            f"{r['target_ratio']:g}: {met}).", ""]
    return out
