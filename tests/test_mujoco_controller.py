"""The MuJoCo gait controller and engine: locks, push-off impulse, snapshots, slip, agreement."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mjgait.engines.analytic.engine import AnalyticEngine
from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.gait.measures import compute_measures
from mjgait.gait.solve import newton_fixed_point
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import ENERGY_KEYS, Status

P0 = WalkerParams()
#: a nominal section state near the periodic gait (the analytic fixed point to 1e-8,
#: rounded; the tests only need a realistic state)
V0 = np.array([0.35808861, -1.45058503, -0.82325462])


@pytest.fixture(scope="module")
def engine() -> MujocoEngine:
    return MujocoEngine()


@pytest.fixture(scope="module")
def nominal_step(engine: MujocoEngine):
    return engine.step(V0, P0, record=True)


def _single_support(engine: MujocoEngine, params: WalkerParams, v: np.ndarray):
    ctrl = engine.controller(params)
    qpos, qvel, _ = engine.full_state(v, params)
    ctrl.reset_to(qpos, qvel, "right")
    return ctrl


def test_locks_hold_under_load(engine: MujocoEngine) -> None:
    # Single support in a 22.5 deg crouch (the largest knee torque of the studies) for
    # 0.3 s, swing knee free: the locked knee and both locked ankles must stay within
    # 1 mrad of their lock angles (the limit; the default solref bends 114 mrad).
    p = P0.replace(crouch_deg=22.5)
    ctrl = _single_support(engine, p, np.array([0.30, -1.3, -0.8]))
    m, d, wm = ctrl.model, ctrl.data, ctrl.wm
    st, sw = wm.ids["right"], wm.ids["left"]
    worst = 0.0
    for _ in range(3000):
        mujoco.mj_step(m, d)
        worst = max(worst, abs(d.qpos[st.knee_q] + p.crouch_rad), abs(d.qpos[st.ankle_q]),
                    abs(d.qpos[sw.ankle_q]))
    assert d.ncon >= 1  # still standing on the stance foot
    assert worst <= 1e-3, f"lock deflection {worst * 1e3:.4f} mrad"


def test_pushoff_equals_exact_constrained_impulse(engine: MujocoEngine, mj_exact) -> None:
    # The one-step push-off's velocity change against the exact impulse response with
    # the four locks, [[M, Dc'], [Dc, 0]] [dq; rho] = [J' P u; 0]: within 0.5 % (the
    # issue's limit) in the M-norm-free 2-norm over all 8 velocities.
    ctrl = _single_support(engine, P0, V0)
    m, d, wm = ctrl.model, ctrl.data, ctrl.wm
    for leg in ("right", "left"):
        ctrl.lock_knee(leg)
        ctrl.set_foot_contact(leg, arc=False, toe=False)
    mujoco.mj_forward(m, d)
    po = ctrl.apply_pushoff("right", P0.pushoff_Ns)
    mujoco.mj_forward(m, d)  # positions are unchanged by the instantaneous push-off
    np.testing.assert_array_equal(d.qpos, po["qpos_before"])
    M = mj_exact.mass_matrix(wm, d)
    J = mj_exact.point_jacobian(wm, d, wm.ids["right"].foot, po["point"])
    rho = P0.pushoff_Ns * po["direction"][[0, 2]]
    exact, _ = mj_exact.velocity_change(M, mj_exact.lock_jacobian(wm), J.T @ rho)
    err = np.linalg.norm(po["dqvel"] - exact) / np.linalg.norm(exact)
    assert err <= 5e-3, f"push-off velocity change off by {err * 100:.3f} %"
    # the direction points from the contact point at the hip
    hip = np.array([d.qpos[wm.rootx_q], 0.0, d.qpos[wm.rootz_q]])
    u = (hip - po["point"]) / np.linalg.norm(hip - po["point"])
    np.testing.assert_allclose(po["direction"], u, atol=1e-12)


def test_heel_strike_is_the_exact_plastic_impact(engine: MujocoEngine, mj_exact) -> None:
    # One step after touch-down the MuJoCo velocities equal the exact plastic impact
    # (leading contact point fixed, locks) to 2e-3 rad/s or m/s: what is left is one
    # step of gravity (g dt = 1e-3 m/s) and the rolling that follows.
    eng = MujocoEngine(engine.options.__class__(settle_steps=0))
    r = eng.step(V0, P0, record=False)
    assert r.ok, r.reason
    ctrl = eng.controller(P0)
    m, d, wm = ctrl.model, ctrl.data, ctrl.wm
    mujoco.mj_forward(m, d)
    M = mj_exact.mass_matrix(wm, d)
    x, z = wm.arc_lowest_xz(d.qpos, "left")
    D = np.vstack([mj_exact.point_jacobian(wm, d, wm.ids["left"].foot, np.array([x, 0.0, z])),
                   mj_exact.lock_jacobian(wm)])
    v_exact, lam = mj_exact.velocity_change(M, D, M @ d.qvel)
    assert -lam[1] > 0.0  # a pushing (compressive) normal impulse
    mujoco.mj_step(m, d)
    assert np.max(np.abs(d.qvel - v_exact)) <= 2e-3


def test_rerun_from_snapshot_is_bit_exact(engine: MujocoEngine) -> None:
    # Snapshot mid-swing, run through a contact switch and a lock switch, restore, rerun:
    # identical to the last bit (the snapshot has EQ_ACTIVE, WARMSTART and the model fields).
    ctrl = _single_support(engine, P0, V0)
    m, d = ctrl.model, ctrl.data
    for _ in range(500):
        mujoco.mj_step(m, d)
    snap = ctrl.snapshot()

    def run() -> np.ndarray:
        for k in range(600):
            if k == 200:
                ctrl.lock_knee("left")
                ctrl.set_foot_contact("right", arc=False, toe=True)
            mujoco.mj_step(m, d)
        return np.concatenate([d.qpos, d.qvel, d.qacc_warmstart])

    a = run()
    ctrl.restore(snap)
    b = run()
    np.testing.assert_array_equal(a, b)
    # and the whole step map: two calls give the same bits
    r1 = engine.step(V0, P0, record=False)
    r2 = engine.step(V0, P0, record=False)
    np.testing.assert_array_equal(r1.v_end, r2.v_end)


def test_step_events_slip_and_result_fields(nominal_step) -> None:
    r = nominal_step
    assert r.ok, r.reason
    names = [e for e, _ in r.events]
    assert names == ["knee_strike", "toe", "heel_strike"]
    # the rolling stance foot slips by at most 0.1 mm per step (issue's limit)
    assert r.extra["stance_slip_m"] <= 1e-4
    assert r.extra["n_unlocalised_events"] == 0
    assert set(ENERGY_KEYS) <= set(r.energy_J)
    e = r.energy_J
    assert e["pushoff_swing_leg"] + e["pushoff_body"] == pytest.approx(e["pushoff"])
    assert r.q.shape == r.qd.shape == (r.t.size, 6)
    assert np.all(np.diff(r.t) > 0)
    # events are localised by sub-stepping: at knee strike the swing knee flexion is the
    # crouch angle (0) to 1e-9 rad; at heel strike the sole is within 1 um of the floor
    i_ks = int(np.argmin(np.abs(r.t - r.t_knee_strike_s)))
    assert abs(r.t[i_ks] - r.t_knee_strike_s) < 1e-12
    assert abs(r.q[i_ks, 4] - r.q[i_ks, 5]) < 1e-9
    assert r.step_time_s == pytest.approx(r.t[-1], abs=1e-12)


def test_one_step_agrees_with_the_analytic_engine(nominal_step) -> None:
    # From the same section state, the two engines' next section states agree to 1e-3
    # (MuJoCo's first-order integration at dt = 1e-4 gives ~4e-4), the step time to 1 ms
    # and every energy to 1 % (the gait-level limits are 5 %).
    r = nominal_step
    a = AnalyticEngine().step(V0, P0, record=False)
    np.testing.assert_allclose(r.v_end, a.v_end, atol=1e-3)
    assert r.step_time_s == pytest.approx(a.step_time_s, abs=1e-3)
    assert r.step_length_m == pytest.approx(a.step_length_m, abs=1e-3)
    for k in ENERGY_KEYS:
        assert r.energy_J[k] == pytest.approx(a.energy_J[k], rel=1e-2), k


def test_failure_is_reported_not_raised(engine: MujocoEngine) -> None:
    # a section state whose stance contact lies off the arc has no configuration
    r = engine.step(np.array([1.2, -1.0, 0.0]), P0, record=False)
    assert r.status == Status.INVALID_STATE and r.v_end is None
    # a far too slow stance leg falls back: no heel strike ahead, the hip turns back
    r = engine.step(np.array([0.35, -0.05, 0.0]), P0, record=False)
    assert not r.ok and r.status in (Status.HIP_BACKWARDS, Status.FALL, Status.NO_HEEL_STRIKE)


@pytest.mark.slow
def test_nominal_mujoco_gait_is_periodic_and_agrees(engine: MujocoEngine) -> None:
    # Newton on the MuJoCo map from the analytic fixed point, then the limits:
    # 1 % speed / step length / frequency, 1 deg dKFS, 1 mm clearance, 5 % energies.
    nr = newton_fixed_point(lambda v: engine.step(v, P0, record=False), V0, tol=1e-9)
    assert nr.status == Status.OK, nr.reason
    mj = compute_measures(engine.step(nr.x, P0, record=True))
    an = compute_measures(AnalyticEngine().step(V0, P0, record=True))
    for k in ("speed_m_s", "step_length_m", "step_frequency_steps_s"):
        assert mj[k] == pytest.approx(an[k], rel=1e-2), k
    assert mj["delta_kfs_deg"] == pytest.approx(an["delta_kfs_deg"], abs=1.0)
    assert mj["foot_clearance_mm"] == pytest.approx(an["foot_clearance_mm"], abs=1.0)
    for k in ENERGY_KEYS:
        assert mj["energy_J"][k] == pytest.approx(an["energy_J"][k], rel=5e-2), k


def test_crouched_step_flexes_the_swing_knee_and_agrees(engine: MujocoEngine) -> None:
    # At 22.5 deg crouch the swing knee starts with a small flexing acceleration; if the
    # stance contact were not fully supporting at the start, the knee would stay locked
    # (dKFS 0 instead of 4 deg). From the analytic fixed point (rounded), one step must
    # knee-strike at the analytic time (1 ms) and land within 2e-3 of its section state.
    p = P0.replace(crouch_deg=22.5)
    v = np.array([0.0933565, -1.44664191, -0.87210504])
    r = engine.step(v, p, record=True)
    a = AnalyticEngine().step(v, p, record=False)
    assert r.ok, r.reason
    assert r.t_knee_strike_s == pytest.approx(a.t_knee_strike_s, abs=1e-3)
    flex = r.q[:, 4] - r.q[:, 5]
    assert np.degrees(flex.max()) - 22.5 > 3.0
    np.testing.assert_allclose(r.v_end, a.v_end, atol=2e-3)


def test_rolling_contact_never_drops_out(engine: MujocoEngine) -> None:
    # The stance foot's contact must be present at every step of single support (it
    # once dropped out every 6-14 steps and made the step map jump by 1e-4).
    ctrl = _single_support(engine, P0, V0)
    m, d = ctrl.model, ctrl.data
    dropped = 0
    for _ in range(4000):
        mujoco.mj_step(m, d)
        dropped += d.ncon == 0
    assert dropped == 0
