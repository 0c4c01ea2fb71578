"""Newton with forward-difference batches and the one-sided Floquet Jacobian (mjgait.gait.onesided).

Synthetic maps with a known fixed point and Jacobian check which differences are formed and when the
two-sided check is made; the MuJoCo engine checks that its gait is today's central-difference one.
"""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from mjgait.engines.base import EngineCapabilities
from mjgait.gait.newton import Evaluation
from mjgait.gait.onesided import BORDER_STEPS, REFERENCE_TOL, needs_two_sided, newton_floquet
from mjgait.gait.solve import solve_gait
from mjgait.walker.params import WalkerParams

A = np.array([[0.5, 0.2, 0.0], [-0.1, 0.3, 0.4], [0.0, 0.1, -0.2]])
VSTAR = np.array([0.3, -1.4, -0.8])


def _smooth(v, margin_offset=1.0):
    d = np.asarray(v, dtype=float) - VSTAR
    return SimpleNamespace(ok=True, status="ok", v_end=VSTAR + A @ d + 0.5 * d**2, events=[("heel_strike", 1.0)],
                           margins={"m": margin_offset + d[0]}, t=np.zeros(0))


def _counted(fn):
    calls = []

    def many(vs):
        calls.append(len(vs))
        return [fn(v) for v in vs]

    return many, calls


def _fun(fn):
    def f(v):
        r = fn(v)
        return Evaluation(r.v_end - v, payload=r)

    return f


def test_forward_batches_reach_the_fixed_point_with_n_difference_maps():
    """A smooth map, the start 1e-4 off, the reference 0.1 % off A: one batch (the iterate and its 3 forward
    maps) reaches residual <= 1e-6, whose forward differences are trusted (smooth True, 3 Floquet maps).
    The forward Jacobian is A to O(eps) (the quadratic term over eps 1e-6): within 1e-5."""
    many, calls = _counted(_smooth)
    out = newton_floquet(_fun(_smooth), many, VSTAR + 1e-4, A * 1.001, floquet_at=1e-6, tol=1e-11, max_iter=25,
                         strict=True)
    assert not out.hand_over and out.nr.residual <= 1e-6
    assert calls == [4] and out.maps == 3 and out.smooth is True
    assert out.floquet[2] is None  # no backward maps: no one-sided mismatch
    np.testing.assert_allclose(out.floquet[1], A, atol=1e-5)


def test_far_reference_or_a_near_border_adds_the_backward_maps():
    """At the fixed point, a reference Jacobian 0.2 off (> REFERENCE_TOL relative) or a margin within BORDER_STEPS
    difference steps of 0 puts smoothness in doubt: the backward maps are formed, the Jacobian is central (A
    within 1e-9: the quadratic term cancels) and the mismatch is measured."""
    assert 0.2 > REFERENCE_TOL
    many, calls = _counted(_smooth)
    out = newton_floquet(_fun(_smooth), many, VSTAR.copy(), A + 0.2, floquet_at=1e-6, tol=1e-11, max_iter=25,
                         strict=False)
    assert out.maps == 6 and out.smooth is None and out.floquet[2] is not None
    np.testing.assert_allclose(out.floquet[1], A, atol=1e-9)

    def near(v):
        return _smooth(v, margin_offset=0.5 * BORDER_STEPS * 1e-6)

    many, calls = _counted(near)
    out = newton_floquet(_fun(near), many, VSTAR.copy(), A, floquet_at=1e-6, tol=1e-11, max_iter=25, strict=False)
    assert out.maps == 6 and calls == [3, 3], calls
    many, calls = _counted(_smooth)  # the same start without the border: forward differences alone
    out = newton_floquet(_fun(_smooth), many, VSTAR.copy(), A, floquet_at=1e-6, tol=1e-11, max_iter=25, strict=False)
    assert out.maps == 3 and calls == [3], calls


def test_needs_two_sided_on_changed_events_and_failed_maps():
    base = _smooth(VSTAR)
    ok = [_smooth(VSTAR + 1e-6 * e) for e in np.eye(3)]
    J = A.copy()
    assert not needs_two_sided(base, ok, J, A)
    other = [*ok[:2], SimpleNamespace(**vars(ok[2]))]
    other[2].events = [("knee_strike", 0.5), ("heel_strike", 1.0)]
    assert needs_two_sided(base, other, J, A)
    failed = [*ok[:2], SimpleNamespace(ok=False, status="fall", v_end=None, events=[], margins={})]
    assert needs_two_sided(base, failed, J, A)
    assert needs_two_sided(base, ok, J, None)  # no reference: the two-sided check


class _Fake:
    """A smooth synthetic engine (kink optional) with step_many, for solve_gait."""

    name = "fake"
    newton_tol = 1e-11

    def __init__(self, one_sided: bool, kink: float = 0.0):
        self.capabilities = EngineCapabilities(newton_tol=1e-11, floquet_at_residual=1e-6, step_many=True,
                                               floquet_one_sided=one_sided)
        self.kink, self.maps = kink, 0

    def step(self, v, params, *, record=True, **opts):
        self.maps += 1
        r = _smooth(v)
        d = float(np.asarray(v)[0] - VSTAR[0])
        if self.kink:  # slope 1 + kink on the forward side of v*[0] only: one side of a piecewise map
            r.v_end = r.v_end + np.array([self.kink * max(d, 0.0), 0.0, 0.0])
        return r

    def step_many(self, vs, params, **opts):
        return [self.step(v, params, record=False) for v in vs]

    def initial_guess(self, params):
        return VSTAR.copy()


def test_solve_gait_one_sided_matches_central_with_fewer_maps():
    """Fixed points within 1e-9 (both reach residual <= 1e-11 on a map contracting by <= 0.6), multipliers
    within 1e-5 (forward against central differences over eps 1e-6 of a map with a unit second derivative),
    and at most 6 maps against today's 9 or more (start, batch of 4, final step)."""
    p = WalkerParams()
    ref, new = _Fake(False), _Fake(True)
    g0 = solve_gait(p, VSTAR + 1e-4, engine=ref, jacobian=A * 1.001, record=False)
    g1 = solve_gait(p, VSTAR + 1e-4, engine=new, jacobian=A * 1.001, record=False)
    assert g0.stable and g1.stable
    np.testing.assert_allclose(g1.fixed_point, g0.fixed_point, atol=1e-9)
    np.testing.assert_allclose(g1.floquet_abs, g0.floquet_abs, atol=1e-5)
    assert g1.measures["floquet_smooth"] is True and g1.measures["floquet_one_sided_mismatch"] is None
    assert new.maps <= 6 < ref.maps, (new.maps, ref.maps)
    assert g1.trace[-1]["maps"] == new.maps  # the trace counts every map


def test_solve_gait_one_sided_flags_a_kink():
    """A kink of slope 3 on the forward side at the fixed point (the start): the forward Jacobian is far from the
    reference (the smooth side's), so the backward maps are added and the map is reported as not smooth."""
    g = solve_gait(WalkerParams(), VSTAR.copy(), engine=_Fake(True, kink=3.0), jacobian=A, record=False)
    assert g.measures["floquet_smooth"] is False
    assert "not smooth" in g.reason


def test_analytic_engine_keeps_central_differences():
    from mjgait.engines.analytic.engine import AnalyticEngine
    from mjgait.engines.mujoco import CAPABILITIES

    assert AnalyticEngine.capabilities.floquet_one_sided is False
    assert CAPABILITIES.floquet_one_sided is True


@pytest.mark.parametrize("params", [WalkerParams()])
def test_mujoco_one_sided_gait_is_the_central_one(params):
    """The MuJoCo gait from the analytic fixed point and Jacobian: fixed point within 1e-9 of the
    central-difference search's (both end at residual <= 1e-9 of a map contracting by ~0.26; measured
    3e-11), largest multiplier within 1e-3 (forward against central over eps 1e-6: measured 4e-5; the
    engines' own agreement limit is 0.02), in at most 6 maps against 9."""
    from mjgait.engines.mujoco.engine import MujocoEngine
    from mjgait.gait.continuation import find_gait

    ga = find_gait(params, engine="analytic")
    counts = {}
    gaits = {}
    for one_sided in (False, True):
        eng = MujocoEngine(threads=1)
        eng.capabilities = dataclasses.replace(MujocoEngine.capabilities, floquet_one_sided=one_sided)
        real = eng.step
        n = [0]

        def counting(*a, _real=real, _n=n, **k):
            _n[0] += 1
            return _real(*a, **k)

        eng.step = counting
        gaits[one_sided] = solve_gait(params, ga.fixed_point, engine=eng, jacobian=ga.jacobian, record=False)
        counts[one_sided] = n[0]
    g0, g1 = gaits[False], gaits[True]
    assert g0.stable and g1.stable and g1.measures["floquet_smooth"] is True
    np.testing.assert_allclose(g1.fixed_point, g0.fixed_point, atol=1e-9)
    assert abs(max(g1.floquet_abs) - max(g0.floquet_abs)) < 1e-3
    assert counts[True] <= 6 < counts[False], counts
