"""Held-target solving for a patient: the fit (two parameters, two measures) and a lever's dose (one
parameter, one measure).

Both rest on :func:`mjgait.studies.machinery.targets.solve_targets` (the held-target Newton of the
studies: each evaluation a periodic-gait solve by :func:`mjgait.gait.continuation.find_gait`, warm
started from the last accepted iterate) through :class:`Solver`, which also remembers every stable
gait it met, so that a failed search can name the nearest one.

* :func:`continue_targets` (the fit): the held measures are walked from the start gait's values to the
  goal along a straight line in measure space, each point a ``solve_targets`` from the last one; a
  point that fails halves the step (at most :data:`MAX_TARGET_HALVINGS` times). Where the goal has no
  stable gait the walk stops at the last point reached: that is the nearest stable gait on the line.
* :func:`lever_dose` (a lever): ``solve_targets`` on the one parameter first; where that leaves the
  stable region (full Newton steps can jump over its edge) or lands on a negative dose, the parameter
  is marched from the start in the dose direction in growing steps, each a warm-started gait solve; a
  sign change of the error brackets the dose, refined by the Illinois method; a failed gait ends the
  march, its edge located by :data:`EDGE_BISECTIONS` bisections and named (fold, period doubling,
  Neimark-Sacker, a constraint's border) by :func:`mjgait.gait.edges.find_edges`; so do the parameter's range and
  :data:`MAX_MARCH_STEPS`. A lever that falls short reports the stable gait closest to the target.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mjgait.studies.machinery.points import DEFAULT_SOLVER, call_solver
from mjgait.studies.machinery.targets import solve_targets
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

__all__ = ["Solver", "HeldResult", "continue_targets", "lever_dose", "status_words", "ERROR_KEY",
           "MAX_TARGET_HALVINGS", "MAX_MARCH_STEPS", "EDGE_BISECTIONS", "MAX_REFINE"]

#: the derived measure a lever holds: 1 + (measure - target), so that solve_targets' relative
#: tolerance (against the reference 1) is an absolute one in the measure's unit
ERROR_KEY = "_lever_error"
#: halvings of the step in measure space before the fit gives up (a 1/16 of the way resolution)
MAX_TARGET_HALVINGS = 4
#: steps of a lever's march (each 1.5 times the last, at most 4 times the first)
MAX_MARCH_STEPS = 16
#: bisections locating the stable edge a march ran into (the edge to 1/32 of the last step)
EDGE_BISECTIONS = 5
#: continuation points :func:`mjgait.gait.edges.find_edges` may spend naming an edge
EDGE_MAX_POINTS = 40
#: Illinois iterations inside a bracket
MAX_REFINE = 30


def status_words(status: str) -> str:
    """``"stance_foot_lift (the normal force under the stance foot would become negative)"``."""
    try:
        return f"{status} ({Status(status).message})"
    except ValueError:
        return str(status)


class Solver:
    """The held-target ``call`` of :func:`solve_targets`: one periodic gait (a flat record) at
    ``params``, warm started from ``guess`` (a fixed point at ``guess_params``). ``derived`` adds
    measures computed from a stable record. Every stable record is kept in ``stable`` (with its
    parameters), the last failed one in ``last_failure``."""

    def __init__(self, engine: str, derived: dict[str, Callable[[dict[str, Any]], float]] | None = None):
        self.engine = engine
        self.derived = derived or {}
        self.stable: list[tuple[dict[str, float], dict[str, Any]]] = []
        self.last_failure: dict[str, Any] | None = None
        self.calls = 0

    def __call__(self, params: dict[str, float], guess: list[float] | None,
                 guess_params: dict[str, float] | None) -> dict[str, Any]:
        self.calls += 1
        rec = call_solver(DEFAULT_SOLVER, self.engine, dict(params), guess, guess_params)
        if rec["status"] == Status.OK:
            for k, f in self.derived.items():
                rec[k] = f(rec)
            self.stable.append((dict(params), rec))
        else:
            self.last_failure = rec
        return rec


@dataclass
class HeldResult:
    """Outcome of a held-target search: ``reached``; ``x`` the adjusted parameters where it ended
    (the solution, or the nearest stable point found); ``record`` the stable gait's record there;
    ``reason`` why it stopped short (empty when reached); ``status`` the gait failure that stopped it
    (``ok`` when reached, or when a bound or the measure's extreme stopped it); ``fraction`` how far
    along the way to the goal the fit got (1 when reached)."""

    reached: bool
    x: dict[str, float]
    record: dict[str, Any]
    reason: str = ""
    status: str = Status.OK
    fraction: float = 1.0
    evaluations: int = 0


def _carry(rec: dict[str, Any], params: dict[str, float], adjust: list[str], jac: Any = None) -> dict[str, Any]:
    return {"fixed_point": rec["fixed_point"], "params": dict(params), "adjust": [params[a] for a in adjust],
            "jac": jac}


def continue_targets(solver: Solver, params: dict[str, float], start: dict[str, Any], hold: list[str],
                     adjust: list[str], goal: dict[str, float], tol: float) -> HeldResult:
    """The parameters ``adjust`` (starting at their values in ``params``, whose stable gait's record is
    ``start``) that give the held measures ``hold`` the values ``goal`` (relative tolerance ``tol``),
    walked there in measure space (module docstring)."""
    m0 = [float(start[h]) for h in hold]
    m1 = [float(goal[h]) for h in hold]
    cur_params, cur_rec = dict(params), start
    carry = _carry(start, cur_params, adjust)
    s, ds, halvings = 0.0, 1.0, 0
    fail: dict[str, Any] | None = None
    fail_status = Status.TARGET_NOT_REACHED
    while s < 1.0:
        s_try = min(1.0, s + ds)
        ref = {h: a + s_try * (b - a) for h, a, b in zip(hold, m0, m1, strict=True)}
        solver.last_failure = None
        rec = solve_targets(solver, params, carry, {"hold": hold, "adjust": adjust, "tol": tol, "reference": ref})
        if rec["status"] == Status.OK:
            s = s_try
            cur_params = {**params, **rec["adjusted"]}
            cur_rec = rec
            carry = _carry(rec, cur_params, adjust, rec.get("carry_jac"))
            ds = min(1.0, 2.0 * ds)
        else:
            # what stopped this attempt: the gait failure it met, else the held-target search itself
            # (a parameter's bound, a singular Jacobian, too many steps)
            fail = rec
            fail_status = solver.last_failure["status"] if solver.last_failure is not None else rec["status"]
            halvings += 1
            if halvings > MAX_TARGET_HALVINGS:
                break
            ds *= 0.5
    x = {a: float(cur_params[a]) for a in adjust}
    if s >= 1.0:
        return HeldResult(True, x, cur_rec, fraction=1.0, evaluations=solver.calls)
    status = fail_status if fail is not None else Status.TARGET_NOT_REACHED
    reason = (fail or {}).get("reason", "") or "held measures not reached"
    return HeldResult(False, x, cur_rec, reason=reason, status=status, fraction=s, evaluations=solver.calls)


def _param_range(name: str) -> tuple[float, float]:
    lo, hi, lo_open, hi_open = WalkerParams.__dataclass_fields__[name].metadata["range"]
    eps = 1e-9 * max(1.0, abs(lo), abs(hi))
    return (lo + eps if lo_open else lo), (hi - eps if hi_open else hi)


def lever_dose(solver: Solver, params: dict[str, float], start: dict[str, Any], param: str, measure: str,
               target: float, tol: float, step: float, sign: float = 1.0) -> HeldResult:
    """The value of ``param`` (starting at ``params[param]``, whose stable gait's record is ``start``)
    at which ``measure`` equals ``target`` within ``tol`` (absolute, the measure's unit), moving the
    parameter only in the dose direction ``sign`` (+1: up, -1: down) and within its WalkerParams
    range: see the module docstring. ``step``: the march's first step. Not reached: the result is the
    stable gait closest to the target that the march met. ``solver.derived`` must hold
    :data:`ERROR_KEY`."""
    flo, fhi = _param_range(param)
    x0 = float(params[param])
    lo, hi = (x0, fhi) if sign > 0 else (flo, x0)
    spec = {"hold": [ERROR_KEY], "adjust": [param], "tol": tol, "reference": {ERROR_KEY: 1.0}}
    rec = solve_targets(solver, params, _carry(start, params, [param]), spec)
    if rec["status"] == Status.OK and lo <= rec["adjusted"][param] <= hi:
        return HeldResult(True, {param: float(rec["adjusted"][param])}, rec, evaluations=solver.calls)

    def err(r: dict[str, Any]) -> float:
        return float(r[measure]) - target

    def at(x: float) -> dict[str, float]:
        return {**params, param: float(x)}

    def solve(x: float, near: tuple[float, dict[str, Any]]) -> dict[str, Any]:
        return solver(at(x), near[1]["fixed_point"], at(near[0]))

    x, cur = x0, start
    g = err(cur)
    best = (x, cur)
    h = step
    end = f"not reached in {MAX_MARCH_STEPS} steps"
    for _ in range(MAX_MARCH_STEPS):
        x1 = min(hi, max(lo, x + sign * h))
        if x1 == x:
            end = f"{param} is at the end of its range ({x:g})"
            break
        r1 = solve(x1, (x, cur))
        if r1["status"] != Status.OK:
            edge = _edge(solver, (x, cur), (x1, r1), solve, param, params)
            if abs(err(edge.record)) < abs(err(best[1])):
                best = (edge.x[param], edge.record)
            return _short(solver, best, param, measure, target, edge.status, edge.reason)
        g1 = err(r1)
        if abs(g1) <= tol or (g1 > 0) != (g > 0):
            return _refine(solver, (x, cur, g), (x1, r1, g1), solve, param, tol)
        if abs(g1) < abs(err(best[1])):
            best = (x1, r1)
        x, cur, g = x1, r1, g1
        h = min(1.5 * h, 4.0 * step)
    return _short(solver, best, param, measure, target, Status.OK, end)


def _short(solver: Solver, best: tuple[float, dict[str, Any]], param: str, measure: str, target: float,
           status: str, end: str) -> HeldResult:
    """A lever that does not reach its target: the closest stable gait, and why the march ended."""
    x, rec = best
    return HeldResult(False, {param: x}, rec, status=status, evaluations=solver.calls,
                      reason=f"closest: {measure} {float(rec[measure]):.4g} (target {target:.4g}) at {param} = "
                             f"{x:.6g}; {end}")


def _edge(solver: Solver, ok: tuple[float, dict[str, Any]], bad: tuple[float, dict[str, Any]], solve: Callable,
          param: str, params: dict[str, float]) -> HeldResult:
    """Bisect between a stable point and a failed one: the last stable gait before the edge, and the edge
    named (:func:`_name_edge`) where the branch's continuation finds it."""
    for _ in range(EDGE_BISECTIONS):
        xm = 0.5 * (ok[0] + bad[0])
        rm = solve(xm, ok)
        if rm["status"] == Status.OK:
            ok = (xm, rm)
        else:
            bad = (xm, rm)
    x, rec = ok
    status = bad[1]["status"]
    named = _name_edge(solver.engine, params, param, ok, bad)
    why = named or f"no stable gait past {param} = {bad[0]:.6g}: {status_words(status)}"
    return HeldResult(False, {param: x}, rec, status=status, evaluations=solver.calls, reason=why)


def _name_edge(engine: str, params: dict[str, float], param: str, ok: tuple[float, dict[str, Any]],
               bad: tuple[float, dict[str, Any]]) -> str | None:
    """The edge between a stable point and a failed one, named by :func:`mjgait.gait.edges.find_edges`
    (pseudo-arclength continuation from the stable point: a fold, a period doubling, a Neimark-Sacker
    loss of stability or a constraint's border), as ``"a fold at x = v: what it means"``; None where the
    continuation locates none between them."""
    import numpy as np

    from mjgait.gait.edges import edge_words, find_edges

    x_ok, x_bad = ok[0], bad[0]
    lo_f, hi_f = _param_range(param)
    width = abs(x_bad - x_ok)
    lo, hi = (x_ok, min(hi_f, x_bad + width)) if x_bad > x_ok else (max(lo_f, x_bad - width), x_ok)
    try:
        es = find_edges(WalkerParams(**{**params, param: x_ok}), param, direction=1 if x_bad > x_ok else -1,
                        engine=engine, guess=np.asarray(ok[1]["fixed_point"], dtype=float), p_range=(lo, hi),
                        max_points=EDGE_MAX_POINTS, with_gaits=False)
    except (ValueError, ArithmeticError):
        return None
    st = es.stable_edge
    if st is None:
        return None
    kind = st.kind.replace("_", " ")
    return f"{kind} at {param} = {st.value:.5g}: {edge_words(st.kind, st.edge.constraint)}"


def _refine(solver: Solver, a: tuple[float, dict[str, Any], float], b: tuple[float, dict[str, Any], float],
            solve: Callable, param: str, tol: float) -> HeldResult:
    """The root of the error inside the bracket [a, b] (Illinois), each point warm started from the
    nearer end."""
    if abs(b[2]) <= tol:
        return HeldResult(True, {param: b[0]}, b[1], evaluations=solver.calls)
    side = 0
    for _ in range(MAX_REFINE):
        (xa, ra, ga), (xb, rb, gb) = a, b
        xm = xb - gb * (xb - xa) / (gb - ga)
        if not (min(xa, xb) < xm < max(xa, xb)):
            xm = 0.5 * (xa + xb)
        rm = solve(xm, (xa, ra) if abs(xm - xa) < abs(xm - xb) else (xb, rb))
        if rm["status"] != Status.OK:
            return HeldResult(False, {param: xa}, ra, status=rm["status"], evaluations=solver.calls,
                              reason=f"no stable gait at {param} = {xm:.6g} inside the bracket: "
                                     f"{status_words(rm['status'])}")
        gm = rm[ERROR_KEY] - 1.0 if ERROR_KEY in rm else float("nan")
        if abs(gm) <= tol:
            return HeldResult(True, {param: xm}, rm, evaluations=solver.calls)
        if (gm > 0) == (gb > 0):  # replace b; halve a's weight when b was replaced last time too
            b = (xm, rm, gm)
            if side == 1:
                a = (xa, ra, 0.5 * ga)
            side = 1
        else:
            a = (xm, rm, gm)
            if side == -1:
                b = (xb, rb, 0.5 * gb)
            side = -1
    x, r, _ = min(a, b, key=lambda t: abs(t[2]))
    return HeldResult(False, {param: x}, r, status=Status.OK, evaluations=solver.calls,
                      reason=f"not within {tol:g} after {MAX_REFINE} bracket iterations")
