"""Branch switching at a period doubling: from a located flip to the period-2 branch.

At a flip of ``S^k`` the period-``2k`` orbit is born along the critical eigenvector: the seed is the flip point
plus or minus a small multiple of it, corrected onto ``S^{2k}(v, p) = v`` with ``p`` free, and then continued
with :func:`mjgait.gait.arclength.continue_branch` (period ``2k``). The side of the flip on which the orbit
exists (super- or subcritical) comes out of that solve rather than being guessed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mjgait.gait.arclength import MapProblem, branch_tangent, continue_branch, correct
from mjgait.gait.bifurcation import Edge, json_complex, json_number, sorted_multipliers

__all__ = ["PeriodDoubling", "switch_period_doubling"]


@dataclass
class PeriodDoubling:
    """The period-2k branch born at a located flip of ``S^k``.

    orbit: the two points of the period-2k orbit found next to the flip (v and ``S^k(v)``), at parameter p, or
    None (then ``reason`` says why). multipliers, stable: of ``S^(2k)`` there. side: sign of p - flip.value
    (the side of the flip on which the period-2k orbit exists). branch: its continuation (an
    :class:`mjgait.gait.arclength.Branch`). maps: all step maps used, the continuation's included."""

    flip: Edge
    orbit: tuple[np.ndarray, np.ndarray] | None
    p: float
    multipliers: np.ndarray | None
    stable: bool
    side: int
    branch: Any
    maps: int
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        num = json_number
        return {"flip": self.flip.to_dict(), "p": num(self.p), "stable": bool(self.stable), "side": self.side,
                "orbit": None if self.orbit is None else [[num(x) for x in w] for w in self.orbit],
                "multipliers": json_complex(self.multipliers),
                "branch": None if self.branch is None else self.branch.to_dict(),
                "maps": self.maps, "reason": self.reason}


def _flip_geometry(lin: Any, x_star: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d, c) at a flip: d = (e, 0) with e the unit eigenvector of multiplier -1, and c the unit normal of the
    amplitude hyperplane: d less its component along the period-k branch tangent."""
    w, V = np.linalg.eig(lin.Jv)
    e = np.real(V[:, np.argmin(np.abs(w + 1.0))])
    d = np.append(e / np.linalg.norm(e), 0.0)
    ep = np.zeros(x_star.size)
    ep[-1] = 1.0
    t1 = branch_tangent(lin.matrix(), ep)
    c = d - (d @ t1) * t1
    return d, c / np.linalg.norm(c)


def switch_period_doubling(problem: Any, flip: Edge, *, p_range: tuple[float, float], h: float = 1e-3,
                           tol: float = 1e-10, max_iter: int = 12, **continue_kw: Any) -> PeriodDoubling:
    """Start the period-2k branch at a located period doubling of ``S^k`` and continue it.

    problem: a :class:`mjgait.gait.arclength.MapProblem` or a bare step callable. At the flip the period-2k
    orbits branch off along the critical eigenvector e (multiplier -1) with p changing only at second order, so
    the seed is the flip point moved by ±h along (e, 0), corrected by Newton on ``S^(2k)(v, p) - v = 0`` with p
    free and the amplitude held on the hyperplane through the seed whose normal is (e, 0) less its component along
    the period-k branch (that branch meets the hyperplane only far away, so Newton cannot fall back onto it). The
    side of the flip (super- or subcritical) comes out of the correction instead of being guessed: +h is tried,
    then -h, then both with h/4. A solution counts when ``S^k(v)`` differs from v by more than a quarter of the
    amplitude (not the period-k point again). continue_kw go to ``continue_branch`` (ds, ds_max, max_points...)."""
    if flip.kind != "period_doubling":
        raise ValueError(f"branch switching needs a period_doubling edge, got {flip.kind!r}")
    prob = problem if isinstance(problem, MapProblem) else MapProblem(problem)
    maps0, k = prob.maps, flip.period
    x_star = np.append(flip.v, flip.value)
    lin, why = prob.linearize(x_star[:-1], x_star[-1], k)
    if lin is None:
        return PeriodDoubling(flip, None, flip.value, None, False, 0, None, prob.maps - maps0, f"map fails: {why}")
    d, c = _flip_geometry(lin, x_star)
    for amp in (h, -h, 0.25 * h, -0.25 * h):
        seed = x_star + amp * d
        slin, _ = prob.linearize(seed[:-1], seed[-1], 2 * k)
        if slin is None:
            continue
        sol = correct(prob, seed, c, float(c @ seed), slin.matrix(), period=2 * k, tol=tol, max_iter=max_iter)
        if sol.x is None:
            continue
        partner = prob.evaluate(sol.x[:-1], sol.x[-1], k)
        if partner.ok and np.max(np.abs(partner.v_next - sol.x[:-1])) > 0.25 * abs(amp):
            break
    else:
        return PeriodDoubling(flip, None, flip.value, None, False, 0, None, prob.maps - maps0,
                              "no period-2 orbit found next to the flip")
    p2 = float(sol.x[-1])
    side = 1 if p2 >= flip.value else -1
    branch = continue_branch(prob, sol.x[:-1], p2, p_range=p_range, direction=side, period=2 * k, tol=tol,
                             **continue_kw)
    if branch.points:
        lam, stable = branch.points[0].multipliers, branch.points[0].stable
    else:
        plin, _ = prob.linearize(sol.x[:-1], p2, 2 * k)
        lam = None if plin is None else sorted_multipliers(plin.Jv)
        stable = lam is not None and bool(np.max(np.abs(lam)) < 1.0)
    return PeriodDoubling(flip, (sol.x[:-1].copy(), partner.v_next.copy()), p2, lam, stable, side, branch,
                          prob.maps - maps0)
