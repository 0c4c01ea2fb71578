"""Export one gait cycle's joint and segment angles, resampled to 101 points (0-100 %).

Formats, by the file suffix:

* ``.csv``: a header row and 101 rows, comma-separated.
* ``.mot``: an OpenSim motion file (Storage format: name line, ``version=1``,
  ``nRows``, ``nColumns``, ``inDegrees=yes``, ``endheader``, then a tab-separated
  table whose first column is ``time``).

Columns (both formats, in this order)::

    time            s     0 at initial contact (IC) of the right leg, 2 step times at 100 %
    pct             %     gait cycle of the right leg (0 = IC, 50 = toe-off, 100 = next IC)
    hip_flexion_r   deg   thigh angle from the vertical (the trunk is an upright point mass)
    knee_angle_r    deg   knee flexion, positive flexed (OpenSim's Rajagopal-model sign;
                          gait2392 uses the opposite sign)
    thigh_angle_r   deg   from the vertical, + when the knee is ahead of the hip
    shank_angle_r   deg   from the vertical, + when the ankle is ahead of the knee
    ..._l                 the same for the left leg: the right leg half a cycle later
    pelvis_tx       m     hip advance from IC (two step lengths over the cycle)
    pelvis_ty       m     hip height above the floor

The "right" leg is the stance leg of the gait's step (:func:`mjgait.measures.cycle_angles`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from mjgait.gait.measures import cycle_angles

__all__ = ["cycle_table", "export_cycle", "read_mot", "EXPORT_SUFFIXES", "N_POINTS"]

EXPORT_SUFFIXES = (".csv", ".mot")
N_POINTS = 101


def cycle_table(gait: Any, n: int = N_POINTS) -> dict[str, np.ndarray]:
    """The export's columns (see the module docstring), each (n,), as an ordered dict."""
    if (n - 1) % 2:
        raise ValueError("n must be odd, so that 50 % (toe-off) is a sample")
    step = gait.step
    T = float(step.step_time_s)
    L = float(step.step_length_m) if np.isfinite(step.step_length_m) else float(step.q[-1, 0] - step.q[0, 0])
    ca = cycle_angles(step, n=n)
    pct = ca["pct"]
    half = (n - 1) // 2
    other = (np.arange(n) + half) % (n - 1)  # the left leg is half a cycle later; 100 % == 0 %
    t = step.t - step.t[0]
    stance = pct <= 50.0
    tau = np.where(stance, pct / 50.0 * T, (pct - 50.0) / 50.0 * T)
    hip_x = np.interp(tau, t, step.q[:, 0]) - step.q[0, 0] + np.where(stance, 0.0, L)
    hip_y = np.interp(tau, t, step.q[:, 1])
    cols: dict[str, np.ndarray] = {"time": pct / 100.0 * 2.0 * T, "pct": pct}
    for side, idx in (("r", np.arange(n)), ("l", other)):
        cols[f"hip_flexion_{side}"] = ca["hip_deg"][idx]
        cols[f"knee_angle_{side}"] = ca["knee_deg"][idx]
        cols[f"thigh_angle_{side}"] = ca["thigh_deg"][idx]
        cols[f"shank_angle_{side}"] = ca["shank_deg"][idx]
    cols["pelvis_tx"] = hip_x
    cols["pelvis_ty"] = hip_y
    return cols


def export_cycle(gait: Any, path: str | os.PathLike, n: int = N_POINTS) -> Path:
    """Write :func:`cycle_table` of ``gait`` as CSV or OpenSim ``.mot`` (by the suffix of ``path``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in EXPORT_SUFFIXES:
        raise ValueError(f"export file must end in {' or '.join(EXPORT_SUFFIXES)}, got {path.name!r}")
    cols = cycle_table(gait, n)
    names = list(cols)
    data = np.column_stack([cols[k] for k in names])
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="\n") as f:
        if suffix == ".csv":
            f.write(",".join(names) + "\n")
            for row in data:
                f.write(",".join(f"{v:.8g}" for v in row) + "\n")
        else:
            f.write(f"{path.stem}\n")
            f.write("version=1\n")
            f.write(f"nRows={data.shape[0]}\n")
            f.write(f"nColumns={data.shape[1]}\n")
            f.write("inDegrees=yes\n")
            f.write("endheader\n")
            f.write("\t".join(names) + "\n")
            for row in data:
                f.write("\t".join(f"{v:.8f}" for v in row) + "\n")
    return path


def read_mot(path: str | os.PathLike) -> tuple[dict[str, str], list[str], np.ndarray]:
    """Read an OpenSim ``.mot``/``.sto`` file: (header key=value pairs with ``name``, column names, data)."""
    lines = Path(path).read_text().splitlines()
    header: dict[str, str] = {"name": lines[0].strip()}
    i = 1
    while lines[i].strip() != "endheader":
        if "=" in lines[i]:
            k, v = lines[i].split("=", 1)
            header[k.strip()] = v.strip()
        i += 1
    names = lines[i + 1].split("\t")
    data = np.array([[float(x) for x in ln.split("\t")] for ln in lines[i + 2:] if ln.strip()])
    return header, names, data
