"""One Newton solver for square nonlinear systems ``F(x) = 0`` whose evaluations can fail.

It serves both the periodic-gait search (``F(v) = S(v) - v`` on the step map, see
:mod:`mjgait.gait.solve`) and the held-target studies (``F(x)`` = relative error
of the held measures as a function of the adjusted parameters, see
:mod:`mjgait.studies.machinery.targets`). The Jacobian ``dF/dx`` is a given estimate or
finite differences (forward; backward where the forward point fails, at a
boundary of the domain), then Broyden rank-one updates; a backtracking line
search and a stagnation test are options.

``fun(x)`` returns an :class:`Evaluation`: ``F`` (n,) or None when the evaluation
failed (with its status and reason), and a ``payload`` the caller wants back (the
step or the gait record at that point).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjgait.walker.results import Status

__all__ = ["Evaluation", "NewtonResult", "newton", "fd_jacobian"]


@dataclass
class Evaluation:
    """``F(x)``: the residual (n,), or None with the status and reason of the failure."""

    F: np.ndarray | None
    status: str = Status.OK
    reason: str = ""
    payload: Any = None

    @property
    def ok(self) -> bool:
        return self.F is not None


@dataclass
class NewtonResult:
    """Outcome of :func:`newton`.

    status: "ok", or the failing evaluation's status, or "not_converged".
    x: the last accepted iterate; residual: max-abs of F there.
    trace: one dict per iteration: residual, line-search factor ``alpha``, evaluations used.
    jacobian: the estimate of dF/dx at the last iterate (None when none was formed).
    last: the evaluation at ``x`` (its payload is the caller's).
    """

    status: str
    x: np.ndarray
    residual: float
    iterations: int
    reason: str = ""
    trace: list[dict[str, float]] = field(default_factory=list)
    jacobian: np.ndarray | None = None
    n_evals: int = 0
    last: Evaluation | None = None


def fd_jacobian(fun: Callable[[np.ndarray], Evaluation], x: np.ndarray, base: Evaluation,
                eps: np.ndarray) -> tuple[np.ndarray | None, int, Evaluation | None]:
    """Forward differences of ``fun`` at ``x`` (``base`` = fun(x)), step ``eps[j]`` per column;
    backward differences for a column whose forward point fails. Returns (J, evaluations used,
    the failing evaluation or None)."""
    n = x.size
    J = np.empty((base.F.size, n))
    used = 0
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = eps[j]
        e = fun(x + dx)
        used += 1
        if e.ok:
            J[:, j] = (e.F - base.F) / eps[j]
            continue
        e = fun(x - dx)
        used += 1
        if not e.ok:
            return None, used, e
        J[:, j] = (base.F - e.F) / eps[j]
    return J, used, None


def newton(fun: Callable[[np.ndarray], Evaluation], x0: np.ndarray, *, tol: float, max_iter: int,
           eps: float | np.ndarray, jacobian: np.ndarray | None = None, max_halvings: int = 10,
           require_decrease: bool = True, broyden_always: bool = False,
           project: Callable[[np.ndarray, np.ndarray], np.ndarray | Evaluation] | None = None,
           stagnation_window: int | None = 4, first: Evaluation | None = None) -> NewtonResult:
    """Solve ``F(x) = 0`` by Newton's method.

    tol: converged when max|F| <= tol. eps: finite-difference steps (scalar or per
    component). jacobian: a first estimate of dF/dx. max_halvings: backtracking
    halvings of the step when the trial fails (or, with ``require_decrease``, does
    not lower max|F|). broyden_always: Broyden-update the Jacobian after every step;
    otherwise only after a full step that halved the residual, with fresh finite
    differences after any other step. project(x_new, x): maps a trial into the
    domain (e.g. parameter bounds) or returns an :class:`Evaluation` that stops the
    solve. stagnation_window: stop when the residual has not halved over that many
    iterations. first: ``fun(x0)`` when the caller has it already.
    """
    x = np.asarray(x0, dtype=float).copy()
    e = first if first is not None else fun(x)
    evals = 0 if first is not None else 1
    if not e.ok:
        return NewtonResult(e.status, x, math.inf, 0, e.reason, n_evals=evals, last=e)
    F = e.F
    res = float(np.max(np.abs(F)))
    trace = [{"iteration": 0, "residual": res, "alpha": 0.0, "maps": evals}]
    A = None if jacobian is None else np.array(jacobian, dtype=float)
    steps = np.broadcast_to(np.asarray(eps, dtype=float), x.shape)
    for it in range(1, max_iter + 1):
        if res <= tol:
            return NewtonResult(Status.OK, x, res, it - 1, trace=trace, jacobian=A, n_evals=evals, last=e)
        if A is None:
            A, used, bad = fd_jacobian(fun, x, e, steps)
            evals += used
            if A is None:
                return NewtonResult(bad.status, x, res, it, "evaluation failed while forming the Jacobian", trace,
                                    n_evals=evals, last=bad)
        try:
            dx = -np.linalg.solve(A, F)
        except np.linalg.LinAlgError:
            return NewtonResult(Status.NOT_CONVERGED, x, res, it, "singular Newton matrix", trace, A, evals, e)
        if not np.all(np.isfinite(dx)):
            return NewtonResult(Status.NOT_CONVERGED, x, res, it, "non-finite Newton step", trace, A, evals, e)
        alpha = 1.0
        accepted = False
        et = e
        for _ in range(max_halvings + 1):
            xt = x + alpha * dx
            if project is not None:
                xt = project(xt, x)
                if isinstance(xt, Evaluation):
                    return NewtonResult(xt.status, x, res, it, xt.reason, trace, A, evals, xt)
            et = fun(xt)
            evals += 1
            if et.ok:
                rest = float(np.max(np.abs(et.F)))
                if not require_decrease or rest < res or rest <= tol:
                    accepted = True
                    break
            alpha *= 0.5
        if not accepted:
            if not et.ok and not require_decrease:
                return NewtonResult(et.status, x, res, it, et.reason, trace, A, evals, et)
            return NewtonResult(Status.NOT_CONVERGED if et.ok else et.status, x, res, it,
                                "line search found no decrease", trace, A, evals, e)
        s = xt - x
        if broyden_always or (alpha == 1.0 and rest < 0.5 * res):
            ss = float(s @ s)
            if ss > 0.0:
                A = A + np.outer((et.F - F) - A @ s, s) / ss
        else:
            A = None
        x, e, F, res = xt, et, et.F, rest
        trace.append({"iteration": it, "residual": res, "alpha": alpha, "maps": evals})
        if stagnation_window and it >= stagnation_window and res > 0.5 * trace[-1 - stagnation_window]["residual"]:
            return NewtonResult(Status.NOT_CONVERGED, x, res, it, f"Newton stagnated at residual {res:.2e}",
                                trace, A, evals, e)
    if res <= tol:
        return NewtonResult(Status.OK, x, res, max_iter, trace=trace, jacobian=A, n_evals=evals, last=e)
    return NewtonResult(Status.NOT_CONVERGED, x, res, max_iter, f"residual {res:.2e} after {max_iter} iterations",
                        trace, A, evals, e)
