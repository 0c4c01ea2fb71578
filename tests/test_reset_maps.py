"""The analytic engine's impulse maps on their own, from arbitrary states of the real walker.

In the style of Drake's compass-gait tests: each map (knee strike, push-off, heel
strike) is applied to seeded random, physically plausible states (not a periodic
gait) with the walker's real, finite foot radius, and checked against momentum
balances written here from scratch: the body positions and velocities below are an
independent forward kinematics (hip plus thigh and shank unit vectors, from
WalkerParams), not the package's chain-point tables or constraint rows.

Tolerances: each map is one dense linear solve of size <= 10 on numbers of order
1-100 (kg, m, rad/s), exact to ~1e-14 relative; momenta are compared to 1e-10
relative to their scale (the sum of the magnitudes of their terms) and velocities
that must vanish to 1e-10 m/s or rad/s. A sign error changes these by O(0.1-1).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from mjgait.engines.analytic.dynamics import CONTACT_ARC, CONTACT_TOE, compiled_model
from mjgait.engines.analytic.engine import AnalyticEngine
from mjgait.engines.analytic.impacts import double_support, heel_strike, knee_strike, push_off
from mjgait.walker.geometry import model_arrays
from mjgait.walker.params import WalkerParams

SEEDS = range(4)
CROUCH_DEG = (0.0, 22.5)
REL = 1e-10  # relative tolerance of conserved momenta (see the module docstring)
ZERO = 1e-10  # velocities that must vanish (m/s, rad/s)


# --- independent kinematics -----------------------------------------------------------

def _u(p):
    return np.array([math.sin(p), -math.cos(p)])  # a segment's distal direction


def _w(p):
    return np.array([math.cos(p), math.sin(p)])  # its forward direction (d u / dp)


class Walker:
    """Bodies of WalkerParams ``p`` as (mass, inertia, leg, segment, ta, sa, sb): the body's CoM is
    ``hip + ta u(thigh) + sa u(shank) + sb w(shank)`` of ``leg`` (None: the upper body at the hip),
    and it turns with the leg's thigh (segment 0) or shank (1; the foot is rigid with the shank)."""

    def __init__(self, p: WalkerParams):
        self.p = p
        lt, ls = p.thigh_length_m, p.shank_length_m
        self.bodies = [(p.upper_body_mass_kg, 0.0, None, 0, 0.0, 0.0, 0.0)]
        for leg in (0, 1):
            self.bodies += [
                (p.thigh_mass_kg, p.thigh_inertia_kgm2, leg, 0, p.thigh_com_m, 0.0, 0.0),
                (p.shank_mass_kg, p.shank_inertia_kgm2, leg, 1, lt, p.shank_com_m, 0.0),
                (p.foot_mass_kg, p.foot_inertia_kgm2, leg, 1, lt, ls + p.foot_com_down_m, p.foot_com_forward_m),
            ]

    @staticmethod
    def angles(Q, leg):
        return Q[2 + 2 * leg], Q[3 + 2 * leg]

    def pos(self, Q, leg, ta, sa, sb):
        if leg is None:
            return Q[0:2].copy()
        t, s = self.angles(Q, leg)
        return Q[0:2] + ta * _u(t) + sa * _u(s) + sb * _w(s)

    def vel(self, Q, Qd, leg, ta, sa, sb):
        if leg is None:
            return Qd[0:2].copy()
        t, s = self.angles(Q, leg)
        td, sd = self.angles(Qd, leg)
        return Qd[0:2] + td * ta * _w(t) + sd * (sa * _w(s) - sb * _u(s))

    def sole_point(self, leg, arc_angle):
        """(ta, sa, sb) of the sole point at ``arc_angle`` (measured at the arc centre from straight down)."""
        p = self.p
        fwd = p.foot_centre_forward_m + p.foot_radius_m * math.sin(arc_angle)
        up = p.foot_centre_up_m - p.foot_radius_m * math.cos(arc_angle)
        return p.thigh_length_m, p.shank_length_m - up, fwd

    def rolling_contact(self, Q, leg):
        """The material point of ``leg``'s foot touching the floor when it rolls: under the arc centre."""
        return self.sole_point(leg, -self.angles(Q, leg)[1])

    def toe(self, leg):
        return self.sole_point(leg, self.p.toe_arc_angle_rad)

    def momenta(self, Q, Qd, about, legs=(None, 0, 1)):
        """Linear momentum (2,), angular momentum about the point ``about`` (absolute velocities),
        the scale of the latter (sum of its terms' magnitudes), kinetic energy: of the bodies of ``legs``."""
        P = np.zeros(2)
        H = scale = E = 0.0
        for m, inertia, leg, seg, ta, sa, sb in self.bodies:
            if leg not in legs:
                continue
            r = self.pos(Q, leg, ta, sa, sb) - about
            v = self.vel(Q, Qd, leg, ta, sa, sb)
            om = 0.0 if leg is None else self.angles(Qd, leg)[seg]
            P += m * v
            h_orb = m * (r[0] * v[1] - r[1] * v[0])
            H += h_orb + inertia * om
            scale += abs(h_orb) + abs(inertia * om)
            E += 0.5 * m * v @ v + 0.5 * inertia * om * om
        return P, H, scale, E


def _params(crouch_deg):
    return WalkerParams(crouch_deg=crouch_deg)


def _locked_state(rng, p, s1_range):
    """Q with both knees at the crouch angle, stance shank in ``s1_range``, swing thigh ahead."""
    c = p.crouch_rad
    s1 = rng.uniform(*s1_range)
    t2 = rng.uniform(0.05, 0.45)
    return np.array([rng.uniform(-0.2, 0.2), rng.uniform(0.85, 1.0), s1 + c, s1, t2, t2 - c])


def _hip_velocity_for_contact_at_rest(wk, Q, Qd, point):
    """Hip velocity (2,) that puts the stance-foot material point ``point`` at rest."""
    Qd = Qd.copy()
    Qd[0:2] = 0.0
    return -wk.vel(Q, Qd, 0, *point)


def _single_support_state(seed, p, contact):
    """Stance foot rolling (or on its toe) at rest, stance knee locked, swing knee at the crouch angle
    and extending (as at a knee strike)."""
    rng = np.random.default_rng(seed)
    wk = Walker(p)
    Q = _locked_state(rng, p, (-0.3, 0.3) if contact == CONTACT_ARC else (-0.6, -0.42))
    Qd = np.zeros(6)
    Qd[2] = Qd[3] = rng.uniform(-1.5, -0.3)
    Qd[4] = rng.uniform(-1.0, 2.0)
    Qd[5] = Qd[4] + rng.uniform(3.0, 8.0)  # knee flexion rate thigh - shank < 0: extending
    point = wk.rolling_contact(Q, 0) if contact == CONTACT_ARC else wk.toe(0)
    Q[1] -= wk.pos(Q, 0, *point)[1]  # the stance contact on the floor
    Qd[0:2] = _hip_velocity_for_contact_at_rest(wk, Q, Qd, point)
    if contact == CONTACT_ARC:
        centre = wk.pos(Q, 0, p.thigh_length_m, p.shank_length_m - p.foot_centre_up_m, p.foot_centre_forward_m)
        K0 = centre[0] + p.foot_radius_m * Q[3]
    else:
        K0 = wk.pos(Q, 0, *point)[0]
    return wk, Q, Qd, point, K0


def _double_support_state(seed, p):
    """Both knees locked, trailing (stance) leg behind, leading leg ahead, arbitrary velocities."""
    rng = np.random.default_rng(100 + seed)
    Q = _locked_state(rng, p, (-0.55, -0.3))
    Q[4] = rng.uniform(0.25, 0.45)
    Q[5] = Q[4] - p.crouch_rad
    Qd = np.zeros(6)
    Qd[0:2] = rng.uniform(0.8, 1.5), rng.uniform(-0.6, 0.2)
    Qd[2] = Qd[3] = rng.uniform(-2.0, -0.8)
    Qd[4] = Qd[5] = rng.uniform(-2.0, 0.5)
    return Walker(p), Q, Qd


def _assert_conserved(before, after, what):
    _, H0, s0, _ = before
    _, H1, s1, _ = after
    assert abs(H1 - H0) <= REL * max(s0, s1), (what, H0, H1)


# --- knee strike ------------------------------------------------------------------------

@pytest.mark.parametrize("contact", [CONTACT_ARC, CONTACT_TOE])
@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_knee_strike_conserves_swing_leg_angular_momentum_about_the_hip(seed, crouch, contact):
    """The knee-lock impulse is internal to the swing leg (thigh, shank, foot); the only other
    impulse on that leg is the hip joint's reaction, which acts at the hip. With H_A the leg's
    angular momentum about the moving hip A in absolute velocities, dH_A/dt = tau_A - v_A x p_leg;
    the second term is bounded, so over the instant of the impact Delta H_A = (impulse moments
    about A) = 0. (The stance contact and stance knee impulses act on the rest of the walker.)"""
    p = _params(crouch)
    wk, Q, Qd, _, K0 = _single_support_state(seed, p, contact)
    qd, _, _ = knee_strike(Q, Qd, compiled_model(model_arrays(p)), contact, K0)
    hip = Q[0:2]
    _assert_conserved(wk.momenta(Q, Qd, hip, legs=(1,)), wk.momenta(Q, qd, hip, legs=(1,)), "swing leg about hip")


@pytest.mark.parametrize("contact", [CONTACT_ARC, CONTACT_TOE])
@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_knee_strike_conserves_angular_momentum_about_the_stance_contact(seed, crouch, contact):
    """The whole walker: the knee impulse is internal, the stance contact's acts at the contact point."""
    p = _params(crouch)
    wk, Q, Qd, point, K0 = _single_support_state(seed, p, contact)
    qd, _, _ = knee_strike(Q, Qd, compiled_model(model_arrays(p)), contact, K0)
    c = wk.pos(Q, 0, *point)
    _assert_conserved(wk.momenta(Q, Qd, c), wk.momenta(Q, qd, c), "walker about the stance contact")


@pytest.mark.parametrize("contact", [CONTACT_ARC, CONTACT_TOE])
@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_knee_strike_stops_the_knee_and_loses_the_kinetic_energy_it_reports(seed, crouch, contact):
    p = _params(crouch)
    wk, Q, Qd, point, K0 = _single_support_state(seed, p, contact)
    qd, loss, residual = knee_strike(Q, Qd, compiled_model(model_arrays(p)), contact, K0)
    assert abs(qd[4] - qd[5]) < ZERO  # swing knee: no relative velocity
    assert abs(qd[2] - qd[3]) < ZERO  # stance knee still locked
    assert np.max(np.abs(wk.vel(Q, qd, 0, *point))) < ZERO  # stance contact still at rest
    e0, e1 = wk.momenta(Q, Qd, Q[0:2])[3], wk.momenta(Q, qd, Q[0:2])[3]
    assert loss > 0.0
    assert loss == pytest.approx(e0 - e1, rel=1e-9, abs=1e-12)
    assert residual < 1e-12  # the state satisfies the held constraints (its K0 is exact)


# --- push-off ---------------------------------------------------------------------------

@pytest.mark.parametrize("contact", [CONTACT_ARC, CONTACT_TOE])
@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_push_off_changes_linear_momentum_by_the_impulse(seed, crouch, contact):
    """No foot is constrained and the knee locks are internal: Delta p = P u exactly, with u
    pointing from the push-off point (the trailing toe, or the arc point under its centre) to the hip."""
    p = _params(crouch)
    wk, Q, Qd = _double_support_state(seed, p)
    qd, u, cp, _ = push_off(Q, Qd, p, compiled_model(model_arrays(p)), contact)
    point = wk.rolling_contact(Q, 0) if contact == CONTACT_ARC else wk.toe(0)
    c = wk.pos(Q, 0, *point)
    np.testing.assert_allclose(cp, c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(u, (Q[0:2] - c) / np.linalg.norm(Q[0:2] - c), rtol=0, atol=1e-12)
    dP = wk.momenta(Q, qd, c)[0] - wk.momenta(Q, Qd, c)[0]
    np.testing.assert_allclose(dP, p.pushoff_Ns * u, rtol=0, atol=REL * p.pushoff_Ns)
    assert abs(qd[2] - qd[3]) < ZERO and abs(qd[4] - qd[5]) < ZERO  # knees stay locked


@pytest.mark.parametrize("contact", [CONTACT_ARC, CONTACT_TOE])
@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_push_off_conserves_angular_momentum_about_its_point(seed, crouch, contact):
    """The push-off impulse acts at its point, so the walker's angular momentum about it is
    unchanged; the leading leg's about the hip too (its only impulse is the hip's reaction)."""
    p = _params(crouch)
    wk, Q, Qd = _double_support_state(seed, p)
    qd, _, cp, _ = push_off(Q, Qd, p, compiled_model(model_arrays(p)), contact)
    _assert_conserved(wk.momenta(Q, Qd, cp), wk.momenta(Q, qd, cp), "walker about the push-off point")
    hip = Q[0:2]
    _assert_conserved(wk.momenta(Q, Qd, hip, legs=(1,)), wk.momenta(Q, qd, hip, legs=(1,)),
                      "leading leg about the hip")


def test_push_off_at_a_fixed_angle_pushes_along_it():
    p = _params(0.0)
    wk, Q, Qd = _double_support_state(0, p)
    qd, u, _, _ = push_off(Q, Qd, p, compiled_model(model_arrays(p)), CONTACT_TOE, pushoff_angle_rad=0.3)
    np.testing.assert_allclose(u, [math.sin(0.3), math.cos(0.3)], atol=1e-15)  # from the vertical, + forward
    dP = wk.momenta(Q, qd, Q[0:2])[0] - wk.momenta(Q, Qd, Q[0:2])[0]
    np.testing.assert_allclose(dP, p.pushoff_Ns * u, rtol=0, atol=REL * p.pushoff_Ns)


# --- heel strike ------------------------------------------------------------------------

def _heel_strike(seed, crouch):
    p = _params(crouch)
    wk, Q, Qd = _double_support_state(seed, p)
    qd, rho = heel_strike(Q, Qd, compiled_model(model_arrays(p)))
    return p, wk, Q, Qd, qd, rho, wk.pos(Q, 1, *wk.rolling_contact(Q, 1))


@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_heel_strike_conserves_angular_momentum_about_the_leading_contact(seed, crouch):
    _, wk, Q, Qd, qd, _, c = _heel_strike(seed, crouch)
    _assert_conserved(wk.momenta(Q, Qd, c), wk.momenta(Q, qd, c), "walker about the leading contact")


@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_heel_strike_leaves_the_leading_contact_at_rest(seed, crouch):
    """The leading foot rolls from rest: its material point on the floor (under the arc centre,
    finite radius) has zero velocity; the knees stay locked."""
    _, wk, Q, _, qd, _, _ = _heel_strike(seed, crouch)
    assert np.max(np.abs(wk.vel(Q, qd, 1, *wk.rolling_contact(Q, 1)))) < ZERO
    assert abs(qd[2] - qd[3]) < ZERO and abs(qd[4] - qd[5]) < ZERO


@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_heel_strike_impulse_acts_at_the_leading_contact_only(seed, crouch):
    """The trailing foot is free: the only external impulse is F = Delta p at the leading contact c,
    reported as -rho[:2] (so -rho[1] is the normal impulse). Then the angular momentum about any
    other point O changes by (c - O) x F: checked about the trailing toe. The trailing leg, free
    but for the hip joint, keeps its angular momentum about the hip."""
    _, wk, Q, Qd, qd, rho, c = _heel_strike(seed, crouch)
    F = wk.momenta(Q, qd, c)[0] - wk.momenta(Q, Qd, c)[0]
    np.testing.assert_allclose(-rho[:2], F, rtol=0, atol=REL * max(1.0, np.abs(F).max()))
    o = wk.pos(Q, 0, *wk.toe(0))
    (_, H0, s0, _), (_, H1, s1, _) = wk.momenta(Q, Qd, o), wk.momenta(Q, qd, o)
    r = c - o
    assert abs(H1 - H0 - (r[0] * F[1] - r[1] * F[0])) <= REL * max(s0, s1)
    hip = Q[0:2]
    _assert_conserved(wk.momenta(Q, Qd, hip, legs=(0,)), wk.momenta(Q, qd, hip, legs=(0,)),
                      "trailing leg about the hip")


# --- the whole transition against a direct momentum balance --------------------------------

def _solve_balance(wk, Q, Qd, rows):
    """Post-impulse velocities of the locked walker from linear equations in (vhip, omega_0, omega_1, extra).

    ``rows(qd, extra)`` returns the residuals of the balance equations at the velocities
    qd (6,); being affine in (qd, extra) they are assembled column by column and solved.
    """
    def qd_of(x):
        return np.array([x[0], x[1], x[2], x[2], x[3], x[3]])

    n = 4 + rows.n_extra
    r0 = rows(qd_of(np.zeros(4)), np.zeros(rows.n_extra))
    A = np.empty((n, n))
    for j in range(n):
        x = np.zeros(n)
        x[j] = 1.0
        A[:, j] = rows(qd_of(x[:4]), x[4:]) - r0
    x = np.linalg.solve(A, -r0)
    return qd_of(x[:4]), x[4:]


@pytest.mark.parametrize("crouch", CROUCH_DEG)
@pytest.mark.parametrize("seed", SEEDS)
def test_double_support_matches_a_direct_momentum_balance(seed, crouch):
    """Finite foot radius (unlike test_degenerate's Kuo limit): push-off then heel strike, each
    solved here as a momentum balance of the two locked legs and the upper body, in its own
    unknowns (hip velocity, the two leg angular velocities, the leading contact impulse F).

    Push-off (4 equations): Delta p = P u; the walker's angular momentum about the push-off point
    and the leading leg's about the hip are conserved. Heel strike (6): Delta p = F; angular
    momentum about the leading contact and the trailing leg's about the hip are conserved; the
    leading foot's rolling contact point is at rest (the rolling term R * omega included).
    """
    p = _params(crouch)
    # a pre-transition state near the periodic gait's, perturbed: not periodic
    g, pushoff_contact = _gait_state(crouch)
    rng = np.random.default_rng(200 + seed)
    Q = g[:6].copy()
    Qd = g[6:].copy()
    Qd[0:2] += rng.uniform(-0.05, 0.05, 2)
    Qd[2:4] += rng.uniform(-0.1, 0.1)
    Qd[4:6] += rng.uniform(-0.1, 0.1)
    wk = Walker(p)
    tr = double_support(Q, Qd, p, pushoff_contact)
    cp = wk.pos(Q, 0, *(wk.toe(0) if pushoff_contact == CONTACT_TOE else wk.rolling_contact(Q, 0)))
    u = (Q[0:2] - cp) / np.linalg.norm(Q[0:2] - cp)
    hip = Q[0:2]
    P0, H0, _, _ = wk.momenta(Q, Qd, cp)
    L0 = wk.momenta(Q, Qd, hip, legs=(1,))[1]

    def pushoff_rows(qd, _extra):
        P, H, _, _ = wk.momenta(Q, qd, cp)
        return np.array([*(P - P0 - p.pushoff_Ns * u), H - H0, wk.momenta(Q, qd, hip, legs=(1,))[1] - L0])

    pushoff_rows.n_extra = 0
    qd1, _ = _solve_balance(wk, Q, Qd, pushoff_rows)
    np.testing.assert_allclose(tr.qd_after_pushoff, qd1, rtol=0, atol=1e-10)

    contact = wk.rolling_contact(Q, 1)
    c = wk.pos(Q, 1, *contact)
    P1, H1, _, _ = wk.momenta(Q, qd1, c)
    L1 = wk.momenta(Q, qd1, hip, legs=(0,))[1]

    def heel_rows(qd, F):
        P, H, _, _ = wk.momenta(Q, qd, c)
        return np.array([*(P - P1 - F), H - H1, wk.momenta(Q, qd, hip, legs=(0,))[1] - L1,
                         *wk.vel(Q, qd, 1, *contact)])

    heel_rows.n_extra = 2
    qd2, F = _solve_balance(wk, Q, qd1, heel_rows)
    np.testing.assert_allclose(tr.qd_after_heel_strike, qd2, rtol=0, atol=1e-10)
    assert tr.heel_normal_impulse_Ns == pytest.approx(F[1], rel=1e-9)
    e0, e1, e2 = (wk.momenta(Q, q, hip)[3] for q in (Qd, qd1, qd2))
    assert tr.pushoff_J == pytest.approx(e1 - e0, rel=1e-9)
    assert tr.heel_strike_loss_J == pytest.approx(e1 - e2, rel=1e-9)


@functools.cache
def _gait_state(crouch):
    """The state just before push-off of one step from a periodic gait's fixed point, and the
    trailing foot's contact then."""
    from mjgait.gait.continuation import find_gait

    p = _params(crouch)
    r = AnalyticEngine().step(find_gait(p, engine="analytic").fixed_point, p, record=False)
    assert r.ok, r.reason
    return r.extra["state_before_pushoff"], CONTACT_TOE if r.t_toe_pivot_s is not None else CONTACT_ARC
