"""The push-off with duration in the compiled MuJoCo loop (mjgait.engines.mujoco.push_kernel) against the
reference Python hook (perturb.LateStancePushoff), step by step from the same state.

Tolerance 1e-12 (absolute on states in m and rad, m/s and rad/s; relative on impulses, work and energies):
the two apply the same force through the same mj_applyFT, but the force direction's norm and the small
matrix-vector products of the readouts are summed in another order than numpy's BLAS, which moves the
force by an ulp now and then; over the ~1500 forced steps of a 150 ms push-off that moved the end state by
5e-14 (measured), 20x inside the tolerance.
"""

import numpy as np
import pytest

from mjgait.walker.params import WalkerParams

TOL = 1e-12


@pytest.fixture(scope="module")
def start():
    from mjgait.engines.registry import resolve_engine
    from mjgait.gait.continuation import find_gait

    p = WalkerParams()
    eng = resolve_engine("mujoco")
    # the analytic fixed point: a walking start state for MuJoCo (the engines agree to 1e-3 there)
    qpos, qvel, _ = eng.full_state(find_gait(p, engine="analytic").fixed_point, p)
    return p, eng.controller(p), qpos, qvel


def _both(start, T, direction=None):
    from mjgait.engines.mujoco.perturb import LateStancePushoff
    from mjgait.engines.mujoco.push_kernel import KernelPushoff

    p, ctrl, qpos, qvel = start
    outs = []
    for ref, kind in ((True, LateStancePushoff), (False, KernelPushoff)):
        ctrl._python_pushoff = ref
        try:
            out = ctrl.run_step(qpos, qvel, "right", p.pushoff_Ns, record=False, pushoff_duration_s=T,
                                pushoff_direction=direction)
        finally:
            ctrl._python_pushoff = False
        assert type(ctrl._push) is kind
        assert out.status == "ok", out.reason
        outs.append(out)
    return outs


@pytest.mark.parametrize("T,direction", [(0.01234, None), (0.1, None), (0.05, np.array([1.0, 0.0, 2.0]))])
def test_compiled_pushoff_matches_the_python_hook(start, T, direction):
    """12 ms lifts the stance foot (the force exceeds its load), 100 ms does not and heel strike comes
    before the prediction (a rest applied impulsively); a fixed direction; all within TOL."""
    ref, kern = _both(start, T, direction)
    np.testing.assert_allclose(kern.qpos_end, ref.qpos_end, rtol=0, atol=TOL)
    np.testing.assert_allclose(kern.qvel_end, ref.qvel_end, rtol=0, atol=TOL)
    assert kern.t_heel_strike == pytest.approx(ref.t_heel_strike, rel=0, abs=TOL)
    assert [e for e, _ in kern.events] == [e for e, _ in ref.events]
    a, b = ref.extra["pushoff_phase"], kern.extra["pushoff_phase"]
    assert a.keys() == b.keys()
    assert b["steps"] == a["steps"] > 0
    for key in a:
        if a[key] is None:
            assert b[key] is None, key
        else:
            np.testing.assert_allclose(np.asarray(b[key], float), np.asarray(a[key], float), rtol=TOL,
                                       atol=TOL * p_scale(a), err_msg=key)
    assert kern.energy_J.keys() == ref.energy_J.keys()
    for key, e in ref.energy_J.items():
        assert kern.energy_J[key] == pytest.approx(e, rel=TOL, abs=TOL * 100.0), key  # J, energies ~10-100 J


def p_scale(phase: dict) -> float:
    """The absolute scale of the summary's vectors (N s): the push-off impulse (components near 0
    are compared to it)."""
    return phase["delivered_Ns"] + phase["remaining_Ns"]


def test_without_duration_no_push_runs(start):
    p, ctrl, qpos, qvel = start
    out = ctrl.run_step(qpos, qvel, "right", p.pushoff_Ns, record=False)
    assert out.status == "ok" and ctrl._push is None and "pushoff_phase" not in out.extra
