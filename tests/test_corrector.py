"""The continuation walk's corrector: Newton with full steps only (no line search).

A walk to a far point (find_gait from the nominal gait) shortens its step where a corrector fails, so
its corrector need not backtrack: near an edge the backtracking corrector spent up to 11 maps an
iteration on tiny steps and failed all the same. These tests pin the option on a map whose Newton
iteration is known in closed form, and that the walk (and only the walk) uses it.
"""

from types import SimpleNamespace

import numpy as np

import mjgait.gait.continuation as continuation
from mjgait.gait.solve import newton_fixed_point
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

C = np.array([0.1, -0.2, 0.3])


def _counted(fun):
    calls = []

    def step(v):
        calls.append(np.array(v))
        return SimpleNamespace(ok=True, v_end=fun(np.asarray(v, dtype=float)))

    return step, calls


def _atan_map(v):
    # S(v) = v - atan(v - C): the fixed point C; Newton on atan overshoots from |v - C| > 1.39
    # (the full step lands farther out), and converges from inside that
    return v - np.arctan(v - C)


def test_full_steps_only_fail_where_a_line_search_is_needed():
    start = C + 3.0
    step, calls = _counted(_atan_map)
    damped = newton_fixed_point(step, start, tol=1e-12)
    assert damped.status == Status.OK and np.max(np.abs(damped.x - C)) < 1e-12
    assert min(t["alpha"] for t in damped.trace[1:]) < 1.0  # it did backtrack
    step, calls = _counted(_atan_map)
    full = newton_fixed_point(step, start, tol=1e-12, line_search=False)
    assert full.status == Status.NOT_CONVERGED
    # the start, 3 forward differences and the one full step that did not lower the residual
    assert len(calls) == 5 and full.iterations == 1
    np.testing.assert_array_equal(full.x, start)


def test_full_steps_only_change_nothing_inside_the_contraction_region():
    start = C + 0.5
    runs = []
    for line_search in (True, False):
        step, calls = _counted(_atan_map)
        runs.append((newton_fixed_point(step, start, tol=1e-12, line_search=line_search), calls))
    (a, ca), (b, cb) = runs
    assert a.status == b.status == Status.OK
    assert all(t["alpha"] == 1.0 for t in a.trace[1:])
    np.testing.assert_array_equal(a.x, b.x)  # the same iterates, bit for bit
    assert len(ca) == len(cb) and all(np.array_equal(x, y) for x, y in zip(ca, cb, strict=True))


def test_the_walk_corrects_without_a_line_search_and_the_answer_with_one(monkeypatch):
    seen = []
    real = continuation.solve_gait

    def spy(params, guess, **kw):
        seen.append((kw.get("with_floquet", True), kw.get("line_search", True)))
        return real(params, guess, **kw)

    monkeypatch.setattr(continuation, "solve_gait", spy)
    g = continuation.find_gait(WalkerParams(crouch_deg=6.0), engine="analytic")
    assert g.periodic and g.stable
    walk = [ls for fl, ls in seen if not fl]
    assert len(walk) >= 3 and not any(walk)  # every corrector of the walk: full steps only
    assert seen[-1] == (True, True)  # the gait at the requested point: Newton with its line search
