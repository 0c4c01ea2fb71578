"""How the MuJoCo gait converges to the exact (analytic) one as the timestep shrinks.

:func:`dt_convergence` solves one gait in the analytic engine and, at each MuJoCo timestep asked for, the
MuJoCo one-step error at the analytic fixed point and the MuJoCo gait solved from there, and returns their
differences (with the default contact settings the difference tends to a residual as dt -> 0; with
``contacts="convergent"`` to zero). :func:`extrapolated_residual` turns the two smallest timesteps into
the dt -> 0 value of a difference (Richardson, first order: MuJoCo's semi-implicit Euler and event
localisation are first order in dt). docs/model.md ("MuJoCo's soft constraints") shows the table and
what makes the residual.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mjgait.walker.params import WalkerParams

__all__ = ["TIMESTEPS_S", "dt_convergence", "extrapolated_residual"]

#: the timesteps of the convergence table (s): today's default and three halvings
TIMESTEPS_S = (1e-4, 5e-5, 2.5e-5, 1.25e-5)


def dt_convergence(params: WalkerParams, timesteps_s: Sequence[float] = TIMESTEPS_S, *,
                   contacts: str = "default") -> list[dict[str, Any]]:
    """One row per timestep: ``dt_s``, ``step_error`` (the largest |component| of S_mujoco(v*) - v* at the
    analytic fixed point v*, rad and rad/s), ``fixed_point_diff`` (largest |v*_mujoco - v*|),
    ``delta_kfs_diff_deg`` (MuJoCo - analytic), ``speed_diff_rel`` (MuJoCo / analytic - 1),
    ``floquet_max`` (MuJoCo's) and ``status`` (MuJoCo's gait). Each timestep compiles its own model, with the
    contact settings ``contacts`` (:data:`mjgait.engines.mujoco.model.CONTACTS`)."""
    from mjgait.engines.mujoco.engine import MujocoEngine
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.solve import solve_gait

    ga = find_gait(params, engine="analytic")
    if not ga.periodic:
        raise ValueError(f"no analytic gait at {params!r}: {ga.reason}")
    va = ga.fixed_point
    rows = []
    for dt in timesteps_s:
        eng = MujocoEngine(timestep_s=float(dt), contacts=contacts)
        r = eng.step(va, params, record=False)
        d = np.full(3, np.nan) if r.v_end is None else r.v_end - va
        gm = solve_gait(params, va, engine=eng, jacobian=ga.jacobian)
        rows.append({
            "dt_s": float(dt), "step_error": float(np.max(np.abs(d))),
            "fixed_point_diff": float(np.max(np.abs(gm.fixed_point - va))) if gm.periodic else float("nan"),
            "delta_kfs_diff_deg": float(gm.measures["delta_kfs_deg"] - ga.measures["delta_kfs_deg"]),
            "speed_diff_rel": float(gm.measures["speed_m_s"] / ga.measures["speed_m_s"] - 1.0),
            "floquet_max": float(np.max(np.abs(gm.floquet))) if gm.floquet is not None else float("nan"),
            "status": gm.status,
        })
    return rows


def extrapolated_residual(rows: list[dict[str, Any]], key: str = "delta_kfs_diff_deg") -> float:
    """The dt -> 0 value of ``key`` from the rows of the two smallest timesteps (first-order Richardson:
    ``x0 = (h1 x2 - h2 x1) / (h1 - h2)`` for values x1, x2 at timesteps h1 > h2)."""
    if len(rows) < 2:
        raise ValueError("extrapolated_residual needs rows at two timesteps at least")
    a, b = sorted(rows, key=lambda r: r["dt_s"], reverse=True)[-2:]
    h1, h2 = a["dt_s"], b["dt_s"]
    return float((h1 * b[key] - h2 * a[key]) / (h1 - h2))
