"""Pseudo-arclength continuation of fixed points of a parametrised hybrid map, and branch switching at a flip.

A map problem is a step ``step(v, p) -> StepEval``: the next state ``v_next`` (None when the step failed, with
its ``failure`` key), and the signed ``margins`` of the hybrid model's guards and admissibility checks (positive =
admissible). A branch is a curve of fixed points ``S^k(v, p) = v`` in (v, p); :func:`continue_branch` follows it
with a tangent predictor and a Newton corrector on the bordered system ``[S^k(v, p) - v ; t . (x - x_pred)]``,
through folds (the tangent turns and p reverses), and stops where it leaves the parameter range, where the map
fails (a border that ends the branch), at a margin's zero (a border) or after ``max_points``. Between consecutive
points the test functions of :mod:`mjgait.gait.bifurcation` are watched and each sign change is located on the
branch. :func:`mjgait.gait.branch_switch.switch_period_doubling` starts the period-2 branch at a located flip.

Maps are the cost (about 1 ms each analytically, 40 ms in MuJoCo), so the Jacobian of the last branch point is
reused by the corrector (with Broyden updates), a fresh one is formed once per accepted point (it gives the
multipliers and test functions there, and is needed anyway), and :attr:`MapProblem.maps` counts every step.
The Jacobian is the problem's ``jacobian`` hook or central differences (which also give the margins' gradients
and the forward/backward mismatch that tells where the map is not smooth). A problem marked ``smooth`` (a map
smooth to round-off between its borders: the analytic engine's) takes forward differences at the branch's
nodes, where they only have to show which test functions change sign (n + 1 maps instead of 2 (n + 1)), and
central ones wherever a value is located; its predictor steps are cut at once when the corrector does not
contract with the last node's Jacobian, instead of forming a fresh one at the far-off predicted point.

Why our own and not pycont-lite (0.6.0): its matrix-free corrector spends a map per Krylov iteration, it needs
every map to return an array (a failed step has nothing to give, no partial branch comes back), and it watches
only singularities of ``G = S - v``, which period doubling, Neimark-Sacker and borders are not (docs: edges).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjgait.gait import bifurcation as bif
from mjgait.gait.bifurcation import Edge, Trial
from mjgait.gait.mapproblem import Linearization, MapProblem, StepEval

__all__ = ["StepEval", "Linearization", "MapProblem", "BranchPoint", "Branch", "Solve", "correct",
           "branch_tangent", "continue_branch"]


@dataclass
class BranchPoint:
    """A fixed point of ``S^k`` on the branch: v, p, the multipliers (largest modulus first), stable (all inside
    the unit circle), the margins there, the arclength s from the start and the unit tangent in (v, p)."""

    v: np.ndarray
    p: float
    multipliers: np.ndarray
    stable: bool
    margins: dict[str, float]
    s: float
    tangent: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        num = bif.json_number
        return {"v": [num(x) for x in self.v], "p": num(self.p), "stable": bool(self.stable),
                "multipliers": bif.json_complex(self.multipliers),
                "margins": {k: num(m) for k, m in self.margins.items()}, "s": num(self.s)}


@dataclass
class Branch:
    """A continued branch: its points, the located edges (in arclength order), why it ended, its period, the
    step-map evaluations it used, and notes (sign changes that were not edges, locations that stopped early)."""

    points: list[BranchPoint]
    events: list[Edge]
    end: str
    period: int = 1
    maps: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def p(self) -> np.ndarray:
        return np.array([pt.p for pt in self.points])

    @property
    def stable(self) -> np.ndarray:
        return np.array([pt.stable for pt in self.points], dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        return {"points": [pt.to_dict() for pt in self.points], "events": [e.to_dict() for e in self.events],
                "end": self.end, "period": self.period, "maps": self.maps, "notes": list(self.notes)}


@dataclass
class _Settings:
    period: int
    tol: float
    max_iter: int
    locate_tol: float
    multiplier_tol: float
    smooth_tol: float

    def solver(self) -> dict[str, Any]:
        return {"period": self.period, "tol": self.tol, "max_iter": self.max_iter}


@dataclass
class _Node:
    """A corrected branch point with what the next step and the event scan need."""

    x: np.ndarray
    e: StepEval
    lin: Linearization
    t: np.ndarray
    s: float
    tests: dict[str, float]

    def point(self) -> BranchPoint:
        lam = bif.sorted_multipliers(self.lin.Jv)
        return BranchPoint(self.x[:-1].copy(), float(self.x[-1]), lam, bool(np.max(np.abs(lam)) < 1.0),
                           dict(self.e.margins), self.s, self.t.copy())


@dataclass
class Solve:
    """A corrector's outcome: the point (None when it failed), the evaluation there (or the failing one), the
    Newton iterations, and the failure key ("" when Newton did not converge)."""

    x: np.ndarray | None
    e: StepEval | None
    iterations: int
    failure: str = ""


def correct(prob: MapProblem, x0: np.ndarray, c: np.ndarray, b: float, A: np.ndarray, *, period: int, tol: float,
            max_iter: int, refresh: bool = True) -> Solve:
    """Newton on ``[S^k(v, p) - v ; c . x - b] = 0`` from x0, with A (``d(S^k - v)/d(v, p)`` at a nearby point)
    Broyden-updated after each accepted step, and one fresh Jacobian when a step fails to halve the residual
    (``refresh``; without it such a step ends the correction: not converged).
    Returns x = None with the failure key when a step failed, or with "" when Newton did not converge."""
    x = np.array(x0, dtype=float)
    e = prob.evaluate(x[:-1], x[-1], period)
    if not e.ok:
        return Solve(None, e, 0, e.failure)
    r = e.v_next - x[:-1]
    fresh = False
    for it in range(max_iter + 1):
        res = float(np.max(np.abs(r)))
        if res <= tol and abs(c @ x - b) <= tol:
            return Solve(x, e, it)
        if it == max_iter:
            break
        dx = np.linalg.lstsq(np.vstack([A, c]), -np.append(r, c @ x - b), rcond=None)[0]  # least norm if singular
        if not np.all(np.isfinite(dx)):
            break
        xn = x + dx
        en = prob.evaluate(xn[:-1], xn[-1], period)
        if not en.ok:
            return Solve(None, en, it + 1, en.failure)
        rn = en.v_next - xn[:-1]
        resn = float(np.max(np.abs(rn)))
        if resn > 0.5 * res and resn > tol:
            if fresh or not refresh:
                break
            lin, why = prob.linearize(x[:-1], x[-1], period, e)
            if lin is None:
                return Solve(None, e, it + 1, why)
            A, fresh = lin.matrix(), True
            continue
        A = A + np.outer((rn - r) - A @ dx, dx) / float(dx @ dx)
        x, e, r = xn, en, rn
    return Solve(None, e, max_iter, "")


def branch_tangent(A: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The unit null vector of A (n x (n + 1)) oriented along ref: the bordered solve, SVD where it is singular."""
    M = np.vstack([A, ref])
    rhs = np.zeros(M.shape[0])
    rhs[-1] = 1.0
    try:
        t = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        t = np.full(M.shape[0], np.nan)
    if not np.all(np.isfinite(t)) or np.linalg.cond(M) > 1e12:
        t = np.linalg.svd(A)[2][-1]
    t = t / np.linalg.norm(t)
    return -t if t @ ref < 0.0 else t


def _node(prob: MapProblem, sol: Solve, ref: np.ndarray, s: float, cfg: _Settings) -> tuple[_Node | None, str]:
    """A branch node at a corrected point: its fresh Jacobian, tangent and test functions."""
    lin, why = prob.linearize(sol.x[:-1], sol.x[-1], cfg.period, sol.e, forward=prob.smooth)
    if lin is None:
        return None, why
    t = branch_tangent(lin.matrix(), ref)
    return _Node(sol.x, sol.e, lin, t, s, bif.branch_tests(lin.Jv, t, sol.e.margins)), ""


def _check_inputs(v0: Any, p0: float, p_range: Any, ds: float, ds_min: float, ds_max: float, direction: int,
                  max_points: int, period: int) -> tuple[np.ndarray, float, float]:
    """Validate the arguments of :func:`continue_branch` (ValueError with one message each)."""
    v = np.asarray(v0, dtype=float)
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or not math.isfinite(p0):
        raise ValueError(f"the start (v0, p0) must be a non-empty finite vector and a finite number, "
                         f"got {v0!r}, {p0!r}")
    lo, hi = (float(q) for q in p_range)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"p_range must be two finite numbers lo < hi, got {tuple(p_range)!r}")
    if not lo <= p0 <= hi:
        raise ValueError(f"p0={p0!r} lies outside p_range {tuple(p_range)!r}")
    if not (0.0 < ds_min <= ds <= ds_max < math.inf):
        raise ValueError(f"step sizes must satisfy 0 < ds_min <= ds <= ds_max < inf, "
                         f"got ds_min={ds_min!r}, ds={ds!r}, ds_max={ds_max!r}")
    if direction not in (1, -1) or int(max_points) < 1 or int(period) < 1:
        raise ValueError(f"direction must be +1 or -1, max_points and period >= 1, got {direction!r}, "
                         f"{max_points!r}, {period!r}")
    return v, lo, hi


def _start(prob: MapProblem, v0: np.ndarray, p0: float, direction: int, cfg: _Settings) -> _Node | str:
    """Correct the start onto the branch at fixed p0 and form its node (tangent along ``direction`` in p)."""
    x0 = np.append(v0, p0)
    e0 = prob.evaluate(v0, p0, cfg.period)
    lin, why = prob.linearize(v0, p0, cfg.period, e0)
    if lin is None:
        return f"the map fails at the start: {why or e0.failure}"
    ep = np.zeros(x0.size)
    ep[-1] = 1.0
    sol = correct(prob, x0, ep, p0, lin.matrix(), **cfg.solver())
    if sol.x is None:
        return f"no fixed point near the start ({sol.failure or 'Newton did not converge'})"
    node, why = _node(prob, sol, direction * ep, 0.0, cfg)
    return node if node is not None else f"the map fails next to the start fixed point: {why}"


def _advance(prob: MapProblem, a: _Node, ds: float, cfg: _Settings) -> tuple[_Node | None, Solve]:
    """One predictor-corrector step of length ds from a: (node, its solve) or (None, the failed solve: failure
    key "" when Newton did not converge). A step whose tangent turns by more than about 37 degrees is refused
    (it may have jumped to another branch)."""
    xp = a.x + ds * a.t
    sol = correct(prob, xp, a.t, float(a.t @ xp), a.lin.matrix(), **cfg.solver(), refresh=not prob.smooth)
    if sol.x is None:
        return None, sol
    node, why = _node(prob, sol, a.t, a.s + float(np.linalg.norm(sol.x - a.x)), cfg)
    if node is None:
        return None, Solve(None, None, 0, why)
    if node.t @ a.t < 0.8:
        return None, Solve(None, None, 0, "")
    return node, sol


def _to_bound(prob: MapProblem, a: _Node, b: _Node, bound: float, cfg: _Settings) -> _Node | None:
    """The branch point at p = bound between a (inside the range) and b (outside)."""
    frac = (bound - a.x[-1]) / (b.x[-1] - a.x[-1])
    ep = np.zeros(a.x.size)
    ep[-1] = 1.0
    sol = correct(prob, a.x + frac * (b.x - a.x), ep, bound, a.lin.matrix(), **cfg.solver())
    if sol.x is None:
        return None
    return _node(prob, sol, a.t, a.s + float(np.linalg.norm(sol.x - a.x)), cfg)[0]


def _trial_fn(prob: MapProblem, a: _Node, b_x: np.ndarray, sb: float, name: str,
              cfg: _Settings) -> Callable[[float], Trial]:
    """trial(sigma): the branch point on the hyperplane ``a.t . (x - a.x) = sigma`` and test function ``name``
    there (None where it cannot be corrected or the map fails). b_x: a point past the edge, for the first guess."""
    key = name[len("border:"):] if name.startswith("border:") else ""

    def trial(sigma: float) -> Trial:
        guess = a.x + (sigma / sb) * (b_x - a.x)
        sol = correct(prob, guess, a.t, float(a.t @ a.x) + sigma, a.lin.matrix(), **cfg.solver())
        if sol.x is None:
            return Trial(sigma, None)
        if name.startswith("border:"):
            return Trial(sigma, sol.e.margins.get(key, 1.0), sol.x)
        lin, _ = prob.linearize(sol.x[:-1], sol.x[-1], cfg.period, sol.e)
        if lin is None:
            return Trial(sigma, None)
        g = bif.branch_tests(lin.Jv, branch_tangent(lin.matrix(), a.t), {})[name]
        return Trial(sigma, g, sol.x, bif.sorted_multipliers(lin.Jv), lin.kink)

    return trial


def _locate(prob: MapProblem, a: _Node, b_x: np.ndarray, hi: Trial, name: str,
            cfg: _Settings) -> Edge | str:
    """Locate test function ``name`` between node a and the trial hi (its far end) and make the edge."""
    maps0 = prob.maps
    key = name[len("border:"):] if name.startswith("border:") else ""
    lo = Trial(0.0, a.tests.get(name, 1.0), a.x, bif.sorted_multipliers(a.lin.Jv), a.lin.kink)
    slope = float(a.lin.dm[key] @ a.t) if key in a.lin.dm else None
    lo, hi, why = bif.locate(_trial_fn(prob, a, b_x, hi.sigma, name, cfg), lo, hi, tol=cfg.locate_tol,
                             slope=slope)
    if why:
        return f"{name}: location stopped: {why}"
    end = bif.admissible_end(lo, hi)
    if key and end.multipliers is None:  # a border's multipliers; a's where the differences straddle a kink
        lin, _ = prob.linearize(end.x[:-1], end.x[-1], cfg.period)
        smooth = lin is not None and lin.kink <= cfg.smooth_tol
        end.multipliers = bif.sorted_multipliers(lin.Jv if smooth else a.lin.Jv)
    return bif.make_edge(name, lo, hi, period=cfg.period, s0=a.s, maps=prob.maps - maps0,
                         multiplier_tol=cfg.multiplier_tol, smooth_tol=cfg.smooth_tol)


def _events_between(prob: MapProblem, a: _Node, b: _Node, cfg: _Settings) -> tuple[list[Edge], list[str]]:
    """Locate every test function that changes sign between consecutive nodes a and b."""
    sb = float(a.t @ (b.x - a.x))
    events: list[Edge] = []
    notes: list[str] = []
    for name in bif.crossings(a.tests, b.tests):
        hi = Trial(sb, b.tests[name], b.x, bif.sorted_multipliers(b.lin.Jv), b.lin.kink)
        out = _locate(prob, a, b.x, hi, name, cfg)
        (events if isinstance(out, Edge) else notes).append(out)
    return sorted(events, key=lambda ev: ev.s), notes


def continue_branch(problem: MapProblem | Callable[[np.ndarray, float], StepEval], v0: Any, p0: float, *,
                    p_range: tuple[float, float], ds: float = 1e-2, ds_min: float = 1e-6, ds_max: float = 1e-1,
                    direction: int = 1, max_points: int = 200, period: int = 1, tol: float = 1e-10,
                    max_iter: int = 8, locate_tol: float = 1e-8, detect: bool = True, stop_at_border: bool = True,
                    multiplier_tol: float = 1e-4, smooth_tol: float = 1e-2, max_events: int | None = None,
                    tail_points: int = 0) -> Branch:
    """Follow the branch of fixed points of ``S^period`` through (v0, p0), first towards ``direction`` in p.

    problem: a :class:`MapProblem` or a bare step callable. v0 need only be near a fixed point at p0: it is
    corrected at fixed p0 first. ds, ds_min, ds_max: arclength steps in (v, p); a step grows by 1.5 after a
    corrector of at most 3 iterations (the chord-Broyden corrector's usual count from an O(ds^2) predictor error
    down to tol), shrinks by 0.7 after one of 6 or more, halves when it fails; below ds_min the branch ends.
    tol: max-abs residual of the corrector. locate_tol: bracket width to which each edge is located. detect:
    watch the test functions (the border where the map fails is located regardless). stop_at_border: end the
    branch where a margin crosses 0 with the map still defined (beyond it the orbit is not a motion of the
    hybrid model). multiplier_tol, smooth_tol: see :func:`mjgait.gait.bifurcation.make_edge`. max_events: end the
    branch ("max_events") ``tail_points`` points after the point past which that many edges were located.

    Ends: "p_range" (the last point is on the bound), "max_points", "map failed: <failure key>" (the border is
    located as an edge), "border: <margin key>", "ds_min: ..." or "start failed: ..." (no points). Sign changes
    of a test function are seen between consecutive points only: two zeros within one step cancel, so ds_max
    bounds how close two edges of one kind can be told apart. Invalid arguments raise ValueError."""
    prob = problem if isinstance(problem, MapProblem) else MapProblem(problem)
    v0, lo, hi = _check_inputs(v0, p0, p_range, ds, ds_min, ds_max, direction, max_points, period)
    cfg = _Settings(int(period), tol, max_iter, locate_tol, multiplier_tol, smooth_tol)
    maps0 = prob.maps
    node = _start(prob, v0, float(p0), direction, cfg)
    if isinstance(node, str):
        return Branch([], [], f"start failed: {node}", cfg.period, prob.maps - maps0)
    nodes, events, notes = [node], [], []
    end, failed, ds_failed = "max_points", None, math.nan
    while len(nodes) < max_points:
        new, sol = _advance(prob, node, ds, cfg)
        if new is None:
            failed, ds_failed = (sol, ds) if sol.failure else (failed, ds_failed)
            ds *= 0.5
            if ds < ds_min:
                end = _end_at_failure(prob, node, failed, ds_failed, cfg, events, notes)
                break
            continue
        bound = hi if new.x[-1] > hi else (lo if new.x[-1] < lo else None)
        if bound is not None:
            new = _to_bound(prob, node, new, bound, cfg) if node.x[-1] != bound else None
            if new is None:
                end = "p_range"
                break
        if detect:
            found, dropped = _events_between(prob, node, new, cfg)
            notes += dropped
            cut = next((i for i, ev in enumerate(found) if ev.kind == "border"), None) if stop_at_border else None
            events += found if cut is None else found[:cut + 1]
            if cut is not None:
                end = f"border: {found[cut].constraint}"
                break
        nodes.append(new)
        node, failed = new, None
        tail_points -= max_events is not None and len(events) >= max_events
        if tail_points < 0:
            end = "max_events"
            break
        if bound is not None:
            end = "p_range"
            break
        its = sol.iterations
        ds = min(1.5 * ds, ds_max) if its <= 3 else (max(0.7 * ds, ds_min) if its >= 6 else ds)
    return Branch([n.point() for n in nodes], events, end, cfg.period, prob.maps - maps0, notes)


def _border_key(failed: Solve, margins: dict[str, float]) -> str | None:
    """The margin that ends the branch where the map fails: the failure key when it names a margin, else the
    margin most negative in the failed evaluation (a check whose name differs from the failure's); None when no
    margin is known to have crossed 0 (then the admissibility of the step itself is located)."""
    if failed.failure in margins:
        return failed.failure
    crossed = {k: m for k, m in (failed.e.margins if failed.e else {}).items() if m < 0.0 and margins.get(k, 0) > 0}
    return min(crossed, key=crossed.get) if crossed else None


def _end_at_failure(prob: MapProblem, a: _Node, failed: Solve | None, ds_failed: float, cfg: _Settings,
                    events: list[Edge], notes: list[str]) -> str:
    """The branch cannot step on from a: where the map failed, locate the border (by the margin that crossed 0,
    see :func:`_border_key`, else by the admissibility of the step itself) and append it to events."""
    if failed is None or not math.isfinite(ds_failed):
        return f"ds_min: the corrector did not converge beyond p={a.x[-1]:.9g}"
    key = _border_key(failed, a.e.margins)
    name = f"border:{key or failed.failure}"
    if key is None or a.e.margins[key] <= 0.0:
        a.tests = {**a.tests, name: 1.0}
    out = _locate(prob, a, a.x + ds_failed * a.t, Trial(ds_failed, None), name, cfg)
    (events if isinstance(out, Edge) else notes).append(out)
    return f"map failed: {failed.failure}"
