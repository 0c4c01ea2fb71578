"""Export one gait cycle's joint and segment angles, resampled to 101 points (0-100 %).

Formats, by the file suffix:

* ``.csv``: a header row and 101 rows, comma-separated. Each header is the
  column's name with its unit appended (``time_s``, ``hip_flexion_r_deg``,
  ``pelvis_tx_m``, ``com_x_m``; ``pct`` as is).
* ``.mot``: an OpenSim motion file (Storage format: name line, ``version=1``,
  ``nRows``, ``nColumns``, ``inDegrees=yes``, ``endheader``, then a tab-separated
  table whose first column is ``time``). Headers are the bare names, so that
  OpenSim matches them to the coordinates of the model that
  :mod:`mjgait.viz.opensim_model` writes (``pelvis_tx``, ``pelvis_ty``,
  ``hip_flexion_r/l``, ``knee_angle_r/l``); it ignores the other columns.

Columns (both formats, in this order; name, unit)::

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
    com_x, com_y    m     whole-body centre of mass (all 7 bodies), in the frame of pelvis_tx/pelvis_ty,
                          from mjgait's own kinematics (analytic.geometry) and WalkerParams' masses

The "right" leg is the stance leg of the gait's step (:func:`mjgait.gait.measures.cycle_angles`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from mjgait.gait.measures import cycle_angles
from mjgait.infra.outputs import atomic_path
from mjgait.viz.common import require_step
from mjgait.walker.geometry import model_arrays
from mjgait.walker.params import WalkerParams

__all__ = ["cycle_table", "cycle_frame", "export_cycle", "read_mot", "whole_body_com", "csv_header", "UNITS",
           "EXPORT_SUFFIXES", "N_POINTS"]

EXPORT_SUFFIXES = (".csv", ".mot")
N_POINTS = 101


def _unit(name: str) -> str:
    if name == "time":
        return "s"
    if name == "pct":
        return ""
    if name.startswith(("pelvis_", "com_")):
        return "m"
    return "deg"


def csv_header(name: str) -> str:
    """The CSV header of column ``name``: the name with its unit appended (``pct`` has none)."""
    unit = _unit(name)
    return f"{name}_{unit}" if unit else name


#: unit of each column of :func:`cycle_table` ("" for pct)
UNITS = {n: _unit(n) for n in ("time", "pct", "hip_flexion_r", "knee_angle_r", "thigh_angle_r", "shank_angle_r",
                               "hip_flexion_l", "knee_angle_l", "thigh_angle_l", "shank_angle_l",
                               "pelvis_tx", "pelvis_ty", "com_x", "com_y")}


def whole_body_com(q: np.ndarray, p: WalkerParams) -> np.ndarray:
    """Whole-body centre of mass (n, 2) (m) of configurations ``q`` (n, 6) = (hip x, hip y, 4 angles in rad).

    Sums the 7 bodies of :func:`mjgait.walker.geometry.model_arrays` (upper body at the hip, both
    legs' thigh, shank and foot), each at its chain point, weighted by its mass.
    """
    m = model_arrays(p)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    s, c = np.sin(q[:, 2:]), np.cos(q[:, 2:])
    x = q[:, [0]] + s @ m.body_a[:, 2:].T + c @ m.body_b[:, 2:].T  # (n, 7) body CoM positions
    y = q[:, [1]] - c @ m.body_a[:, 2:].T + s @ m.body_b[:, 2:].T
    M = m.body_m.sum()
    return np.stack([x @ m.body_m / M, y @ m.body_m / M], axis=1)


def cycle_table(gait: Any, n: int = N_POINTS) -> dict[str, np.ndarray]:
    """The export's columns (see the module docstring), each (n,), as an ordered dict."""
    if (n - 1) % 2:
        raise ValueError("n must be odd, so that 50 % (toe-off) is a sample")
    step = require_step(gait, "export")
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
    # each row is one configuration: the right leg at pct, the left at pct + 50 (the same instant)
    q = np.column_stack([hip_x, hip_y] + [np.radians(cols[f"{seg}_angle_{side}"])
                                           for side in "rl" for seg in ("thigh", "shank")])
    com = whole_body_com(q, step.params)
    cols["com_x"] = com[:, 0]
    cols["com_y"] = com[:, 1]
    return cols


def cycle_frame(gait: Any, n: int = N_POINTS):
    """:func:`cycle_table` as a pandas DataFrame, columns named as in the CSV (units included)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("DataFrames need pandas: pip install 'mjgait[pandas]' (or pip install pandas)") from None
    cols = cycle_table(gait, n)
    return pd.DataFrame({csv_header(k): v for k, v in cols.items()})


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
    with atomic_path(path) as tmp, open(tmp, "w", newline="\n") as f:
        if suffix == ".csv":
            f.write(",".join(csv_header(k) for k in names) + "\n")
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
