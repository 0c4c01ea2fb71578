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
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from .params import WalkerParams
from .results import Status, StepResult

__all__ = [
    "Engine", "get_engine", "NewtonResult", "newton_fixed_point", "floquet", "PeriodicGait",
    "find_gait", "solve_gait", "heuristic_guess", "NOMINAL",
]

#: the nominal gait's gait parameters, the root of every continuation
NOMINAL = {"crouch_deg": 0.0, "pushoff_Ns": 40.0, "hip_k_Nm_per_rad": 0.0}


class Engine(Protocol):
    name: str

    def step(self, v: np.ndarray, params: WalkerParams, *, record: bool = True) -> StepResult: ...


_ENGINES: dict[str, Engine] = {}


def get_engine(name: str) -> Engine:
    """The engine registered under ``name`` ("analytic" or "mujoco"), created once."""
    eng = _ENGINES.get(name)
    if eng is None:
        if name == "analytic":
            from .analytic.engine import AnalyticEngine

            eng = AnalyticEngine()
        elif name == "mujoco":
            from .mujoco_engine import MujocoEngine

            eng = MujocoEngine()
        else:
            raise ValueError(f"unknown engine {name!r}: choose 'analytic' or 'mujoco'")
        _ENGINES[name] = eng
    return eng


# --- Newton shooting ------------------------------------------------------------------

@dataclass
class NewtonResult:
    """Outcome of a Newton solve of ``S(v) - v = 0``.

    status: "ok", or the failing step's status, or "not_converged".
    trace: one dict per iteration: residual (max-abs), step length factor, maps used.
    jacobian: dS/dv (3, 3) at the last iterate (finite differences), when computed.
    """

    status: str
    v: np.ndarray
    residual: float
    iterations: int
    reason: str = ""
    trace: list[dict[str, float]] = field(default_factory=list)
    jacobian: np.ndarray | None = None
    n_maps: int = 0
    #: the step map from the returned v (its v_end is S(v))
    last_step: StepResult | None = None


def _map_jacobian(step: Callable[[np.ndarray], StepResult], v: np.ndarray, eps: float,
                  central: bool, base: StepResult | None = None) -> tuple[np.ndarray | None, int, str]:
    n = v.size
    J = np.empty((n, n))
    used = 0
    for j in range(n):
        dv = np.zeros(n)
        dv[j] = eps
        rp = step(v + dv)
        used += 1
        if not rp.ok and not central:
            # at a boundary of the step map's domain: difference backwards instead
            rp = step(v - dv)
            used += 1
            if not rp.ok:
                return None, used, rp.status
            J[:, j] = (base.v_end - rp.v_end) / eps
            continue
        if not rp.ok:
            return None, used, rp.status
        if central:
            rm = step(v - dv)
            used += 1
            if not rm.ok:
                return None, used, rm.status
            J[:, j] = (rp.v_end - rm.v_end) / (2 * eps)
        else:
            J[:, j] = (rp.v_end - base.v_end) / eps
    return J, used, "ok"


def newton_fixed_point(step: Callable[[np.ndarray], StepResult], v0: np.ndarray, *, tol: float = 1e-11,
                       max_iter: int = 25, eps: float = 1e-6, jacobian: np.ndarray | None = None
                       ) -> NewtonResult:
    """Solve ``S(v) = v`` by Newton's method with a backtracking line search.

    ``step(v)`` returns a StepResult whose ``v_end`` is ``S(v)``. The Jacobian is
    ``jacobian`` (an estimate of dS/dv, e.g. from another engine at the same gait)
    or forward differences (step ``eps``); after full steps that reduce the
    residual, Broyden updates replace fresh finite differences.
    """
    v = np.asarray(v0, dtype=float).copy()
    r = step(v)
    maps = 1
    if not r.ok:
        return NewtonResult(r.status, v, math.inf, 0, r.reason, n_maps=maps)
    F = r.v_end - v
    res = float(np.max(np.abs(F)))
    trace = [{"iteration": 0, "residual": res, "alpha": 0.0, "maps": maps}]
    J = None if jacobian is None else np.array(jacobian, dtype=float)
    n = v.size
    for it in range(1, max_iter + 1):
        if res <= tol:
            return NewtonResult(Status.OK, v, res, it - 1, trace=trace, jacobian=J, n_maps=maps, last_step=r)
        if J is None:
            J, used, st = _map_jacobian(step, v, eps, False, r)
            maps += used
            if J is None:
                return NewtonResult(st, v, res, it, "step failed while forming the Jacobian", trace, n_maps=maps)
        A = J - np.eye(n)
        try:
            dv = -np.linalg.solve(A, F)
        except np.linalg.LinAlgError:
            return NewtonResult(Status.NOT_CONVERGED, v, res, it, "singular Newton matrix", trace, n_maps=maps)
        alpha = 1.0
        accepted = False
        for _ in range(10):
            vt = v + alpha * dv
            rt = step(vt)
            maps += 1
            if rt.ok:
                Ft = rt.v_end - vt
                rest = float(np.max(np.abs(Ft)))
                if rest < res or rest <= tol:
                    accepted = True
                    break
            alpha *= 0.5
        if not accepted:
            return NewtonResult(Status.NOT_CONVERGED if rt.ok else rt.status, v, res, it,
                                "line search found no decrease", trace, J, maps)
        s = vt - v
        # Broyden rank-one update of dS/dv after a full Newton step that reduced the
        # residual well; after a damped step, fresh finite differences next time.
        if alpha == 1.0 and rest < 0.5 * res:
            dF = (Ft - F)
            J = J + np.outer(dF - (J - np.eye(n)) @ s, s) / float(s @ s)
        else:
            J = None
        v, r, F, res = vt, rt, Ft, rest
        trace.append({"iteration": it, "residual": res, "alpha": alpha, "maps": maps})
        # stagnation: no halving of the residual over the last 4 iterations
        if it >= 4 and res > 0.5 * trace[-5]["residual"]:
            return NewtonResult(Status.NOT_CONVERGED, v, res, it, f"Newton stagnated at residual {res:.2e}",
                                trace, J, maps)
    if res <= tol:
        return NewtonResult(Status.OK, v, res, max_iter, trace=trace, jacobian=J, n_maps=maps, last_step=r)
    return NewtonResult(Status.NOT_CONVERGED, v, res, max_iter, f"residual {res:.2e} after {max_iter} iterations",
                        trace, J, maps)


def floquet(step: Callable[[np.ndarray], StepResult], v: np.ndarray, *, eps: float = 1e-6,
            base: StepResult | None = None) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Floquet multipliers (eigenvalues of dS/dv at v) and the Jacobian.

    With ``base`` (the step from ``v`` itself, e.g. the last Newton map at the fixed
    point) forward differences are used (n maps, truncation error O(eps) ~ 1e-6 on
    the multipliers); without it central differences (2n maps).
    """
    v = np.asarray(v, dtype=float)
    if base is not None:
        J, _, _ = _map_jacobian(step, v, eps, False, base)
    else:
        J, _, _ = _map_jacobian(step, v, eps, True)
    if J is None:
        return None, None
    return np.linalg.eigvals(J), J


# --- periodic gaits ---------------------------------------------------------------------

@dataclass
class PeriodicGait:
    """A periodic gait (or the failure to find one) of one engine at one parameter set."""

    params: WalkerParams
    engine: str
    status: str
    periodic: bool
    stable: bool
    fixed_point: np.ndarray | None
    residual: float
    iterations: int
    reason: str = ""
    floquet: np.ndarray | None = None
    #: dS/dv (3, 3) at the fixed point, whose eigenvalues are the Floquet multipliers
    jacobian: np.ndarray | None = None
    step: StepResult | None = None
    measures: dict[str, Any] = field(default_factory=dict)
    solve_time_s: float = float("nan")
    trace: list[dict[str, float]] = field(default_factory=list)

    @property
    def floquet_abs(self) -> list[float]:
        if self.floquet is None:
            return []
        return sorted((float(abs(z)) for z in self.floquet), reverse=True)


def solve_gait(params: WalkerParams, guess: np.ndarray, *, engine: str | Engine = "analytic",
               tol: float = 1e-11, with_floquet: bool = True, record: bool = True,
               step_options: dict[str, Any] | None = None, jacobian: np.ndarray | None = None
               ) -> PeriodicGait:
    """Newton from ``guess`` at ``params`` (no continuation), then Floquet and measures.

    ``step_options`` are passed to the engine's ``step`` (e.g. the analytic engine's
    ``pushoff_angle_rad``, a push-off direction fixed in space).
    """
    from .measures import compute_measures

    eng = get_engine(engine) if isinstance(engine, str) else engine
    t0 = time.perf_counter()

    opts = step_options or {}

    def step(v: np.ndarray) -> StepResult:
        return eng.step(v, params, record=False, **opts)

    nr = newton_fixed_point(step, guess, tol=tol, jacobian=jacobian)
    gait = PeriodicGait(params=params, engine=eng.name, status=nr.status, periodic=nr.status == Status.OK,
                        stable=False, fixed_point=nr.v if nr.status == Status.OK else None,
                        residual=nr.residual, iterations=nr.iterations, reason=nr.reason, trace=nr.trace)
    if gait.periodic:
        if with_floquet:
            mult, J = floquet(step, nr.v, base=nr.last_step)
            gait.floquet, gait.jacobian = mult, J
            gait.stable = mult is not None and bool(np.all(np.abs(mult) < 1.0))
            if not gait.stable:
                gait.status = Status.UNSTABLE
                gait.reason = "a Floquet multiplier lies outside the unit circle" if mult is not None \
                    else "step failed while forming the Floquet Jacobian"
        if record:
            gait.step = eng.step(nr.v, params, record=True, **opts)
            gait.measures = compute_measures(gait.step)
            gait.measures["floquet_abs"] = gait.floquet_abs
    gait.solve_time_s = time.perf_counter() - t0
    return gait


def heuristic_guess(params: WalkerParams) -> np.ndarray:
    """A rough section state from the leg length and gravity (no solved gait needed).

    Inverted-pendulum reasoning: a step length of about 0.8 leg lengths puts the
    leading shank at ``asin(0.4)`` just after heel strike; the stance leg then turns
    at about ``-sqrt(g/L)`` times a Froude-like factor, and the trailing thigh
    swings backward at a similar rate right after push-off. Only a starting point:
    :func:`cold_start` refines it on a small grid before Newton.
    """
    L = params.leg_length_m
    w0 = math.sqrt(params.gravity_m_s2 / L)
    return np.array([math.asin(0.4) - params.crouch_rad * 0.5, -0.5 * w0, -0.3 * w0])


def cold_start(params: WalkerParams, *, engine: str | Engine = "analytic") -> PeriodicGait:
    """Solve a gait from the heuristic guess: Newton from it directly, and if that gives no
    stable gait, from the best point of a coarse grid of section states around it."""
    eng = get_engine(engine) if isinstance(engine, str) else engine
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
#: halvings of the step when Newton from a neighbour fails and the walk is retried in smaller steps
DIRECT_RETRY_HALVINGS = 3

_NOMINAL_CACHE: dict[tuple[str, WalkerParams], np.ndarray] = {}


def _gait_key(p: WalkerParams) -> np.ndarray:
    return np.array([p.crouch_deg, p.pushoff_Ns, p.hip_k_Nm_per_rad])


def find_gait(params: WalkerParams, *, engine: str = "analytic", guess: np.ndarray | None = None,
              guess_params: WalkerParams | None = None, max_halvings: int = 8,
              pushoff_angle_rad: float | None = None) -> PeriodicGait:
    """The periodic gait at ``params`` on the branch connected to the nominal gait.

    With ``guess`` (a fixed point at ``guess_params``, a neighbour in a sweep) the
    continuation starts there; otherwise it starts at the nominal gait of the same
    body parameters (solved cold once and cached). The path from the start to
    ``params`` in (crouch, push-off, stiffness) is walked in steps that halve on
    failure. The result is the final Newton solve at ``params`` with Floquet
    multipliers and measures. ``pushoff_angle_rad`` fixes the push-off direction in
    space (from the vertical, + forward) instead of pointing it at the hip (the
    analytic engine only); the continuation then starts from ``guess``, or from the
    nominal gait with the usual direction.
    """
    t0 = time.perf_counter()
    eng = get_engine(engine)
    opts = {} if pushoff_angle_rad is None else {"pushoff_angle_rad": float(pushoff_angle_rad)}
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
        base = params.replace(**NOMINAL)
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
    a = _gait_key(guess_params)
    b = _gait_key(params)
    v = np.asarray(guess, dtype=float)
    # walk from a to b: the first step is at most CONTINUATION_STEP in each gait
    # parameter; steps grow by 1.5 on success and halve on failure; each new
    # guess is extrapolated linearly from the last two solved points (secant predictor).
    span = float(np.max(np.abs(b - a) / CONTINUATION_STEP))
    if span <= 1.0:
        # a neighbour: Newton straight from it; only if that finds no fixed point,
        # walk there in smaller steps (at most DIRECT_RETRY_HALVINGS of them)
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
        p_try = params.replace(crouch_deg=float(x[0]), pushoff_Ns=float(x[1]), hip_k_Nm_per_rad=float(x[2]))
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
