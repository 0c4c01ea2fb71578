"""A start for the passive straight-leg walkers' gaits (the simplest walker and its kin) on a slope.

The push-off walker's branch, continued to a push-off of 0, reaches the simplest walker's unstable
short-period gait, not its stable one. The stable gait is found instead from the small-angle
estimate of a walker whose legs carry little mass: each step the heel strike removes a fraction of
about (2 theta)^2 of the kinetic energy ~ theta^2 / 2 (per unit M g l), while the slope gives
2 theta gamma, so theta^3 ~ gamma and theta = gamma^(1/3) at the section; the stance leg, an
inverted pendulum over a step of about half the swing leg's pendulum period, leaves the section
with d theta/dt = -theta sqrt(g/l), and the massless swing leg takes cos(2 theta) of it at heel
strike. The stable gait attracts, so the step map is iterated from there onto it before Newton.
"""

from __future__ import annotations

import math

import numpy as np

from mjgait.engines.base import Engine
from mjgait.walker.params import WalkerParams

__all__ = ["is_passive", "passive_guess", "passive_start", "slope_walk", "walking_limit", "SLOPE_STEP_DEG"]

#: steps of the step map from the estimate before Newton: the simplest walker's slowest multiplier
#: (|lambda| about 0.6 at small slopes) shrinks a start's error by 1e-13 in 60 steps
PASSIVE_STEPS = 60


def is_passive(p: WalkerParams) -> bool:
    """A straight-leg walker without push-off on a downhill slope (the slope supplies the energy)."""
    return bool(p.straight_leg) and p.pushoff_Ns == 0.0 and p.slope_deg > 0.0


def passive_guess(p: WalkerParams) -> np.ndarray:
    """The section state (stance shank angle, its rate, the swing thigh's rate) of the small-angle estimate."""
    th = math.radians(p.slope_deg) ** (1.0 / 3.0)
    w = -th * math.sqrt(p.gravity_m_s2 / p.leg_length_m)
    return np.array([th, w, w * math.cos(2.0 * th)])


def passive_start(p: WalkerParams, engine: Engine, steps: int = PASSIVE_STEPS) -> np.ndarray | None:
    """The state after ``steps`` steps of the step map from :func:`passive_guess`, or None where a step fails
    (the estimate lies outside the stable gait's basin: a walker with heavy legs, or a slope near the edge)."""
    v = passive_guess(p)
    for _ in range(steps):
        try:
            v = engine.step(v, p, record=False).v_end
        except (ValueError, ArithmeticError):
            return None
        if v is None or not np.all(np.isfinite(v)):
            return None
    return np.asarray(v, dtype=float)


def walking_limit(p: WalkerParams, v: np.ndarray, slopes_rad: np.ndarray, engine: Engine, *, steps: int = 300,
                  tail: int = 100) -> dict:
    """Walk the passive walker ``p`` down a slowly steepening ramp: ``steps`` steps at each slope of
    ``slopes_rad`` (increasing), the state carried from the slope before, from ``v`` (a gait at the first
    slope or below). Where the period doublings' branches go unstable the walker may still walk (a period-4,
    ..., chaotic motion that no branch followed here describes); where a step fails it has fallen. Returns
    ``walked`` (the last slope, rad, where all the steps were taken; None if none), ``fell`` (the first slope
    where a step failed, or None), ``why`` (that step's status), ``distinct`` (per slope walked: the number of
    distinct stance angles, to 1e-6 rad, in the last ``tail`` steps: 1 a period-one gait, 2 a limp, ...) and
    ``v`` (the last state reached: a later call carries the walk on from it, with other ``steps``)."""
    out: dict = {"walked": None, "fell": None, "why": "", "distinct": [], "v": None}
    v = np.asarray(v, dtype=float)
    for gam in slopes_rad:
        q = p.replace(slope_deg=math.degrees(float(gam)))
        seen = set()
        for n in range(steps):
            r = engine.step(v, q, record=False)
            if r.v_end is None:
                out.update(fell=float(gam), why=str(r.status), v=v, steps_at_fall=n)
                return out
            v = r.v_end
            if n >= steps - tail:
                seen.add(round(float(v[0]), 6))
        out["walked"] = float(gam)
        out["distinct"].append((float(gam), len(seen)))
    out["v"] = v
    return out


#: the largest slope step (deg) of :func:`slope_walk`: the slope sweeps' step, at which every compass point
#: converges from its neighbour
SLOPE_STEP_DEG = 0.25


def slope_walk(p: WalkerParams, start, solve) -> object | None:
    """The gait at ``p`` continued in slope from ``start`` (a periodic gait of the same walker at another
    slope): equal steps of at most :data:`SLOPE_STEP_DEG`, each Newton solve ``solve(params, guess)`` from
    the previous fixed point extrapolated linearly (secant), retried once from the fixed point itself.
    Returns the last solve's gait, or None where a step finds no fixed point."""
    s0, s1 = float(start.params.slope_deg), float(p.slope_deg)
    n = max(1, math.ceil(abs(s1 - s0) / SLOPE_STEP_DEG - 1e-9))
    v, v_prev, g = np.asarray(start.fixed_point, dtype=float), None, start
    for i in range(1, n + 1):
        q = p.replace(slope_deg=s0 + (s1 - s0) * i / n) if i < n else p
        g = solve(q, v if v_prev is None else 2.0 * v - v_prev)
        if not g.periodic and v_prev is not None:
            g = solve(q, v)
        if not g.periodic:
            return None
        v_prev, v = v, np.asarray(g.fixed_point, dtype=float)
    return g
