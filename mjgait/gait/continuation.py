"""Periodic gaits on the branch of the nominal gait: continuation to the requested point.

Every gait is looked for on the branch connected to the nominal gait (crouch 0,
push-off 40 N s, no hip spring): a cold start solves the nominal gait from a
heuristic guess (:func:`mjgait.gait.solve.cold_start`), then :func:`find_gait` continues in
(crouch, push-off, stiffness) to the requested point, so that a poor guess cannot land on another cycle.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mjgait.engines.base import EngineName
from mjgait.engines.contact_rules import check_knee_stop
from mjgait.engines.registry import resolve_engine, unsupported_option
from mjgait.gait.passive import is_passive, passive_start, slope_walk
from mjgait.gait.periodic import PeriodicGait
from mjgait.gait.solve import cold_start, solve_gait
from mjgait.walker.params import GAIT_PARAMS, TORQUE_JOINTS, WalkerParams
from mjgait.walker.results import Status
from mjgait.walker.section import heuristic_guess

__all__ = ["find_gait", "NOMINAL", "CONTINUATION_STEP"]

#: the nominal gait's gait parameters (WalkerParams' defaults), the root of every continuation
NOMINAL: dict[str, float] = {k: getattr(WalkerParams(), k) for k in GAIT_PARAMS}


#: largest first continuation step in (crouch deg, push-off N s, stiffness N m/rad)
CONTINUATION_STEP = np.array([1.0, 4.0, 0.25])
#: halvings of the step when Newton from a neighbour fails and the walk is retried in smaller steps.
#: 1: over the whole paper (analytic, 2 grids and 12 sweeps) 1 of ~130 such retries found a gait,
#: after one halving; with 3 the same points succeed with bit-identical values and the same range
#: edges, and the other ~130 retries took ~40 s of CPU to fail (they now fail in about half the
#: time; 4 failed points end with another failure status)
DIRECT_RETRY_HALVINGS = 1

#: the joint torques' amplitudes and the toe-off knee velocity: zero at the root of every
#: continuation and walked like the gait parameters (in steps of at most DRIVE_STEP N m, N m/rad,
#: N m s/rad or rad/s), but only when they differ between start and target, so a gait without
#: them is found exactly as before
DRIVE_PARAMS = tuple(f"{j}_{s}" for j in TORQUE_JOINTS for s in ("const_Nm", "pulse_Nm", "k_Nm_per_rad",
                                                                  "b_Nms_per_rad")) + ("knee_omega0_rad_s",)
DRIVE_STEP = 0.5

_NOMINAL_CACHE: dict[tuple[str, WalkerParams], np.ndarray] = {}


def _nominal_for(p: WalkerParams) -> dict[str, float]:
    """NOMINAL for the body of ``p``: the push-off scaled as M sqrt(g L) from the default body's
    (dynamic similarity, see WalkerParams.scaled; exactly NOMINAL for the default body)."""
    d = WalkerParams()
    f = (p.total_mass_kg / d.total_mass_kg) * math.sqrt(p.gravity_m_s2 * p.leg_length_m
                                                        / (d.gravity_m_s2 * d.leg_length_m))
    return dict(NOMINAL, pushoff_Ns=NOMINAL["pushoff_Ns"] * f) if f != 1.0 else dict(NOMINAL)


def _gait_key(p: WalkerParams, keys: tuple[str, ...] = GAIT_PARAMS) -> np.ndarray:
    return np.array([getattr(p, k) for k in keys])


#: Newton iterations of the predicted start (guess and Jacobian carried by a branch) before the
#: plain start from the guess with fresh finite differences takes over
FAST_PATH_MAX_ITER = 8
#: the secant predictor extrapolates only along (nearly) the same direction in parameter space
#: (cosine above this) and at most this many times the last step
SECANT_MIN_COSINE, SECANT_MAX_RATIO = 0.999, 2.0


def _secant(v: np.ndarray, jac: np.ndarray | None, a: np.ndarray, b: np.ndarray, prev: tuple | None
            ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The guess ``v`` and its Jacobian ``jac`` (at gait parameters ``a``) extrapolated to ``b``
    along the line from the previous point ``prev`` = (fixed point, params[, Jacobian]); (None,
    ``jac``) where there is no usable previous point."""
    if prev is None or prev[0] is None:
        return None, jac
    d0 = (a - _gait_key(prev[1])) / CONTINUATION_STEP
    d1 = (b - a) / CONTINUATION_STEP
    n0, n1 = float(np.linalg.norm(d0)), float(np.linalg.norm(d1))
    if n0 == 0.0 or n1 == 0.0 or float(d0 @ d1) < SECANT_MIN_COSINE * n0 * n1 or n1 > SECANT_MAX_RATIO * n0:
        return None, jac
    r = n1 / n0
    pj = prev[2] if len(prev) > 2 else None
    if jac is not None and pj is not None:
        jac = np.asarray(jac, dtype=float) + (np.asarray(jac, dtype=float) - np.asarray(pj, dtype=float)) * r
    return v + (v - np.asarray(prev[0], dtype=float)) * r, jac


def find_gait(params: WalkerParams, *, engine: EngineName = "analytic", guess: np.ndarray | None = None,
              guess_params: WalkerParams | None = None, max_halvings: int = 8,
              pushoff_angle_rad: float | None = None, pushoff_duration_s: float = 0.0,
              guess_jacobian: np.ndarray | None = None, guess_prev: tuple | None = None,
              fast_only: bool = False) -> PeriodicGait | None:
    """The periodic gait at ``params`` on the branch connected to the nominal gait (:func:`_find_gait`).

    ``fast_only``: from a neighbour's guess with a predicted start (its Jacobian or the point before it), only
    the fast path: None where it gives no stable gait (the caller decides whether the plain search is worth its
    cost, e.g. a sweep that first locates the edge it may have crossed); without such a start it has no effect.

    A passive straight-leg walker (:func:`mjgait.gait.passive.is_passive`) without a ``guess`` whose gait is
    not found stable that way (near a period doubling the push-off walker's branch may not reach it, or reach
    another gait) is walked up its slope instead, from its gait at half the slope
    (:func:`mjgait.gait.passive.slope_walk`); the other walkers' gaits are :func:`_find_gait`'s."""
    kw = {"engine": engine, "max_halvings": max_halvings, "pushoff_angle_rad": pushoff_angle_rad,
          "pushoff_duration_s": pushoff_duration_s}
    gait = _find_gait(params, guess=guess, guess_params=guess_params, guess_jacobian=guess_jacobian,
                      guess_prev=guess_prev, fast_only=fast_only, **kw)
    if gait is None or guess is not None or not is_passive(params) or (gait.periodic and gait.stable):
        return gait
    t0 = time.perf_counter()
    half = _find_gait(params.replace(slope_deg=0.5 * params.slope_deg), **kw)
    if not (half.periodic and half.stable):
        return gait
    eng = resolve_engine(engine)
    walked = slope_walk(params, half, lambda q, v: solve_gait(q, v, engine=eng))
    if walked is None or not walked.periodic:
        return gait
    walked.solve_time_s = gait.solve_time_s + half.solve_time_s + time.perf_counter() - t0
    return walked


def _find_gait(params: WalkerParams, *, engine: EngineName = "analytic", guess: np.ndarray | None = None,
               guess_params: WalkerParams | None = None, max_halvings: int = 8,
               pushoff_angle_rad: float | None = None, pushoff_duration_s: float = 0.0,
               guess_jacobian: np.ndarray | None = None, guess_prev: tuple | None = None,
               fast_only: bool = False) -> PeriodicGait | None:
    """The periodic gait at ``params`` on the branch connected to the nominal gait (``fast_only``: see
    :func:`find_gait`).

    With ``guess`` (a fixed point at ``guess_params``, a neighbour in a sweep) the
    continuation starts there; otherwise it starts at the nominal gait of the same
    body parameters (solved cold once and cached). The path from the start to
    ``params`` in (crouch, push-off, stiffness) is walked in steps that halve on
    failure. The result is the final Newton solve at ``params`` with Floquet
    multipliers and measures. ``pushoff_angle_rad`` fixes the push-off direction in
    space (from the vertical, + forward) instead of pointing it at the hip; the
    continuation then starts from ``guess``, or from the nominal gait with the usual
    direction. ``pushoff_duration_s`` > 0 (an engine that supports the step option, MuJoCo):
    the push-off as a constant force over that time (:mod:`mjgait.engines.mujoco.perturb`).
    An engine seeded by another (``capabilities.seeded_by``: MuJoCo by the analytic engine)
    starts from that engine's gait at ``params`` (with the impulse), or, where that fails,
    from its own nominal gait, itself solved from the seeding engine's.

    A neighbour's ``guess_jacobian`` (its dS/dv) is Newton's first Jacobian estimate
    (no finite differences), and ``guess_prev`` (the fixed point, parameters and, optionally,
    Jacobian of the point before it on the same path) extrapolates the guess and its Jacobian
    linearly to ``params`` (secant predictor); where Newton from the extrapolated guess fails,
    it is retried from ``guess`` itself.
    """
    if not isinstance(params, WalkerParams):
        raise TypeError(f"find_gait needs a WalkerParams, got {type(params).__name__} "
                        "(e.g. find_gait(WalkerParams(crouch_deg=22.5)))")
    if pushoff_angle_rad is not None and not math.isfinite(pushoff_angle_rad):
        raise ValueError(f"pushoff_angle_rad must be a finite number (rad), got {pushoff_angle_rad!r}")
    t0 = time.perf_counter()
    eng = resolve_engine(engine)
    caps = eng.capabilities
    opts = {} if pushoff_angle_rad is None else {"pushoff_angle_rad": float(pushoff_angle_rad)}
    for name, x in (("pushoff_angle_rad", pushoff_angle_rad is not None), ("pushoff_duration_s", pushoff_duration_s)):
        if x and not caps.supports(name):
            raise ValueError(unsupported_option(name))
    check_knee_stop(params.knee_stop, caps.knee_stop_rules, f"the {eng.name} engine")
    if pushoff_duration_s:
        opts["pushoff_duration_s"] = float(pushoff_duration_s)
    seed = caps.seeded_by
    if guess is None and seed is not None:
        # start from the seeding engine's gait at the same parameters, with its Jacobian as
        # Newton's first estimate; only if that fails, continue in this engine
        ga = find_gait(params, engine=seed, max_halvings=max_halvings, pushoff_angle_rad=pushoff_angle_rad)
        if ga.fixed_point is not None:
            gait = solve_gait(params, ga.fixed_point, engine=eng, step_options=opts, jacobian=ga.jacobian)
            if gait.periodic:
                gait.solve_time_s = time.perf_counter() - t0
                return gait
    if guess is None and is_passive(params):
        # a passive straight-leg walker: from its small-angle estimate, iterated onto the stable gait
        # (mjgait.gait.passive); where that fails, from the push-off walker's branch as any walker
        start = passive_start(params, eng)
        if start is not None:
            gait = solve_gait(params, start, engine=eng, step_options=opts)
            if gait.periodic:
                gait.solve_time_s = time.perf_counter() - t0
                return gait
    if guess is None and params.trailing_knee_at_heel_strike != "locked":
        # a trailing knee released at heel strike: from the same walker's gait with the knee locked
        # through the collision (a discrete switch, no path: Newton straight from its fixed point)
        locked = find_gait(params.replace(trailing_knee_at_heel_strike="locked"), engine=engine,
                           max_halvings=max_halvings, pushoff_angle_rad=pushoff_angle_rad)
        if locked.fixed_point is not None:
            gait = solve_gait(params, locked.fixed_point, engine=eng, step_options=opts)
            if gait.periodic:
                gait.solve_time_s = time.perf_counter() - t0
                return gait
    if guess is None:
        base = params.replace(**_nominal_for(params), **{k: 0.0 for k in DRIVE_PARAMS})
        key = (eng.name, base)
        if key not in _NOMINAL_CACHE:
            if seed is not None:
                g = find_gait(base, engine=seed)
                start = g.fixed_point if g.fixed_point is not None else heuristic_guess(base)
                nom = solve_gait(base, start, engine=eng, with_floquet=False, record=False)
            else:
                nom = cold_start(base, engine=eng)
            if nom.fixed_point is None:
                nom.solve_time_s = time.perf_counter() - t0
                nom.reason = "nominal gait not found: " + nom.reason
                return nom
            _NOMINAL_CACHE[key] = nom.fixed_point
        guess, guess_params = _NOMINAL_CACHE[key], base
    elif guess_params is None:
        guess_params = params
    keys = GAIT_PARAMS + tuple(k for k in DRIVE_PARAMS if getattr(guess_params, k) != getattr(params, k))
    step_max = np.concatenate([CONTINUATION_STEP, np.full(len(keys) - len(GAIT_PARAMS), DRIVE_STEP)])
    a = _gait_key(guess_params, keys)
    b = _gait_key(params, keys)
    v = np.asarray(guess, dtype=float)
    # walk from a to b: the first step is at most CONTINUATION_STEP in each gait
    # parameter; steps grow by 1.5 on success and halve on failure; each new
    # guess is extrapolated linearly from the last two solved points (secant predictor).
    # The corrector takes full Newton steps only (no line search): from a prediction whose full step
    # does not lower the residual, the step halves instead. Near an edge a backtracking corrector
    # spent up to 11 maps an iteration on steps of 1/1024 and failed all the same (about 40 maps a
    # failure, 2 s of MuJoCo each); a walk whose correctors all took full steps is the same bit for bit.
    span = float(np.max(np.abs(b - a) / step_max))
    if span <= 1.0:
        # a neighbour: Newton straight from it; only if that finds no fixed point,
        # walk there in smaller steps (at most DIRECT_RETRY_HALVINGS of them)
        gait = None
        pred, pred_jac = _secant(v, guess_jacobian, a, b, guess_prev)
        if pred is not None or pred_jac is not None:
            # the fast path: from a predicted guess and Jacobian, Newton must contract at every
            # iteration (strict) to a stable gait; anything else (a start outside the contraction
            # region, which could reach another cycle, or an unstable or failed gait) is
            # decided by the plain path below, exactly as without the prediction
            gait = solve_gait(params, v if pred is None else pred, engine=eng, step_options=opts,
                              jacobian=pred_jac, max_iter=FAST_PATH_MAX_ITER, strict=True)
            if gait.status != Status.OK:
                if fast_only:
                    return None
                gait = None
        if gait is None:
            gait = solve_gait(params, v, engine=eng, step_options=opts)
        if gait.fixed_point is not None or span == 0.0:
            gait.solve_time_s = time.perf_counter() - t0
            return gait
        ds, max_halvings = 0.5, min(max_halvings, DIRECT_RETRY_HALVINGS)
    else:
        ds = 1.0 / span
    s, s_prev, v_prev = 0.0, None, None
    halvings = 0
    while s < 1.0:
        s_try = min(1.0, s + ds)
        x = a + s_try * (b - a)
        p_try = params.replace(**{k: float(xk) for k, xk in zip(keys, x, strict=True)})
        pred = v if v_prev is None else v + (v - v_prev) * (s_try - s) / (s - s_prev)
        g = solve_gait(p_try, pred, engine=eng, with_floquet=False, record=False, step_options=opts,
                       line_search=False)
        if g.fixed_point is not None:
            s_prev, v_prev = s, v
            v, s = g.fixed_point, s_try
            ds = min(1.0, ds * 1.5, 4.0 / max(span, 1.0))
        else:
            halvings += 1
            ds *= 0.5
            if halvings > max_halvings:
                break
    if v_prev is not None and s < 1.0:
        v = v + (v - v_prev) * (1.0 - s) / (s - s_prev)
    gait = solve_gait(params, v, engine=eng, step_options=opts)
    if s < 1.0 and not gait.periodic:
        a_reached = a + s * (b - a)
        gait.reason = (f"continuation stalled at crouch {a_reached[0]:.3f} deg, push-off {a_reached[1]:.3f} N s, "
                       f"stiffness {a_reached[2]:.4f} N m/rad; {gait.reason}")
    gait.solve_time_s = time.perf_counter() - t0
    return gait
