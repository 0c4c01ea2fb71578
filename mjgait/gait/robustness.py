"""Robustness of a periodic gait: the gait sensitivity norm and the largest floor step survived.

* :func:`gait_sensitivity_norm`: the gait sensitivity norm of Hobbelen and Wisse for a floor-height
  step, from walks over a small step and the gait's Floquet Jacobian;
* :func:`largest_floor_step`: the largest step down (or up) survived for a number of steps, by
  bisection of walks (:func:`mjgait.gait.walking.walk`).

Both work with either engine; the walk studies (:mod:`mjgait.studies.experiments.walks`) run them
over crouch.
"""

from __future__ import annotations

import math

from mjgait.walker.params import WalkerParams

__all__ = ["largest_floor_step", "gait_sensitivity_norm"]


def _survives(p: WalkerParams, engine: str, gait, h_m: float, steps: int) -> bool:
    from mjgait.gait.walking import walk

    return not walk(p, engine=engine, steps=steps, gait=gait, floor_step_m=h_m).fell


def largest_floor_step(p: WalkerParams, engine: str, *, down: bool = True, gait=None, steps: int = 20,
                       tol_m: float = 5e-4, max_m: float = 0.04) -> float:
    """The largest floor step (m; down, or up) survived for ``steps`` steps, by bisection
    to ``tol_m`` within [0, max_m] (max_m when even that is survived; NaN without a gait)."""
    from mjgait.gait.continuation import find_gait

    g = gait if gait is not None else find_gait(p, engine=engine)
    if not g.periodic:
        return math.nan
    sign = 1.0 if down else -1.0
    if _survives(p, engine, g, sign * max_m, steps):
        return max_m
    lo, hi = 0.0, max_m
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        if _survives(p, engine, g, sign * mid, steps):
            lo = mid
        else:
            hi = mid
    return lo


def gait_sensitivity_norm(gait, engine: str, *, h_m: float = 5e-4, eps: float = 1e-6,
                          max_steps: int = 500) -> dict:
    """The gait sensitivity norm of Hobbelen and Wisse for a unit floor-height step (1 m down).

    Indicators: step time (s) and step length (m) of each step. Linearised: the step onto
    the new floor and the one after it (whose trailing foot starts off the new floor) by
    central differences of the walk over ±``h_m``; every later step by the Floquet Jacobian
    ``A`` of the gait (``gait.jacobian``) and the indicators' sensitivity ``C`` (2, 3) to the
    section state (central differences, ``eps``):
    ``x_2 = dx_2/dh``, ``x_{k+1} = A x_k``, ``g_k = C x_k``; GSN = sqrt(Σ_k |g_k|²).
    Returns ``gsn`` (s/m and m/m together, unscaled as in the paper), ``gsn_direct`` (the
    first two steps alone) and ``floquet_max``.
    """
    import numpy as np

    from mjgait.engines.registry import resolve_engine
    from mjgait.gait.walking import walk

    eng = resolve_engine(engine)
    p = gait.params
    v0 = np.asarray(gait.fixed_point, dtype=float)

    def ind(r) -> np.ndarray:
        return np.array([r.step_time_s, r.step_length_m])

    C = np.zeros((2, 3))
    for j in range(3):
        dv = np.zeros(3)
        dv[j] = eps
        C[:, j] = (ind(eng.step(v0 + dv, p, record=False)) - ind(eng.step(v0 - dv, p, record=False))) / (2 * eps)
    ws = [walk(p, engine=engine, steps=2, gait=gait, floor_step_m=s * h_m) for s in (1.0, -1.0)]
    if any(w.fell for w in ws):
        return {"gsn": math.nan, "gsn_direct": math.nan, "floquet_max": math.nan}
    g0 = (ind(ws[0].steps[0]) - ind(ws[1].steps[0])) / (2 * h_m)
    g1 = (ind(ws[0].steps[1]) - ind(ws[1].steps[1])) / (2 * h_m)
    x = (ws[0].steps[1].v_end - ws[1].steps[1].v_end) / (2 * h_m)
    A = np.asarray(gait.jacobian, dtype=float)
    direct = float(g0 @ g0 + g1 @ g1)
    total = direct
    for _ in range(max_steps):
        g = C @ x
        total += float(g @ g)
        x = A @ x
        if float(np.linalg.norm(x)) < 1e-12:
            break
    return {"gsn": math.sqrt(total), "gsn_direct": math.sqrt(direct),
            "floquet_max": float(np.max(np.abs(np.linalg.eigvals(A))))}
