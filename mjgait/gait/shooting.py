"""Periodic gaits of any engine: Newton shooting on the step map, Floquet multipliers, continuation.

The step map ``S`` takes the reduced section state ``v`` (3,) just after a heel
strike to the one just after the next heel strike, legs swapped (see
mjgait.results). A periodic gait is a fixed point ``S(v*) = v*``; it is stable when
all eigenvalues of ``dS/dv`` at ``v*`` (the Floquet multipliers) lie inside the
unit circle. The reduced section already removes the directions that the impacts
fix (knee velocities, the double-support geometry), so all 3 multipliers are
non-trivial.

Every gait is looked for on the branch connected to the nominal gait (crouch 0,
push-off 40 N s, no hip spring): a cold start solves the nominal gait from a
heuristic guess, then :func:`find_gait` continues in (crouch, push-off, stiffness)
to the requested point, so that a poor guess cannot land on another cycle.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np

from mjgait.engines.base import Engine, EngineName
from mjgait.engines.registry import resolve_engine
from mjgait.gait.newton import Evaluation, NewtonResult, newton
from mjgait.gait.periodic import PeriodicGait
from mjgait.params import GAIT_PARAMS, TORQUE_JOINTS, WalkerParams
from mjgait.walker.results import Status, StepResult
from mjgait.walker.section import heuristic_guess

__all__ = ["newton_fixed_point", "floquet", "FLOQUET_SMOOTH_TOL", "find_gait", "solve_gait", "cold_start", "NOMINAL"]

#: the nominal gait's gait parameters (WalkerParams' defaults), the root of every continuation
NOMINAL: dict[str, float] = {k: getattr(WalkerParams(), k) for k in GAIT_PARAMS}


# --- Newton shooting ------------------------------------------------------------------

def _section_residual(step: Callable[[np.ndarray], StepResult]) -> Callable[[np.ndarray], Evaluation]:
    """``F(v) = S(v) - v`` as an :class:`Evaluation` (payload: the step)."""

    def fun(v: np.ndarray) -> Evaluation:
        r = step(v)
        if not r.ok:
            return Evaluation(None, r.status, r.reason, r)
        return Evaluation(r.v_end - v, payload=r)

    return fun


def newton_fixed_point(step: Callable[[np.ndarray], StepResult], v0: np.ndarray, *, tol: float = 1e-11,
                       max_iter: int = 25, eps: float = 1e-6, jacobian: np.ndarray | None = None,
                       first: Any = None, strict: bool = False) -> NewtonResult:
    """Solve ``S(v) = v`` by Newton's method with a backtracking line search.

    ``step(v)`` returns a StepResult whose ``v_end`` is ``S(v)``. The Jacobian is
    ``jacobian`` (an estimate of dS/dv, e.g. from another engine at the same gait)
    or forward differences (step ``eps``); after full steps that reduce the
    residual, Broyden updates replace fresh finite differences. The result's
    ``jacobian`` is dS/dv; ``last.payload`` is the step from the returned ``x``. ``first``: the
    :class:`Evaluation` at ``v0`` when the caller has it (e.g. a previous result's ``last``).
    ``strict``: every iteration must be a full step that halves the residual, or Newton stops
    (not converged): a start that is not inside Newton's contraction region fails at once.
    """
    n = np.asarray(v0).size
    A0 = None if jacobian is None else np.asarray(jacobian, dtype=float) - np.eye(n)
    kw: dict[str, Any] = {"max_halvings": 0, "stagnation_window": 1} if strict else {}
    nr = newton(_section_residual(step), v0, tol=tol, max_iter=max_iter, eps=eps, jacobian=A0, first=first, **kw)
    if nr.jacobian is not None:
        nr.jacobian = nr.jacobian + np.eye(n)
    return nr


#: relative difference of the forward and backward Jacobians above which the step map counts
#: as not smooth at the fixed point (see :func:`floquet`). On smooth maps the two differ by
#: the O(eps) truncation plus the map's noise over eps: measured <= 8e-5 (analytic) and
#: <= 1.3e-4 (MuJoCo) at the nominal, 10 and 22.5 deg crouch and 15.4 N s push-off gaits;
#: across the stick-slip kink of a sliding heel strike they differed by 0.49.
FLOQUET_SMOOTH_TOL = 2e-3


def floquet(step: Callable[[np.ndarray], StepResult], v: np.ndarray, *, eps: float = 1e-6,
            base: StepResult | None = None,
            step_many: Callable[[list[np.ndarray]], list[StepResult]] | None = None,
            ) -> tuple[np.ndarray | None, np.ndarray | None, float | None]:
    """Floquet multipliers (eigenvalues of dS/dv at v), the Jacobian dS/dv and a smoothness check.

    Both one-sided differences are formed (2n maps, plus ``step(v)`` unless ``base``
    is that step): ``J`` is their mean, the central difference. Their relative
    difference ``max|Jf - Jb| / max(1, max|J|)`` (third value) tells whether the map
    is smooth at ``v``: when an event or a contact switches within ``eps`` of ``v``
    (e.g. a stick-slip change of a contact), the two sides are different branches of
    a piecewise-smooth map and neither, nor their mean, gives trustworthy multipliers
    (compare with :data:`FLOQUET_SMOOTH_TOL`). Where one side's step fails, the other
    one-sided difference is used and the third value is None (unchecked).
    ``step_many``: maps a list of states at once (an engine's ``step_many``, which may run them
    in parallel); the 2n perturbed maps go through it when given, and give the same results.
    """
    v = np.asarray(v, dtype=float)
    n = v.size
    if base is None:
        base = step(v)
    if not base.ok:
        return None, None, None
    J = np.empty((n, n))
    mismatch: float | None = 0.0
    diff = np.zeros((n, n))
    dvs = [eps * np.eye(n)[j] for j in range(n)]
    vs = [x for dv in dvs for x in (v + dv, v - dv)]
    rs = list(step_many(vs)) if step_many is not None else [step(x) for x in vs]
    for j in range(n):
        rp, rm = rs[2 * j], rs[2 * j + 1]
        if rp.ok and rm.ok:
            jf = (rp.v_end - base.v_end) / eps
            jb = (base.v_end - rm.v_end) / eps
            J[:, j] = 0.5 * (jf + jb)
            diff[:, j] = jf - jb
        elif rp.ok or rm.ok:
            J[:, j] = (rp.v_end - base.v_end) / eps if rp.ok else (base.v_end - rm.v_end) / eps
            mismatch = None
        else:
            return None, None, None
    if mismatch is not None:
        mismatch = float(np.max(np.abs(diff)) / max(1.0, float(np.max(np.abs(J)))))
    return np.linalg.eigvals(J), J, mismatch


# --- periodic gaits ---------------------------------------------------------------------

def solve_gait(params: WalkerParams, guess: np.ndarray, *, engine: EngineName | Engine = "analytic",
               tol: float | None = None, with_floquet: bool = True, record: bool = True,
               step_options: dict[str, Any] | None = None, jacobian: np.ndarray | None = None,
               max_iter: int = 25, strict: bool = False) -> PeriodicGait:
    """Newton from ``guess`` at ``params`` (no continuation), then Floquet and measures.

    ``step_options`` are passed to the engine's ``step`` (e.g. ``pushoff_angle_rad``, a
    push-off direction fixed in space). ``tol``: Newton's residual tolerance, by default
    the engine's ``newton_tol`` (the residual its step map can reach). ``max_iter``: Newton
    iterations (each phase); ``strict``: see :func:`newton_fixed_point`.
    """
    from mjgait.gait.measures import compute_measures

    eng = resolve_engine(engine)
    t0 = time.perf_counter()

    opts = step_options or {}

    def step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=False, **opts)

    many = getattr(eng, "step_many", None)  # an engine may map the Floquet perturbations in parallel

    def step_many(vs: list[np.ndarray]) -> list[StepResult]:
        return many(vs, params, **opts)

    # where recording changes neither the map nor its cost, Newton's own maps are recorded and
    # the last one is the gait's step (no extra map); where it changes the map by nothing but costs
    # a little (``record_exact``), only the final Newton phase (after the Floquet maps) records
    rec_free = record and bool(getattr(eng, "record_free", False))
    rec_final = record and (rec_free or bool(getattr(eng, "record_exact", False)))

    def newton_step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=rec_free, **opts)

    def final_step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=rec_final, **opts)

    tol = eng.newton_tol if tol is None else tol
    early = None  # (multipliers, J, mismatch) formed at the iterate of residual <= floquet_at
    floquet_at = float(getattr(eng, "floquet_at_residual", FLOQUET_AT_RESIDUAL))
    if with_floquet and tol < floquet_at:
        nr = newton_fixed_point(newton_step, guess, tol=floquet_at, jacobian=jacobian, max_iter=max_iter, strict=strict)
        if nr.status == Status.OK and nr.residual > tol:
            early = floquet(step, nr.x, base=nr.last.payload, step_many=step_many if many else None)
            if early[1] is not None:
                nr = _final_newton(final_step, nr, early[1], tol, strict)
            else:  # a Floquet map failed: Newton on as before, Floquet again at the fixed point
                early = None
                nr = newton_fixed_point(newton_step, nr.x, tol=tol, jacobian=nr.jacobian, first=nr.last,
                                        max_iter=max_iter, strict=strict)
    else:
        nr = newton_fixed_point(newton_step, guess, tol=tol, jacobian=jacobian, max_iter=max_iter,
                                strict=strict)
    gait = PeriodicGait(params=params, engine=eng.name, status=nr.status, periodic=nr.status == Status.OK,
                        stable=False, fixed_point=nr.x if nr.status == Status.OK else None,
                        residual=nr.residual, iterations=nr.iterations, reason=nr.reason, trace=nr.trace)
    if gait.periodic:
        if with_floquet:
            if early is None:
                early = floquet(step, nr.x, base=nr.last.payload, step_many=step_many if many else None)
            mult, J, mismatch = early
            gait.floquet, gait.jacobian = mult, J
            gait.stable = mult is not None and bool(np.all(np.abs(mult) < 1.0))
            if not gait.stable:
                gait.status = Status.UNSTABLE
                gait.reason = "a Floquet multiplier lies outside the unit circle" if mult is not None \
                    else "step failed while forming the Floquet Jacobian"
            smooth = None if mismatch is None else mismatch <= FLOQUET_SMOOTH_TOL
            if smooth is False:
                note = (f"Floquet multipliers unreliable: the step map is not smooth at the fixed point "
                        f"(one-sided Jacobians differ by {mismatch:.2g} relative)")
                gait.reason = f"{gait.reason}; {note}" if gait.reason else note
        if record:
            last = nr.last.payload if rec_final else None
            gait.step = last if last is not None and last.t.size else eng.step(nr.x, params, record=True, **opts)
            gait.measures = compute_measures(gait.step)
            gait.measures["floquet_abs"] = gait.floquet_abs
        if with_floquet:
            gait.measures["floquet_smooth"] = smooth
            gait.measures["floquet_one_sided_mismatch"] = mismatch
    gait.solve_time_s = time.perf_counter() - t0
    return gait


#: solve_gait forms the Floquet Jacobian (central differences) at the first Newton iterate whose
#: residual is at most this (an engine's ``floquet_at_residual`` where it has one), and finishes
#: Newton with that Jacobian (one iteration, quadratic). The iterate lies within ~1e-7 of the
#: fixed point, so the multipliers differ from those formed at the fixed point itself by O(1e-7),
#: below the central differences' own noise (map noise 1e-12 over eps 1e-6: ~1e-6).
FLOQUET_AT_RESIDUAL = 1e-7


def _final_newton(step: Callable[[np.ndarray], StepResult], nr: NewtonResult, J: np.ndarray, tol: float,
                  strict: bool = False) -> NewtonResult:
    """Newton from ``nr.x`` (with its evaluation) to ``tol`` with the Jacobian ``J``; iterations and
    trace continue those of ``nr`` (the Floquet maps counted in ``maps``)."""
    n0, maps0, trace0 = nr.iterations, nr.trace[-1]["maps"], nr.trace
    nr2 = newton_fixed_point(step, nr.x, tol=tol, jacobian=J, first=nr.last, strict=strict)
    nr2.iterations += n0
    nr2.trace = trace0 + [{**t, "iteration": t["iteration"] + n0, "maps": t["maps"] + maps0 + 2 * nr.x.size}
                          for t in nr2.trace[1:]]
    return nr2


def cold_start(params: WalkerParams, *, engine: EngineName | Engine = "analytic") -> PeriodicGait:
    """Solve a gait from the heuristic guess: Newton from it directly, and if that gives no
    stable gait, from the best point of a coarse grid of section states around it."""
    eng = resolve_engine(engine)
    g0 = heuristic_guess(params)
    direct = solve_gait(params, g0, engine=eng)
    if direct.periodic and direct.stable:
        return direct
    best = None
    for dth in (-0.08, -0.04, 0.0, 0.04):
        for f1 in (0.6, 0.8, 1.0, 1.2, 1.4):
            for f2 in (-1.0, 0.0, 1.0, 2.0, 3.0):
                v = np.array([g0[0] + dth, g0[1] * f1, g0[2] * f2])
                r = eng.step(v, params, record=False)
                if r.ok:
                    d = float(np.max(np.abs(r.v_end - v)))
                    if best is None or d < best[0]:
                        best = (d, v)
    if best is None:
        return PeriodicGait(params, eng.name, Status.NOT_CONVERGED, False, False, None, math.inf, 0,
                            "no step from the guess grid succeeded")
    return solve_gait(params, best[1], engine=eng)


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
              guess_jacobian: np.ndarray | None = None, guess_prev: tuple | None = None) -> PeriodicGait:
    """The periodic gait at ``params`` on the branch connected to the nominal gait.

    With ``guess`` (a fixed point at ``guess_params``, a neighbour in a sweep) the
    continuation starts there; otherwise it starts at the nominal gait of the same
    body parameters (solved cold once and cached). The path from the start to
    ``params`` in (crouch, push-off, stiffness) is walked in steps that halve on
    failure. The result is the final Newton solve at ``params`` with Floquet
    multipliers and measures. ``pushoff_angle_rad`` fixes the push-off direction in
    space (from the vertical, + forward) instead of pointing it at the hip (the
    analytic engine only); the continuation then starts from ``guess``, or from the
    nominal gait with the usual direction. ``pushoff_duration_s`` > 0 (the MuJoCo engine
    only): the push-off as a constant force over that time
    (:mod:`mjgait.engines.mujoco.perturb`); the analytic gait (an impulse) is the start.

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
    opts = {} if pushoff_angle_rad is None else {"pushoff_angle_rad": float(pushoff_angle_rad)}
    if pushoff_duration_s:
        if eng.name != "mujoco":
            raise ValueError("pushoff_duration_s needs the mujoco engine (the analytic push-off is an impulse)")
        opts["pushoff_duration_s"] = float(pushoff_duration_s)
    if guess is None and eng.name != "analytic":
        # start from the analytic gait at the same parameters, with its Jacobian as
        # Newton's first estimate; only if that fails, continue in this engine
        ga = find_gait(params, engine="analytic", max_halvings=max_halvings, pushoff_angle_rad=pushoff_angle_rad)
        if ga.fixed_point is not None:
            gait = solve_gait(params, ga.fixed_point, engine=eng, step_options=opts, jacobian=ga.jacobian)
            if gait.periodic:
                gait.solve_time_s = time.perf_counter() - t0
                return gait
    if guess is None:
        base = params.replace(**_nominal_for(params), **{k: 0.0 for k in DRIVE_PARAMS})
        key = (eng.name, base)
        if key not in _NOMINAL_CACHE:
            if eng.name != "analytic":
                g = find_gait(base, engine="analytic")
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
        g = solve_gait(p_try, pred, engine=eng, with_floquet=False, record=False, step_options=opts)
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
