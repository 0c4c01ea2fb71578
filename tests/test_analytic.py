"""Physics invariants of the analytic (TMT) engine and its periodic gaits.

Tolerances: the integrator runs at rtol 1e-10 / atol 1e-12 on states of order 1
(m, rad, rad/s), so quantities conserved by the exact equations drift by
O(1e-10) relative over one step; impulse maps are linear solves, exact to
O(1e-13). Each tolerance below leaves a factor 10-100 over what was measured
and is still orders of magnitude below any physical effect.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mjgait.engines.analytic.dynamics import (
    CONTACT_ARC,
    CONTACT_NONE,
    CONTACT_TOE,
    body_kinetic_energies,
    compiled_model,
    constraints,
    mass_force,
    potential_energy,
)
from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
from mjgait.engines.analytic.integrate import phase_rhs
from mjgait.gait.continuation import find_gait
from mjgait.gait.solve import solve_gait
from mjgait.walker.geometry import S1, S2, T1, T2, model_arrays, point_jac, point_pos, sole_lowest
from mjgait.walker.params import WalkerParams

ENGINE = AnalyticEngine()


@pytest.fixture(scope="module")
def nominal():
    g = find_gait(WalkerParams(), engine="analytic")
    assert g.periodic and g.stable, g.reason
    return g


@pytest.fixture(scope="module")
def spring_gait():
    g = find_gait(WalkerParams(hip_k_Nm_per_rad=2.0), engine="analytic")
    assert g.periodic, g.reason
    return g


class _Raw:
    """A step's recorded states: the integrator's exact states at the phases' starts and events, and
    samples of its continuous extension between them (7th order, within ~1e-10 of the solution)."""

    def __init__(self, step):
        self.t = step.t
        self.q = step.q
        self.qd = step.qd
        self.events = step.events
        self.t_toe_pivot_s = step.t_toe_pivot_s
        self.t_knee_strike_s = step.t_knee_strike_s
        self.energy_J = step.energy_J
        self.extra = step.extra


def _phases(step):
    """Index ranges of the recorded trajectory between impulsive events."""
    t = step.t
    cuts = [0]
    for name, te in step.events:
        if name in ("knee_strike", "toe"):
            i = int(np.searchsorted(t, te, side="left")) + 1  # the post-event row starts a phase
            cuts.append(i)
    cuts.append(len(t))
    return [(cuts[i], cuts[i + 1]) for i in range(len(cuts) - 1) if cuts[i + 1] - cuts[i] > 2]


def _total_energy(p, q, qd):
    model = compiled_model(model_arrays(p))
    return body_kinetic_energies(q, qd, model).sum() + potential_energy(q, model)


@pytest.mark.parametrize("which", ["nominal", "spring_gait"])
def test_energy_constant_in_single_support(which, request):
    g = request.getfixturevalue(which)
    st = _Raw(g.step)
    for i0, i1 in _phases(st):
        E = np.array([_total_energy(g.params, st.q[i], st.qd[i]) for i in range(i0, i1)])
        # total ~700 J; rtol 1e-10 integration -> ~1e-8 J drift measured; 1e-6 J allowed
        assert np.max(np.abs(E - E[0])) < 1e-6, (which, i0, i1, np.max(np.abs(E - E[0])))


def test_knee_strike_loses_energy_and_zeroes_knee_velocity(nominal):
    st = _Raw(nominal.step)
    tks = st.t_knee_strike_s
    idx = np.flatnonzero(st.t == tks)
    assert idx.size == 2, "pre- and post-impact states are both recorded at the knee strike"
    pre, post = idx
    assert abs(st.qd[post, T2] - st.qd[post, S2]) < 1e-12
    assert st.qd[pre, T2] - st.qd[pre, S2] < -1e-3  # it was extending before
    # the event function (flexion - crouch) is zero at the event time
    assert abs(st.q[pre, T2] - st.q[pre, S2] - nominal.params.crouch_rad) < 1e-10
    loss = _total_energy(nominal.params, st.q[pre], st.qd[pre]) - _total_energy(nominal.params, st.q[post],
                                                                                 st.qd[post])
    assert math.isclose(loss, st.energy_J["knee_strike_loss"], rel_tol=1e-9)


def test_event_functions_zero_at_event_times(nominal):
    st = _Raw(nominal.step)
    p = nominal.params
    m = model_arrays(p)
    for name, te in st.events:
        i = int(np.flatnonzero(st.t == te)[0])
        q = st.q[i]
        if name == "toe":
            assert abs(-q[S1] - p.toe_arc_angle_rad) < 1e-10
        elif name == "knee_peak":
            assert abs(st.qd[i, T2] - st.qd[i, S2]) < 1e-9
        elif name == "heel_strike":
            assert abs(sole_lowest(q, m.pa, m.pb, m.scalars, 1)[1]) < 1e-12
    assert st.events[-1][0] == "heel_strike"


def test_constraint_residuals(nominal):
    st = _Raw(nominal.step)
    p = nominal.params
    m = model_arrays(p)
    t_toe = st.t_toe_pivot_s
    t_ks = st.t_knee_strike_s
    i_toe = int(np.flatnonzero(st.t == t_toe)[0])
    toe_x = point_pos(st.q[i_toe], m.pa[m.row("toe", 0)], m.pb[m.row("toe", 0)])[0]
    worst = 0.0
    for tt, q, qd in zip(st.t, st.q, st.qd, strict=True):
        contact = CONTACT_TOE if tt > t_toe else CONTACT_ARC
        K0 = toe_x if tt > t_toe else p.foot_radius_m * st.q[0, S1]
        _, _, r = constraints(q, qd, m.pa, m.pb, m.scalars, contact, tt > t_ks, True, K0)
        worst = max(worst, float(np.max(np.abs(r))))
    assert worst <= 1e-9, worst
    assert st.extra["max_constraint_residual"] <= 1e-9


def test_heel_strike_impulse_map(nominal):
    """Angular momentum about the new contact is conserved; the leading contact stops."""
    st = nominal.step
    p = nominal.params
    m = model_arrays(p)
    y = st.extra["state_before_pushoff"]
    Q = y[:6]
    qd1 = st.extra["qd_after_pushoff"]
    qd2 = st.extra["qd_after_heel_strike"]
    xc, yc, kind = sole_lowest(Q, m.pa, m.pb, m.scalars, 1)
    assert kind == 0 and abs(yc) < 1e-12

    def ang_mom(qd):
        H = 0.0
        for i in range(7):
            r = point_pos(Q, m.body_a[i], m.body_b[i]) - np.array([xc, yc])
            v = point_jac(Q, m.body_a[i], m.body_b[i]) @ qd
            H += m.body_m[i] * (r[0] * v[1] - r[1] * v[0])
            if m.body_ang[i] >= 0:
                H += m.body_I[i] * qd[m.body_ang[i]]
        return H

    H1, H2 = ang_mom(qd1), ang_mom(qd2)
    assert abs(H2 - H1) <= 1e-10 * abs(H1), (H1, H2)
    # the leading foot rolls from rest: its contact (rolling constraint) velocity is zero
    rc = m.row("centre", 1)
    D = point_jac(Q, m.pa[rc], m.pb[rc]).copy()
    D[0, S2] += p.foot_radius_m
    assert np.max(np.abs(D @ qd2)) < 1e-12
    # knees stay locked through push-off and collision
    for qd in (qd1, qd2):
        assert abs(qd[T1] - qd[S1]) < 1e-12 and abs(qd[T2] - qd[S2]) < 1e-12
    # compressive leading impulse, trailing foot leaves the floor
    assert st.extra["heel_normal_impulse_Ns"] > 0
    assert st.extra["trailing_contact_vy_m_s"] > 0


def test_pushoff_impulse_map(nominal):
    """Push-off: M (qd+ - qd-) = J^T P u - Dc^T rho with the knee locks, |impulse| = P, at the hip."""
    st = nominal.step
    p = nominal.params
    m = model_arrays(p)
    y = st.extra["state_before_pushoff"]
    Q, qd0 = y[:6], y[6:]
    qd1 = st.extra["qd_after_pushoff"]
    M, _ = mass_force(Q, qd0, compiled_model(m))
    Dc, _, _ = constraints(Q, qd0, m.pa, m.pb, m.scalars, CONTACT_NONE, True, True, 0.0)
    u = st.extra["pushoff_direction"]
    cp = st.extra["pushoff_point"]
    assert math.isclose(np.linalg.norm(u), 1.0, rel_tol=1e-12)
    to_hip = Q[0:2] - cp
    assert np.allclose(u, to_hip / np.linalg.norm(to_hip), atol=1e-12)
    # generalized momentum change minus the applied impulse lies in the span of the lock rows
    toe = m.row("toe", 0)
    J = point_jac(Q, m.pa[toe], m.pb[toe])  # the nominal push-off is under the toe (toe pivot)
    assert st.t_toe_pivot_s is not None
    resid = M @ (qd1 - qd0) - J.T @ (p.pushoff_Ns * u)
    rho = np.linalg.lstsq(Dc.T, -resid, rcond=None)[0]
    assert np.max(np.abs(resid + Dc.T @ rho)) < 1e-9
    e = 0.5 * qd1 @ M @ qd1 - 0.5 * qd0 @ M @ qd0
    assert math.isclose(e, st.energy_J["pushoff"], rel_tol=1e-9)


def test_fixed_point_and_energy_balance(nominal):
    assert nominal.residual <= 1e-9
    r = ENGINE.step(nominal.fixed_point, nominal.params, record=False)
    assert np.max(np.abs(r.v_end - nominal.fixed_point)) <= 1e-9
    e = nominal.step.energy_J
    assert abs(e["pushoff"] - e["heel_strike_loss"] - e["knee_strike_loss"]) <= 1e-6
    assert math.isclose(e["pushoff_swing_leg"] + e["pushoff_body"], e["pushoff"], rel_tol=1e-12)


def test_fixed_point_converged_in_tolerance(nominal):
    """The rtol 1e-10 fixed point agrees with an rtol 1e-12 one within 1e-8."""
    fine = AnalyticEngine(StepOptions(rtol=1e-12, atol=1e-14))
    g = solve_gait(nominal.params, nominal.fixed_point, engine=fine, with_floquet=False, record=False)
    assert g.periodic
    assert np.max(np.abs(g.fixed_point - nominal.fixed_point)) <= 1e-8


def test_integrator_matches_scipy(nominal):
    """The compiled DOP853 phase agrees with SciPy's solve_ivp on the same right-hand side."""
    p = nominal.params
    model = compiled_model(model_arrays(p))
    st = nominal.step
    y0 = np.concatenate([st.q[0], st.qd[0]])
    K0 = p.foot_radius_m * st.q[0, S1]
    # compare at a recorded sample before the first event (knee peak at ~0.35 s)
    i = int(np.searchsorted(st.t, 0.2))
    assert st.events[0][1] > st.t[i]
    sol = solve_ivp(lambda t, y: phase_rhs(y, model, CONTACT_ARC, False, K0)[0], (0, st.t[i]), y0,
                    method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    assert np.max(np.abs(sol.y[:, -1] - np.concatenate([st.q[i], st.qd[i]]))) < 1e-8


def test_same_run_twice_is_identical(nominal):
    g2 = find_gait(WalkerParams(), engine="analytic")
    assert np.array_equal(g2.fixed_point, nominal.fixed_point)
    m1 = dict(nominal.measures)
    m2 = dict(g2.measures)
    assert m1 == m2
    assert np.array_equal(g2.step.q, nominal.step.q)


def test_stance_normal_force_positive(nominal):
    from mjgait.engines.analytic.integrate import event_values

    p = nominal.params
    model = compiled_model(model_arrays(p))
    st = nominal.step
    i1 = int(np.flatnonzero(st.t == st.t_knee_strike_s)[0])
    N = [event_values(np.concatenate([q, qd]), model, CONTACT_ARC, False, p.foot_radius_m * st.q[0, S1], 0.3)[4]
         for q, qd in zip(st.q[:i1], st.qd[:i1], strict=True)]
    # the stance leg carries roughly body weight (~780 N) in single support
    assert min(N) > 0.3 * p.total_mass_kg * p.gravity_m_s2


def test_compiled_and_scipy_drivers_agree(nominal):
    """The whole step map with SciPy's solve_ivp driving the same equations (an independent
    integrator and event locator) agrees with the compiled driver to the tolerance of both."""
    ref = AnalyticEngine(StepOptions(integrator="scipy"))
    r = ref.step(nominal.fixed_point, nominal.params, record=False)
    assert r.ok
    assert [e[0] for e in r.events] == [e[0] for e in nominal.step.events]
    # both at rtol 1e-10 over ~1 s: measured difference ~5e-11
    assert np.max(np.abs(r.v_end - nominal.fixed_point)) < 1e-8


@pytest.mark.parametrize("crouch", [0.0, 22.5, 28.0])
def test_swing_knee_never_extends_past_its_limit(crouch):
    """The swing knee's extension limit is the crouch angle. Near the largest crouch
    the knee's first acceleration is extending, so it must stay locked from the start
    (a knee strike at t = 0) rather than swing through its limit."""
    g = find_gait(WalkerParams(crouch_deg=crouch), engine="analytic")
    assert g.periodic, g.reason
    raw = _Raw(g.step)
    flex = raw.q[:, T2] - raw.q[:, S2]
    assert flex.min() >= g.params.crouch_rad - 1e-9
    if crouch == 28.0:
        assert g.step.events[0] == ("knee_strike", 0.0)
        assert g.measures["delta_kfs_deg"] == pytest.approx(0.0, abs=1e-9)
