"""Outcome measures of the paper from one step's dense trajectory (any engine).

A periodic gait is one step repeated with the legs swapped, so one step holds a
whole gait cycle of one leg: its stance (0-50 % of the cycle) is the step's
stance leg, its swing (50-100 %) the step's swing leg. 0 % is the leg's heel
strike (IC), 50 % its toe-off (TO).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjgait.walker.geometry import model_arrays, sole_lowest_heights
from mjgait.walker.results import StepResult

__all__ = ["compute_measures", "cycle_angles", "swing_clearance", "swing_pct", "window_minimum"]

#: the part of the gait cycle over which foot clearance is taken (paper: mid-swing)
CLEARANCE_WINDOW_PCT = (60.0, 90.0)


def swing_pct(step: StepResult, t: np.ndarray | float) -> np.ndarray | float:
    """Gait-cycle % of the swing leg at step time(s) ``t`` (50 at the step's start)."""
    return 50.0 + 50.0 * np.asarray(t) / step.step_time_s


def swing_clearance(step: StepResult) -> tuple[np.ndarray, np.ndarray]:
    """Height (m) of the swing foot's lowest sole point at each trajectory sample, and the % cycle."""
    m = model_arrays(step.params)
    h = sole_lowest_heights(np.ascontiguousarray(step.q, dtype=float), m.pa, m.pb, m.scalars, 1)
    return swing_pct(step, step.t), h


def window_minimum(x: np.ndarray, y: np.ndarray, lo: float, hi: float) -> float:
    """The minimum of the sampled curve y(x) over lo <= x <= hi, refined between samples.

    Where the smallest sample in the window has a neighbour inside it on each side, the parabola
    through the three samples gives the minimum (its vertex, when it lies between the outer two:
    an error of third order in the spacing, so the value does not depend on where the samples
    fall); at the window's edge, or for a kink (vertex outside), the smallest sample itself.
    NaN for an empty window."""
    idx = np.flatnonzero((x >= lo) & (x <= hi))
    if idx.size == 0:
        return float("nan")
    i = int(idx[np.argmin(y[idx])])
    best = float(y[i])
    if i - 1 in idx and i + 1 in idx:
        x0, x1, x2 = float(x[i - 1]), float(x[i]), float(x[i + 1])
        y0, y1, y2 = float(y[i - 1]), best, float(y[i + 1])
        if x0 < x1 < x2:
            # Newton form p(x) = y0 + d01 (x - x0) + a (x - x0)(x - x1); a > 0: a minimum at xv
            d01, d12 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
            a = (d12 - d01) / (x2 - x0)
            if a > 0.0:
                xv = 0.5 * (x0 + x1) - d01 / (2.0 * a)
                if x0 < xv < x2 and lo <= xv <= hi:
                    best = min(best, y0 + d01 * (xv - x0) + a * (xv - x0) * (xv - x1))
    return best


def compute_measures(step: StepResult) -> dict[str, Any]:
    """The outcome measures (README, "The model"; SI units as in the key names) of one periodic step."""
    if not step.ok or step.t.size == 0:
        raise ValueError("measures need a successful step with a recorded trajectory")
    p = step.params
    T = step.step_time_s
    knee = step.q[:, 4] - step.q[:, 5]
    i_pk = int(np.argmax(knee))
    pkfs = math.degrees(float(knee[i_pk]))
    pct, h = swing_clearance(step)
    lo, hi = CLEARANCE_WINDOW_PCT
    clearance = window_minimum(pct, h, lo, hi)
    out: dict[str, Any] = {
        "speed_m_s": step.step_length_m / T,
        "step_frequency_steps_s": 1.0 / T,
        "step_length_m": step.step_length_m,
        "peak_knee_flexion_deg": pkfs,
        "delta_kfs_deg": pkfs - p.crouch_deg,
        "peak_knee_flexion_pct": float(swing_pct(step, step.t[i_pk])),
        "knee_strike_pct": (float(swing_pct(step, step.t_knee_strike_s))
                            if step.t_knee_strike_s is not None else float("nan")),
        "foot_clearance_mm": 1e3 * clearance,
        # Froude-normalised (leg length L = hip to floor, straight leg): v / sqrt(g L), step / L
        "speed_froude": step.step_length_m / T / math.sqrt(p.gravity_m_s2 * p.leg_length_m),
        "step_length_per_leg": step.step_length_m / p.leg_length_m,
        "energy_J": {k: float(v) for k, v in step.energy_J.items()},
        "knee_locked_by_impact": bool(step.knee_locked_by_impact),
    }
    return out


def cycle_angles(step: StepResult, n: int = 101) -> dict[str, np.ndarray]:
    """One leg's thigh, shank and knee angles (deg) over 0-100 % of the gait cycle.

    Returns a dict with ``pct`` (n,), ``thigh_deg``, ``shank_deg``, ``knee_deg``
    (flexion positive) and ``hip_deg`` (the thigh angle, which is the clinical hip
    angle for this walker's upright point-mass trunk), each (n,).
    """
    T = step.step_time_s
    pct = np.linspace(0.0, 100.0, n)
    t = step.t
    order = np.argsort(t, kind="stable")
    t = t[order]
    q = step.q[order]
    thigh = np.empty(n)
    shank = np.empty(n)
    stance = pct <= 50.0
    ts = pct[stance] / 50.0 * T
    tw = (pct[~stance] - 50.0) / 50.0 * T
    thigh[stance] = np.interp(ts, t, q[:, 2])
    shank[stance] = np.interp(ts, t, q[:, 3])
    thigh[~stance] = np.interp(tw, t, q[:, 4])
    shank[~stance] = np.interp(tw, t, q[:, 5])
    thigh_deg = np.degrees(thigh)
    shank_deg = np.degrees(shank)
    return {"pct": pct, "thigh_deg": thigh_deg, "shank_deg": shank_deg, "knee_deg": thigh_deg - shank_deg,
            "hip_deg": thigh_deg.copy()}
