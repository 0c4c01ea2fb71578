"""Floquet multipliers: central differences with a smoothness check, and both engines at push-off 15.4 N s.

At push-off 15.4 N s (crouch 0, no hip spring) the analytic no-slip heel strike needs
a tangential impulse 2.09 times the normal one. With the MuJoCo feet's old friction
coefficient 2 the heel slid, the step map had a stick-slip kink 5e-7 from the fixed
point, and the forward-difference multipliers (3.08, against the analytic 0.85) came
from one side of it. With friction 10 (models/walker.xml) both engines agree.
"""

from types import SimpleNamespace

import numpy as np

from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.gait.continuation import find_gait
from mjgait.gait.solve import FLOQUET_SMOOTH_TOL, floquet, solve_gait
from mjgait.walker.params import WalkerParams

LOW_PUSHOFF = WalkerParams(pushoff_Ns=15.4)


def _map(fun):
    return lambda v: SimpleNamespace(ok=True, v_end=fun(np.asarray(v, dtype=float)))


def test_floquet_is_central_and_checks_smoothness():
    A = np.array([[0.5, 0.2, 0.0], [-0.1, 0.3, 0.4], [0.0, 0.1, -0.2]])
    mult, J, mismatch = floquet(_map(lambda v: A @ v + 0.5 * v**2), np.zeros(3))
    np.testing.assert_allclose(J, A, atol=1e-9)  # central: the quadratic term cancels
    np.testing.assert_allclose(np.sort(np.abs(mult)), np.sort(np.abs(np.linalg.eigvals(A))), atol=1e-9)
    assert mismatch < FLOQUET_SMOOTH_TOL
    # a kink through the point (slope 1 on one side, 3 on the other): flagged
    _, _, mismatch = floquet(_map(lambda v: A @ v + np.array([np.abs(v[0]), 0.0, 0.0])), np.zeros(3))
    assert mismatch > 100 * FLOQUET_SMOOTH_TOL


def test_low_pushoff_engines_agree_on_stability():
    """Both engines stable, on smooth maps, largest |multiplier| within 0.02 (measured: 0.8496
    analytic, 0.8545 MuJoCo; at the nominal and crouched gaits the engines differ by at most
    0.0045, MuJoCo's first-order time-step error, so 0.02 leaves room yet fails on 3.08)."""
    an = find_gait(LOW_PUSHOFF, engine="analytic")
    mj = find_gait(LOW_PUSHOFF, engine="mujoco")
    for g in (an, mj):
        assert g.periodic and g.stable, (g.engine, g.reason, g.floquet_abs)
        assert g.measures["floquet_smooth"], (g.engine, g.measures["floquet_one_sided_mismatch"])
    assert abs(max(an.floquet_abs) - max(mj.floquet_abs)) < 0.02, (an.floquet_abs, mj.floquet_abs)


def test_sliding_heel_strike_is_flagged():
    """With the old friction 2 the heel slides at 15.4 N s: the MuJoCo map's stick-slip kink next
    to the fixed point is detected and reported, not passed off as a multiplier."""
    an = find_gait(LOW_PUSHOFF, engine="analytic")
    # one thread: step_many's thread engines have their own models, which would keep friction 10
    eng = MujocoEngine(threads=1)
    c = eng.controller(LOW_PUSHOFF)
    for leg in ("left", "right"):
        i = c.wm.ids[leg]
        c.model.geom_friction[[i.arc, i.toe], 0] = 2.0
    g = solve_gait(LOW_PUSHOFF, an.fixed_point, engine=eng, jacobian=an.jacobian, record=False)
    assert g.fixed_point is not None, g.reason
    assert g.measures["floquet_smooth"] is False, g.measures
    assert "not smooth" in g.reason
