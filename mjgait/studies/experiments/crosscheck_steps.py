"""The cross-check's judgement of the step map itself: the MuJoCo one-step error at the analytic fixed point.

Two engines whose step maps ``S_a`` and ``S_m`` differ by a small ``d(v) = S_m(v) - S_a(v)`` have fixed
points that differ, to first order, by ``(I - J)^-1 d`` (``J`` the Jacobian of the step map at the fixed
point). Along the dominant Floquet direction that is ``d / (1 - λ)``: near a stability edge (λ → 1) the same
small ``d`` moves the fixed point by much more. The fixed-point differences of
:mod:`~mjgait.studies.experiments.crosscheck` therefore mix two things, how far the MuJoCo map is from the
exact one and how much the dynamics amplify it; this module measures the first alone.

Per compared point, :func:`add_step_errors` runs the MuJoCo step map once from the analytic fixed point
``v*`` (the section state is the same in both engines, :mod:`mjgait.walker.section`, so no conversion is
needed beyond the one each engine's ``step`` makes) and records:

* ``step_error`` = max over the section components of ``|S_m(v*) - v*|`` (rad and rad/s), and the components
  ``step_error.<name>``;
* ``amplification`` = ``1 / (1 - |λ|)`` with ``λ`` the analytic gait's largest Floquet multiplier;
* ``fixed_point_diff`` = max ``|v*_m - v*_a|`` (from the studies' rows) and ``predicted_fixed_point_diff`` =
  ``amplification * step_error`` (the first-order estimate along the dominant direction);
* ``step_pass``: ``step_error <= STEP_LIMIT``; ``verdict``: ``within`` (fixed-point limits and step limit
  met), ``amplified`` (a fixed-point limit is exceeded but the step error is within its limit: the
  difference is the dynamics' amplification of an agreeing step map), ``step error`` (the step map itself
  is outside its limit).

:data:`STEP_LIMIT` was set from the interior of the crouch, push-off and hip sweeps (docs/crosscheck.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjgait.walker.params import WalkerParams
from mjgait.walker.results import SECTION_NAMES

__all__ = ["STEP_LIMIT", "point_params", "add_step_errors", "step_error_table"]

#: the largest |S_mujoco(v*) - v*| component (rad, rad/s) a point may have: twice the largest one in the
#: interior of the three sweeps at the default timestep and contact settings (1.5e-3 at 100 N s;
#: docs/crosscheck.md)
STEP_LIMIT = 3e-3

_PARAMS = ("crouch_deg", "pushoff_Ns", "hip_k_Nm_per_rad")


def point_params(study: Any, rec: dict[str, Any]) -> WalkerParams:
    """The walker parameters of a compared point: the study's ``[base]`` with the point's varied values."""
    return WalkerParams(**{**dict(getattr(study, "base", {}) or {}), **{p: float(rec[p]) for p in _PARAMS}})


def _fixed_point(row: dict[str, Any]) -> np.ndarray | None:
    try:
        v = np.array([float(row[f"fixed_point.{n}"]) for n in SECTION_NAMES])
    except (KeyError, TypeError, ValueError):
        return None
    return v if np.all(np.isfinite(v)) else None


def _floquet_max(r: dict[str, Any]) -> float:
    """The largest |Floquet multiplier| of a row (``floquet_abs`` a list, or the CSV's ``floquet_abs_1..3``)."""
    raw = r.get("floquet_abs")
    if not isinstance(raw, (list, tuple)):
        raw = [r.get(f"floquet_abs_{i}") for i in (1, 2, 3)]
    vals = [float(v) for v in raw if v not in (None, "") and not math.isnan(float(v))]
    return max(vals) if vals else math.nan


def _pt(r: dict[str, Any]) -> str:
    return f"crouch {r['crouch_deg']:g}°, push-off {r['pushoff_Ns']:g} N s, k {r['hip_k_Nm_per_rad']:g} N m/rad"


def _key(r: dict[str, Any]) -> tuple[float, ...]:
    return tuple(round(float(r[p]), 9) for p in _PARAMS)


def add_step_errors(points: list[dict[str, Any]], rows_a: list[dict[str, Any]], rows_m: list[dict[str, Any]],
                    study: Any, engine: Any = None) -> None:
    """Add the step-error fields (module docstring) to each record of ``points`` (from
    :func:`~mjgait.studies.experiments.crosscheck.compare_rows` on ``rows_a``/``rows_m`` of ``study``), in place.
    ``engine``: the MuJoCo engine (default a new :class:`~mjgait.engines.mujoco.engine.MujocoEngine`). A point
    without an analytic fixed point, with a push-off direction other than toward the hip, or whose MuJoCo step
    fails gets NaN values and ``step_pass`` False."""
    if engine is None:
        from mjgait.engines.mujoco.engine import MujocoEngine
        engine = MujocoEngine()
    by_a = {_key(r): r for r in rows_a}
    by_m = {_key(r): r for r in rows_m}
    for rec in points:
        ra, rm = by_a.get(_key(rec)), by_m.get(_key(rec))
        va = _fixed_point(ra) if ra is not None else None
        vm = _fixed_point(rm) if rm is not None else None
        lam = _floquet_max(ra) if ra is not None else math.nan
        amp = 1.0 / (1.0 - lam) if lam < 1.0 else math.inf
        d = np.full(len(SECTION_NAMES), math.nan)
        if va is not None and getattr(study, "pushoff_direction", "hip") == "hip":
            res = engine.step(va, point_params(study, rec), record=False)
            if res.v_end is not None:
                d = np.asarray(res.v_end, dtype=float) - va
        err = float(np.max(np.abs(d)))
        rec["step_error"] = err
        for n, x in zip(SECTION_NAMES, d, strict=True):
            rec[f"step_error.{n}"] = float(x)
        rec["amplification"] = amp if not math.isnan(lam) else math.nan
        rec["fixed_point_diff"] = float(np.max(np.abs(vm - va))) if va is not None and vm is not None else math.nan
        rec["predicted_fixed_point_diff"] = rec["amplification"] * err
        rec["step_pass"] = bool(err <= STEP_LIMIT)  # NaN compares False
        rec["verdict"] = ("within" if rec["pass"] and rec["step_pass"] else
                          "amplified" if rec["step_pass"] else "step error")


def step_error_table(points: list[dict[str, Any]]) -> str:
    """Markdown: per study, the worst step error (where, with its amplification and fixed-point difference)
    against :data:`STEP_LIMIT`, and how many points are ``amplified`` (outside a fixed-point limit, inside the
    step limit); then every point outside a fixed-point limit with its numbers and verdict."""
    pts = [p for p in points if "step_error" in p]
    md = ["| study | common points | worst one-step error | at | 1/(1 − λ) there | fixed-point diff there | "
          "limit | outside | amplified |", "|---|---|---|---|---|---|---|---|---|"]
    for st in dict.fromkeys(p["study"] for p in pts):
        sp = [p for p in pts if p["study"] == st]
        valid = [p for p in sp if not math.isnan(p["step_error"])]
        if not valid:
            continue
        w = max(valid, key=lambda p: p["step_error"])
        md.append(f"| {st} | {len(sp)} | {w['step_error']:.3g} | {_pt(w)} | {w['amplification']:.3g} | "
                  f"{w['fixed_point_diff']:.3g} | {STEP_LIMIT:g} | {sum(not p['step_pass'] for p in sp)} | "
                  f"{sum(p['verdict'] == 'amplified' for p in sp)} |")
    out = [p for p in pts if not p["pass"]]
    if out:
        md += ["", "| study | point | λ (analytic) | 1/(1 − λ) | one-step error | predicted fixed-point diff | "
               "fixed-point diff | ΔKFS diff | verdict |", "|---|---|---|---|---|---|---|---|---|"]
        for p in out:
            lam = 1.0 - 1.0 / p["amplification"] if p["amplification"] else math.nan
            md.append(f"| {p['study']} | {_pt(p)} | {lam:.4f} | {p['amplification']:.3g} | {p['step_error']:.3g} | "
                      f"{p['predicted_fixed_point_diff']:.3g} | {p['fixed_point_diff']:.3g} | "
                      f"{p['delta_kfs_deg.diff']:+.4f}° | {p['verdict']} |")
    return "\n".join(md) + "\n"
