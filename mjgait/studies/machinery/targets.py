"""Held-target points: adjust parameters so that held measures equal the reference gait's.

``F(x) = measures(x) / reference - 1`` over the adjusted parameters ``x``, solved by
the one Newton solver (:func:`mjgait.gait.newton.newton`) with:

* the Jacobian carried from the previous point of the branch, else forward finite
  differences with steps ``max(1e-3 |x|, 1e-3)`` (backward where the forward point
  has no stable gait);
* full steps (no line search: ``max_halvings=0``, ``require_decrease=False``) and a
  Broyden update after every step (``broyden_always``), no stagnation test;
* each trial clipped into the parameters' allowed range (``project``); a trial
  below a lower bound that the current point already sits on ends the point
  ("held measures need {a} < {lo}");
* at most 12 Newton steps.

Each evaluation is a full periodic-gait solve warm-started from the fixed point of
the current (last accepted) iterate.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mjgait.gait.newton import Evaluation, newton
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

__all__ = ["MAX_STEPS", "solve_targets"]

#: Newton steps per point
MAX_STEPS = 12

Caller = Callable[[dict[str, float], "list[float] | None", "dict[str, float] | None"], dict[str, Any]]


def _at(adjust: list[str], x: np.ndarray) -> dict[str, float]:
    return dict(zip(adjust, x.round(6).tolist(), strict=True))


def solve_targets(call: Caller, params: dict[str, float], carry: dict[str, Any] | None,
                  targets: dict[str, Any]) -> dict[str, Any]:
    """The record of one held-target point.

    ``call(params, guess, guess_params)`` solves one periodic gait (a record);
    ``carry``: the previous point's ``fixed_point``, ``params``, ``adjust`` values
    and ``jac``; ``targets``: ``hold``, ``adjust``, ``tol`` (relative) and
    ``reference`` (the held measures' values).
    """
    hold, adjust, tol = targets["hold"], targets["adjust"], float(targets["tol"])
    ref = np.array([targets["reference"][h] for h in hold], dtype=float)
    carry = carry or {}
    x0 = np.array(carry.get("adjust") or [params[a] for a in adjust], dtype=float)
    cur = {"guess": carry.get("fixed_point"), "gparams": carry.get("params")}
    trial = [False]  # the next evaluation is a Newton trial (becomes the current point if it succeeds)
    n_eval = [0]

    def fun(xv: np.ndarray) -> Evaluation:
        n_eval[0] += 1
        pv = {**params, **dict(zip(adjust, map(float, xv), strict=True))}
        rec = call(pv, cur["guess"], cur["gparams"])
        is_trial, trial[0] = trial[0], False
        if rec["status"] != Status.OK:
            return Evaluation(None, rec["status"], rec["reason"], (rec, np.array(xv)))
        if is_trial:
            cur.update(guess=rec["fixed_point"], gparams=pv, rec=rec)
        F = np.array([rec[h] for h in hold], dtype=float) / ref - 1.0
        return Evaluation(F, payload=(rec, np.array(xv)))

    first = fun(x0)
    rec0 = first.payload[0]
    if not first.ok:
        return dict(rec0, reason=f"at {_at(adjust, x0)}: {rec0['reason']}")
    cur.update(guess=rec0["fixed_point"], gparams={**params, **dict(zip(adjust, map(float, x0), strict=True))},
               rec=rec0)
    J = np.array(carry["jac"], dtype=float) if carry.get("jac") is not None else None
    if J is None and np.max(np.abs(first.F)) > tol:
        J = _fd_jacobian(fun, x0, first, adjust)
        if isinstance(J, str):
            return dict(rec0, status=Status.TARGET_NOT_REACHED, reason=J)

    def project(xn: np.ndarray, x: np.ndarray) -> np.ndarray | Evaluation:
        xn = xn.copy()
        for j, a in enumerate(adjust):  # stay within the parameter's allowed range
            lo, hi, lo_open, _ = WalkerParams.__dataclass_fields__[a].metadata["range"]
            if xn[j] < lo or (lo_open and xn[j] <= lo):
                if x[j] <= lo + 1e-12:
                    return Evaluation(None, Status.TARGET_NOT_REACHED,
                                      f"held measures need {a} < {lo:g} (lower bound of the parameter)")
                xn[j] = lo
            xn[j] = min(xn[j], hi)
        trial[0] = True
        return xn

    res = newton(fun, x0, tol=tol, max_iter=MAX_STEPS, eps=0.0, jacobian=J, max_halvings=0,
                 require_decrease=False, broyden_always=True, project=project, stagnation_window=None,
                 first=first)
    last = res.last
    rec = last.payload[0] if last is not None and last.payload is not None else rec0
    if res.status == Status.TARGET_NOT_REACHED:  # stopped by project: the current point's record
        return dict(cur["rec"], status=Status.TARGET_NOT_REACHED, reason=res.reason)
    if last is not None and not last.ok:  # a trial without a stable gait
        return dict(rec, status=Status.TARGET_NOT_REACHED,
                    reason=f"target search left the stable region at {_at(adjust, last.payload[1])}: "
                           f"{rec['reason']}")
    if res.reason == "singular Newton matrix":
        return dict(rec, status=Status.TARGET_NOT_REACHED, reason="singular Jacobian of the held measures")
    if res.status != Status.OK or res.iterations >= MAX_STEPS:
        # (a residual reached only by the last of the MAX_STEPS steps counts as not reached)
        return dict(rec, status=Status.TARGET_NOT_REACHED,
                    reason=f"held measures not within {tol:g} after {n_eval[0]} gait solves "
                           f"(max relative error {res.residual:.3g})")
    rec = dict(rec)
    rec.pop("_params", None)
    rec["adjusted"] = dict(zip(adjust, map(float, res.x), strict=True))
    rec["carry_jac"] = res.jacobian.tolist() if res.jacobian is not None else None
    rec["target_evaluations"] = n_eval[0]
    return rec


def _fd_jacobian(fun: Callable[[np.ndarray], Evaluation], x: np.ndarray, base: Evaluation,
                 adjust: list[str]) -> np.ndarray | str:
    """Finite differences, forward with steps max(1e-3 |x|, 1e-3), backward where the forward point fails;
    a failure message when both fail.

    Not :func:`mjgait.gait.newton.fd_jacobian`: that divides by the nominal step, this by the
    step as represented, ``(x + h) - x`` (and steps back to ``x - h``); the held-target studies'
    numbers are those of this quotient."""
    h = np.maximum(1e-3 * np.abs(x), 1e-3)
    J = np.empty((base.F.size, x.size))
    for j in range(x.size):
        for sign in (1.0, -1.0):
            xp = x.copy()
            xp[j] += sign * h[j]
            e = fun(xp)
            if e.ok:
                J[:, j] = (e.F - base.F) / (xp[j] - x[j])
                break
        else:
            return f"no stable gait near {adjust[j]}={x[j]:.6g} for the Jacobian"
    return J
