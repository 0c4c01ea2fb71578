"""Newton and Floquet for a costly step map: one-sided differences, the two-sided check only in doubt.

For an engine whose step map costs as much as a MuJoCo simulation of a step, what a gait costs is
the number of maps. :func:`mjgait.gait.solve.solve_gait` uses :func:`newton_floquet` where the
engine declares ``capabilities.floquet_one_sided`` and the search starts with a Jacobian estimate
(the seeding engine's at the same parameters, or a neighbour's):

* Newton takes full steps with that estimate; the map at each new iterate is formed together with
  its ``n`` forward-difference maps (one batch through ``step_many``, which may run them in
  parallel), so the Floquet Jacobian of the first iterate of residual <= ``floquet_at`` is ready
  when that map is, and one more Newton step with it reaches the fixed point;
* the forward-difference Jacobian gives the multipliers unless the map may not be smooth there:
  the backward maps are added (the central difference and the one-sided check of
  :func:`mjgait.gait.solve.floquet`, bit for bit) when a margin of the step map
  (``StepResult.margins``) would cross 0 within :data:`BORDER_STEPS` difference steps, the
  perturbed maps differ from the base map in their events or margins, or the forward Jacobian
  differs from the start's estimate by more than :data:`REFERENCE_TOL` (relative);
* anything else (a failed map, a step that does not lower the residual, a singular matrix) hands
  over to the plain Newton of :func:`mjgait.gait.solve.newton_fixed_point` from the last accepted
  iterate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mjgait.gait.newton import Evaluation, NewtonResult
from mjgait.walker.results import Status, StepResult

__all__ = ["REFERENCE_TOL", "BORDER_STEPS", "combine_differences", "needs_two_sided", "newton_floquet",
           "OneSidedOutcome"]

#: largest relative difference ``max|J - J_ref| / max(1, max|J|)`` of the forward-difference Jacobian
#: from the start's estimate for which the forward differences alone are trusted. The engines'
#: Jacobians at the same gait differ by the MuJoCo time-step error, up to ~1e-2 relative at the nominal,
#: 10 and 22.5 deg crouch and 15.4 N s push-off gaits; a one-sided difference across a stick-slip
#: kink of the heel strike differs by O(1) (multiplier 3.08 against 0.85), so 0.05 separates the two.
REFERENCE_TOL = 5e-2
#: a margin of the base map that the difference steps' change of it would bring to 0 within this
#: many difference steps puts a border of the map (a switch of its events or contacts) within reach
#: of the backward side: the two-sided check is made
BORDER_STEPS = 10.0


def combine_differences(base: StepResult, rps: list[StepResult], rms: list[StepResult] | None, eps: float
                        ) -> tuple[np.ndarray | None, np.ndarray | None, float | None]:
    """Multipliers, Jacobian and one-sided mismatch from the forward maps ``rps`` and (when given)
    the backward maps ``rms`` at ``eps`` around ``base`` (:func:`mjgait.gait.solve.floquet`'s central
    differences are this with both; forward differences alone when ``rms`` is None: mismatch None)."""
    n = len(rps)
    J = np.empty((n, n))
    mismatch: float | None = 0.0 if rms is not None else None
    diff = np.zeros((n, n))
    for j in range(n):
        rp = rps[j]
        rm = rms[j] if rms is not None else None
        if rm is None:
            if not rp.ok:
                return None, None, None
            J[:, j] = (rp.v_end - base.v_end) / eps
        elif rp.ok and rm.ok:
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


def needs_two_sided(base: StepResult, rps: list[StepResult], J: np.ndarray | None,
                    reference: np.ndarray | None) -> bool:
    """Whether the forward differences ``rps`` at ``base`` leave the map's smoothness in doubt (see the
    module docstring): a failed forward map, other events or margins than the base map's, a margin
    within :data:`BORDER_STEPS` difference steps of 0, or ``J`` far from ``reference``."""
    if J is None or reference is None or not all(r.ok for r in rps):
        return True
    names = [e[0] for e in base.events]
    if any([e[0] for e in r.events] != names or set(r.margins) != set(base.margins) for r in rps):
        return True
    for k, m0 in base.margins.items():
        change = max(abs(r.margins[k] - m0) for r in rps)
        if not np.isfinite(m0) or abs(m0) <= BORDER_STEPS * change:
            return True
    ref = np.asarray(reference, dtype=float)
    return float(np.max(np.abs(J - ref))) > REFERENCE_TOL * max(1.0, float(np.max(np.abs(J))))


@dataclass
class OneSidedOutcome:
    """What :func:`newton_floquet` reached: ``nr`` (Newton to the Floquet iterate, or the state to hand
    over from), and, where the Floquet Jacobian was formed, ``floquet`` = (multipliers, J, mismatch),
    ``smooth`` (True where the forward differences were trusted; None where the two-sided mismatch
    decides) and ``maps`` (the difference maps it took: ``n`` or ``2n``, not counted in ``nr.trace``)."""

    nr: NewtonResult
    floquet: tuple | None = None
    smooth: bool | None = None
    maps: int = 0
    #: Newton stopped on the happy path's first deviation: the plain Newton goes on from ``nr``
    hand_over: bool = False


def newton_floquet(fun: Callable[[np.ndarray], Evaluation], many: Callable[[list[np.ndarray]], list[StepResult]],
                   v0: np.ndarray, jacobian: np.ndarray, *, floquet_at: float, tol: float, max_iter: int,
                   strict: bool, eps: float = 1e-6) -> OneSidedOutcome:
    """Newton on ``fun`` (``F = S(v) - v``, payload the step) from ``v0`` with the estimate ``jacobian`` of
    dS/dv, each new iterate mapped in one batch with its forward differences, to the first iterate of
    residual <= ``floquet_at``, where the Floquet Jacobian is formed (see the module docstring)."""
    x = np.asarray(v0, dtype=float).copy()
    n = x.size
    eye = np.eye(n)
    dvs = [eps * eye[j] for j in range(n)]
    e = fun(x)
    evals = 1
    res = float(np.max(np.abs(e.F))) if e.ok else np.inf
    trace = [{"iteration": 0, "residual": res, "alpha": 0.0, "maps": evals}]
    J = np.asarray(jacobian, dtype=float)
    fwd: list[StepResult] | None = None

    def state(it: int, hand_over: bool) -> OneSidedOutcome:
        status = Status.OK if e.ok and res <= floquet_at else (e.status if not e.ok else Status.NOT_CONVERGED)
        nr = NewtonResult(status, x, res, it, "" if e.ok else e.reason, trace, J, evals, e)
        return OneSidedOutcome(nr, hand_over=hand_over)

    it = 0
    while e.ok and res > floquet_at:
        if it >= max_iter:
            return state(it, True)
        try:
            dx = -np.linalg.solve(J - eye, e.F)
        except np.linalg.LinAlgError:
            return state(it, True)
        if not np.all(np.isfinite(dx)):
            return state(it, True)
        xt = x + 1.0 * dx
        rs = many([xt] + [xt + dv for dv in dvs])
        evals += 1  # the difference maps count as Newton's where their Jacobian is Newton's, else as Floquet's
        r = rs[0]
        if not r.ok:
            return state(it, True)
        et = Evaluation(r.v_end - xt, payload=r)
        rest = float(np.max(np.abs(et.F)))
        if not (rest < res or rest <= tol) or (strict and rest > 0.5 * res):
            return state(it, True)  # the plain Newton decides (line search, stagnation, failure)
        it += 1
        x, e, res, fwd = xt, et, rest, rs[1:]
        if res > floquet_at:
            evals += n
            _, Jf, _ = combine_differences(r, fwd, None, eps)
            if Jf is None:
                trace.append({"iteration": it, "residual": res, "alpha": 1.0, "maps": evals})
                return state(it, True)
            J = Jf
        trace.append({"iteration": it, "residual": res, "alpha": 1.0, "maps": evals})
    if not e.ok:
        return state(it, True)
    base = e.payload
    if fwd is None:  # the start itself is the Floquet iterate
        fwd = many([x + dv for dv in dvs])
    out = state(it, False)
    mult, Jf, mismatch = combine_differences(base, fwd, None, eps)
    if not needs_two_sided(base, fwd, Jf, jacobian):
        out.floquet, out.smooth, out.maps = (mult, Jf, mismatch), True, n
        return out
    bwd = many([x - dv for dv in dvs])
    mult, Jc, mismatch = combine_differences(base, fwd, bwd, eps)
    out.floquet, out.maps = (mult, Jc, mismatch), 2 * n  # smooth: the caller's check of the mismatch
    return out
