"""A parametrised hybrid step map as a continuation problem: one step with its margins, and its differences.

:class:`MapProblem` wraps ``step(v, p) -> StepEval`` (the next state and the signed margins of the hybrid model's
guards and admissibility checks), composes it over a period, and forms its Jacobians in (v, p): the problem's
``jacobian`` hook, or central finite differences (which also give the margins' gradients and the forward/backward
mismatch that tells where the map is not smooth), or forward ones for a map marked ``smooth``.
:mod:`mjgait.gait.arclength` continues its fixed points.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["StepEval", "Linearization", "MapProblem"]

@dataclass
class StepEval:
    """One step: ``v_next`` (None when it failed), the margins (name -> signed margin, positive = admissible),
    and the failure key ("" when ok)."""

    v_next: np.ndarray | None
    margins: dict[str, float] = field(default_factory=dict)
    failure: str = ""

    @property
    def ok(self) -> bool:
        return self.v_next is not None and not self.failure


@dataclass
class Linearization:
    """``dS^k/dv`` (n, n), ``dS^k/dp`` (n,), the margins' gradients in (v, p) (central differences only), and
    ``kink``: the largest forward/backward difference-quotient mismatch relative to the column's scale (0 for the
    analytic hook, NaN for forward differences: not checked): O(eps) where the map is smooth, O(1) across a kink."""

    Jv: np.ndarray
    Jp: np.ndarray
    dm: dict[str, np.ndarray] = field(default_factory=dict)
    kink: float = 0.0

    def matrix(self) -> np.ndarray:
        """``d(S^k(v, p) - v)/d(v, p)``, n x (n + 1)."""
        return np.hstack([self.Jv - np.eye(self.Jv.shape[0]), self.Jp[:, None]])


@dataclass
class MapProblem:
    """The step map and how to differentiate it.

    step(v, p) -> StepEval. jacobian(v, p) -> (dS/dv, dS/dp) of one step, optional: without it, central
    differences with relative step ``eps`` (one-sided where one side fails). maps counts step evaluations.
    Period k composes k steps; its margins are the minimum of each margin over the k steps. smooth: the map is
    smooth to round-off between its borders, so the branch's nodes take forward differences and a predictor
    step whose corrector does not contract is cut without a fresh Jacobian (see the module docstring)."""

    step: Callable[[np.ndarray, float], StepEval]
    jacobian: Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]] | None = None
    eps: float = 1e-6
    maps: int = 0
    smooth: bool = False

    def compose(self, v: np.ndarray, p: float, period: int = 1) -> tuple[StepEval, list[np.ndarray]]:
        """``S^period(v, p)`` and the states visited: v, S(v), ... up to the last one reached."""
        states = [np.asarray(v, dtype=float)]
        margins: dict[str, float] = {}
        for _ in range(period):
            try:
                e = self.step(states[-1], p)
            except ArithmeticError as exc:
                e = StepEval(None, {}, f"arithmetic error: {exc}")
            self.maps += 1
            for key, m in e.margins.items():
                margins[key] = min(margins.get(key, math.inf), float(m))
            if not e.ok or not np.all(np.isfinite(e.v_next)):
                return StepEval(None, margins, e.failure or "non-finite state"), states
            states.append(np.asarray(e.v_next, dtype=float))
        return StepEval(states[-1], margins), states

    def evaluate(self, v: np.ndarray, p: float, period: int = 1) -> StepEval:
        return self.compose(v, p, period)[0]

    def linearize(self, v: np.ndarray, p: float, period: int = 1, base: StepEval | None = None,
                  forward: bool = False) -> tuple[Linearization | None, str]:
        """The Jacobians of ``S^period`` at (v, p) (base: the evaluation there, when known), or (None, the
        failure key) where a step failed. forward: forward differences (backward for a column whose forward
        step fails), no kink check (``kink`` NaN)."""
        if self.jacobian is not None:
            e, states = self.compose(v, p, period - 1)
            if not e.ok:
                return None, e.failure
            Jv, Jp = np.eye(len(v)), np.zeros(len(v))
            for x in states:
                A, b = self.jacobian(x, p)
                Jv, Jp = np.asarray(A, dtype=float) @ Jv, np.asarray(A, dtype=float) @ Jp + np.asarray(b, float)
            return Linearization(Jv, Jp), ""
        return self._differences(np.append(v, p), period, base, forward)

    def _differences(self, x: np.ndarray, period: int, base: StepEval | None,
                     forward: bool = False) -> tuple[Linearization | None, str]:
        """Central differences of the state and the margins in each of (v, p) (``forward``: one-sided only);
        one-sided for a column where one side fails; (None, the failure key) where both do."""
        base = base if base is not None else self.evaluate(x[:-1], x[-1], period)
        if not base.ok:
            return None, base.failure
        keys, n = list(base.margins), base.v_next.size
        f0 = np.append(base.v_next, [base.margins[k] for k in keys])
        D, kink = np.empty((f0.size, x.size)), (math.nan if forward else 0.0)
        for j in range(x.size):
            h = self.eps * max(1.0, abs(x[j]))
            dx = h * np.eye(x.size)[j]
            ends = [self.evaluate(xt[:-1], xt[-1], period) for xt in ((x + dx,) if forward else (x + dx, x - dx))]
            if forward:  # the backward step only where the forward one fails
                ends.append(self.evaluate(x[:-1] - dx[:-1], x[-1] - dx[-1], period) if not ends[0].ok
                            else StepEval(None, {}, ""))
            plus, minus = (np.append(e.v_next, [e.margins.get(k, np.nan) for k in keys]) if e.ok else None
                           for e in ends)
            if plus is None and minus is None:
                return None, ends[0].failure or ends[1].failure
            if plus is not None and minus is not None:
                D[:, j] = (plus - minus) / (2.0 * h)
                mismatch = np.abs((plus[:n] - f0[:n]) - (f0[:n] - minus[:n])) / h
                kink = max(kink, float(np.max(mismatch) / (1.0 + np.max(np.abs(D[:n, j])))))
            else:
                D[:, j] = (plus - f0) / h if plus is not None else (f0 - minus) / h
        return Linearization(D[:n, :-1], D[:n, -1].copy(), {k: D[n + i] for i, k in enumerate(keys)}, kink), ""
