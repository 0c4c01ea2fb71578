"""Test doubles for the study machinery: a deterministic synthetic periodic-gait solver.

Used by the tests as the solver spec :data:`SYN` ("module:function"); the tests put
this folder on ``sys.path`` / ``PYTHONPATH`` so local workers (forked) and
subprocesses (``python -m mjgait.cli.sweep``) import it too.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

#: the solver spec of :func:`synthetic_find_gait`
SYN = "sweep_doubles:synthetic_find_gait"


@dataclass
class _SyntheticGait:
    params: WalkerParams
    engine: str
    status: str
    periodic: bool
    stable: bool
    fixed_point: Any
    floquet_abs: list[float]
    measures: dict[str, Any]
    reason: str = ""
    step: Any = None
    solve_time_s: float = 0.0


def synthetic_find_gait(params: WalkerParams, *, engine: str = "synthetic",
                        guess: Any = None) -> _SyntheticGait:
    """A deterministic stand-in for :func:`mjgait.gait.continuation.find_gait`, for testing the sweep machinery.

    No physics: smooth made-up measures of (crouch c deg, push-off P N s, hip k N m/rad).
    Stable for c < 27.35 + 0.02 (P - 40) - 0.3 k, 17.3 < P < 97.7 and k < 4.83, except an
    isolated failure at 12.4 < c < 12.6 (continuation must go past it). Raises at
    63.9 < P < 64.1 (a solver crash). ``MJGAIT_SYNTHETIC_DELAY_S`` adds a sleep (s).
    """
    import numpy as np

    delay = float(os.environ.get("MJGAIT_SYNTHETIC_DELAY_S", "0") or 0)
    if delay > 0:
        time.sleep(delay)
    c, P, k = params.crouch_deg, params.pushoff_Ns, params.hip_k_Nm_per_rad
    if 63.9 < P < 64.1:
        raise RuntimeError("synthetic solver crash")
    fp = np.array([-0.2 - 0.004 * c + 0.001 * (P - 40), 1.1 + 0.01 * P, -0.5 - 0.02 * k])
    e = 10.2 * (P / 40) ** 2
    meas = {
        "speed_m_s": 0.85 + 0.005 * (P - 40) - 0.004 * c, "step_frequency_steps_s": 1.03 + 0.002 * k,
        "step_length_m": 0.83 - 0.003 * c, "peak_knee_flexion_deg": 38 - 1.1 * c + 0.1 * (P - 40) + 2 * k + c,
        "delta_kfs_deg": 38 - 1.1 * c + 0.1 * (P - 40) + 2 * k, "peak_knee_flexion_pct": 65.0,
        "knee_strike_pct": 75.0, "foot_clearance_mm": 2.2 - 0.5 * c + 0.05 * (P - 40) + 0.3 * k,
        "energy_J": {"pushoff": e, "pushoff_swing_leg": 0.25 * e, "pushoff_body": 0.75 * e,
                     "heel_strike_loss": 0.75 * e, "knee_strike_loss": 0.25 * e},
    }
    edge_c = 27.35 + 0.02 * (P - 40) - 0.3 * k
    lam = 0.5 + 0.5 * c / edge_c
    status, reason = Status.OK, ""
    if P <= 17.3:
        status, reason = Status.FALL, "synthetic: too little push-off"
    elif P >= 97.7:
        status, reason = Status.STANCE_FOOT_LIFT, "synthetic: too much push-off"
    elif 12.4 < c < 12.6:
        status, reason = Status.NOT_CONVERGED, "synthetic isolated failure"
    periodic = status == Status.OK
    stable = periodic and c < edge_c and k < 4.83
    if periodic and k >= 4.83:
        lam = 1.1
    meas["floquet_abs"] = [lam, 0.3]
    return _SyntheticGait(params, engine, status, periodic, stable, fp, [lam, 0.3], meas, reason)


#: a small grid study (3 push-off rows x 16 crouch values, edges bisected): 54 points, about 1 s
SAFE_STUDY = """
[study]
name = "safe"
kind = "grid"
[rows]
param = "pushoff_Ns"
start = 40.0
min = 36.0
max = 44.0
step = 4.0
[axis]
param = "crouch_deg"
start = 0.0
min = 0.0
max = 30.0
step = 2.0
edge_tol = 0.5
"""


def finished_reference(folder: Any) -> dict[str, Any]:
    """An uninterrupted run of :data:`SAFE_STUDY` with :data:`SYN` in ``folder/o``: ``file`` (the
    study file), ``csv`` (results.csv bytes), ``lines`` (the journal's lines, bytes), ``json``
    (results.json's path) and ``n`` (points)."""
    from pathlib import Path

    from mjgait.studies.machinery.files import load_study
    from mjgait.studies.machinery.runner import run_study

    d = Path(folder)
    f = d / "s.toml"
    f.write_text(SAFE_STUDY)
    out = run_study(load_study(f), solver=SYN, out_dir=d / "o", workers=1, progress=False)
    lines = (d / "o" / "points.jsonl").read_bytes().split(b"\n")[:-1]
    return {"file": f, "csv": out.csv_path.read_bytes(), "lines": lines, "json": out.json_path, "n": len(out.records)}
