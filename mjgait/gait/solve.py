"""Periodic gaits of any engine: Newton shooting on the step map and Floquet multipliers.

The step map ``S`` takes the reduced section state ``v`` (3,) just after a heel
strike to the one just after the next heel strike, legs swapped (see
:mod:`mjgait.walker.results`). A periodic gait is a fixed point ``S(v*) = v*``; it is stable when
all eigenvalues of ``dS/dv`` at ``v*`` (the Floquet multipliers) lie inside the
unit circle. The reduced section already removes the directions that the impacts
fix (knee velocities, the double-support geometry), so all 3 multipliers are
non-trivial. :mod:`mjgait.gait.continuation` reaches a requested point from the nominal gait.
"""


from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np

from mjgait.engines.base import RECORD_EXACT, RECORD_FREE, Engine, EngineName
from mjgait.engines.registry import resolve_engine
from mjgait.gait.newton import Evaluation, NewtonResult, newton
from mjgait.gait.onesided import combine_differences, newton_floquet
from mjgait.gait.periodic import PeriodicGait, final_status
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status, StepResult
from mjgait.walker.section import heuristic_guess

__all__ = ["newton_fixed_point", "floquet", "FLOQUET_SMOOTH_TOL", "solve_gait", "cold_start"]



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
                       first: Any = None, strict: bool = False, line_search: bool = True) -> NewtonResult:
    """Solve ``S(v) = v`` by Newton's method with a backtracking line search.

    ``step(v)`` returns a StepResult whose ``v_end`` is ``S(v)``. The Jacobian is
    ``jacobian`` (an estimate of dS/dv, e.g. from another engine at the same gait)
    or forward differences (step ``eps``); after full steps that reduce the
    residual, Broyden updates replace fresh finite differences. The result's
    ``jacobian`` is dS/dv; ``last.payload`` is the step from the returned ``x``. ``first``: the
    :class:`Evaluation` at ``v0`` when the caller has it (e.g. a previous result's ``last``).
    ``strict``: every iteration must be a full step that halves the residual, or Newton stops
    (not converged): a start that is not inside Newton's contraction region fails at once.
    ``line_search=False``: only full steps: an iteration whose full step does not lower the residual ends
    Newton (not converged) instead of backtracking (a continuation's corrector, whose caller shortens the
    predictor step instead).
    """
    n = np.asarray(v0).size
    A0 = None if jacobian is None else np.asarray(jacobian, dtype=float) - np.eye(n)
    kw: dict[str, Any] = ({"max_halvings": 0, "stagnation_window": 1} if strict
                          else {} if line_search else {"max_halvings": 0})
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
    dvs = [eps * np.eye(n)[j] for j in range(n)]
    vs = [x for dv in dvs for x in (v + dv, v - dv)]
    rs = list(step_many(vs)) if step_many is not None else [step(x) for x in vs]
    return combine_differences(base, rs[0::2], rs[1::2], eps)


# --- periodic gaits ---------------------------------------------------------------------

def solve_gait(params: WalkerParams, guess: np.ndarray, *, engine: EngineName | Engine = "analytic",
               tol: float | None = None, with_floquet: bool = True, record: bool = True,
               step_options: dict[str, Any] | None = None, jacobian: np.ndarray | None = None,
               max_iter: int = 25, strict: bool = False, line_search: bool = True) -> PeriodicGait:
    """Newton from ``guess`` at ``params`` (no continuation), then Floquet and measures.

    ``step_options`` are passed to the engine's ``step`` (e.g. ``pushoff_angle_rad``, a
    push-off direction fixed in space). ``tol``: Newton's residual tolerance, by default
    the engine's ``capabilities.newton_tol`` (the residual its step map can reach). ``max_iter``: Newton
    iterations (each phase); ``strict``, ``line_search``: see :func:`newton_fixed_point`.
    """
    from mjgait.gait.measures import compute_measures

    eng = resolve_engine(engine)
    t0 = time.perf_counter()

    opts = step_options or {}

    def step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=False, **opts)

    caps = eng.capabilities
    many = eng.step_many if caps.step_many else None  # it may map the Floquet perturbations in parallel

    def step_many(vs: list[np.ndarray]) -> list[StepResult]:
        return many(vs, params, **opts)

    # where recording changes neither the map nor its cost, Newton's own maps are recorded and
    # the last one is the gait's step (no extra map); where it changes the map by nothing but costs
    # a little (RECORD_EXACT), only the final Newton phase (after the Floquet maps) records
    rec_free = record and caps.recording == RECORD_FREE
    rec_final = record and caps.recording in (RECORD_FREE, RECORD_EXACT)

    def newton_step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=rec_free, **opts)

    def final_step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=rec_final, **opts)

    tol = caps.newton_tol if tol is None else tol
    early = None  # (multipliers, J, mismatch) formed at the iterate of residual <= floquet_at
    early_smooth = None  # True where one-sided differences were trusted (newton_floquet)
    floquet_at = FLOQUET_AT_RESIDUAL if caps.floquet_at_residual is None else float(caps.floquet_at_residual)
    if with_floquet and tol < floquet_at:
        one = None
        if caps.floquet_one_sided and many is not None and jacobian is not None:
            one = newton_floquet(_section_residual(newton_step), step_many, guess, jacobian, floquet_at=floquet_at,
                                 tol=tol, max_iter=max_iter, strict=strict)
        if one is not None and not one.hand_over:
            nr, early, early_smooth, fmaps = one.nr, one.floquet, one.smooth, one.maps
        else:
            nr = (newton_fixed_point(newton_step, guess, tol=floquet_at, jacobian=jacobian, max_iter=max_iter,
                                     strict=strict, line_search=line_search) if one is None
                  else _newton_on(newton_step, one.nr, floquet_at, max_iter, strict, line_search))
            if nr.status == Status.OK and nr.residual > tol:
                early = floquet(step, nr.x, base=nr.last.payload, step_many=step_many if many else None)
                fmaps = 2 * nr.x.size
        if early is not None:
            if early[1] is not None:
                if nr.residual > tol:
                    nr = _final_newton(final_step, nr, early[1], tol, strict, fmaps, line_search)
            else:  # a Floquet map failed: Newton on as before, Floquet again at the fixed point
                early, early_smooth = None, None
                nr = newton_fixed_point(newton_step, nr.x, tol=tol, jacobian=nr.jacobian, first=nr.last,
                                        max_iter=max_iter, strict=strict, line_search=line_search)
    else:
        nr = newton_fixed_point(newton_step, guess, tol=tol, jacobian=jacobian, max_iter=max_iter,
                                strict=strict, line_search=line_search)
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
            if not gait.stable:  # the final status: "unstable" (final_status decides it)
                gait.status, gait.reason = final_status(
                    gait.status, periodic=True, stable=False,
                    reason="a Floquet multiplier lies outside the unit circle" if mult is not None
                    else "step failed while forming the Floquet Jacobian")
            smooth = early_smooth if early_smooth is not None else (
                None if mismatch is None else mismatch <= FLOQUET_SMOOTH_TOL)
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
#: residual is at most this (an engine's ``capabilities.floquet_at_residual`` where it has one), and finishes
#: Newton with that Jacobian (one iteration, quadratic). The iterate lies within ~1e-7 of the
#: fixed point, so the multipliers differ from those formed at the fixed point itself by O(1e-7),
#: below the central differences' own noise (map noise 1e-12 over eps 1e-6: ~1e-6).
FLOQUET_AT_RESIDUAL = 1e-7


def _final_newton(step: Callable[[np.ndarray], StepResult], nr: NewtonResult, J: np.ndarray, tol: float,
                  strict: bool = False, floquet_maps: int | None = None, line_search: bool = True) -> NewtonResult:
    """Newton from ``nr.x`` (with its evaluation) to ``tol`` with the Jacobian ``J``; iterations and
    trace continue those of ``nr`` (the Floquet maps, ``floquet_maps``, by default ``2 n``, counted in ``maps``)."""
    n0, maps0, trace0 = nr.iterations, nr.trace[-1]["maps"], nr.trace
    fm = 2 * nr.x.size if floquet_maps is None else floquet_maps
    nr2 = newton_fixed_point(step, nr.x, tol=tol, jacobian=J, first=nr.last, strict=strict, line_search=line_search)
    nr2.iterations += n0
    nr2.trace = trace0 + [{**t, "iteration": t["iteration"] + n0, "maps": t["maps"] + maps0 + fm}
                          for t in nr2.trace[1:]]
    return nr2


def _newton_on(step: Callable[[np.ndarray], StepResult], nr: NewtonResult, tol: float, max_iter: int,
               strict: bool, line_search: bool = True) -> NewtonResult:
    """The plain Newton from where :func:`mjgait.gait.onesided.newton_floquet` handed over (``nr``: its
    last accepted iterate, evaluation and Jacobian); iterations and trace continue those of ``nr``."""
    n0, maps0 = nr.iterations, nr.trace[-1]["maps"]
    nr2 = newton_fixed_point(step, nr.x, tol=tol, jacobian=nr.jacobian, first=nr.last,
                             max_iter=max(0, max_iter - n0), strict=strict, line_search=line_search)
    nr2.iterations += n0
    nr2.trace = nr.trace + [{**t, "iteration": t["iteration"] + n0, "maps": t["maps"] + maps0}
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
