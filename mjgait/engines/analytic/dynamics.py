"""Equations of motion by the TMT method (paper appendix A.2-A.7), compiled with numba.

Generalized coordinates ``Q = (hip_x, hip_y, thigh_st, shank_st, thigh_sw, shank_sw)``.
The reduced mass matrix is ``Mbar = T^T M T`` summed over the 7 bodies (upper body
point mass at the hip, and per leg thigh, shank, foot), ``T`` the Jacobian of each
body's CoM position and angle; the reduced force is ``T^T f - T^T M (dT/dt) Qd + Q_spring``.
Constraints ``d(Q) = 0`` (stance foot rolling on its arc or pivoting on its toe;
knee locks at the crouch angle; the ankle lock is built into the coordinates) enter
through the augmented system of eq. (22)::

    [Mbar  D^T] [Qdd]   [fbar          ]
    [D     0  ] [lam] = [-(dD/dt) Qd   ]

so the generalized constraint force is ``-D^T lam``. Impulses use the same blocks
(eqs. 28 and 31).

The compiled functions take the walker as a :class:`~mjgait.engines.analytic.compiled.CompiledModel`
(a named tuple of arrays, which numba compiles as a struct), the right-hand side as its flat array of
numbers (:attr:`CompiledModel.flat`, on why), or, for the geometric ones, as its point table and
scalars record.
"""

from __future__ import annotations

import numpy as np

from mjgait.engines.analytic.compiled import (  # noqa: F401 - CompiledModel, compiled_model: their home
    _F_A,
    _F_ANG,
    _F_B,
    _F_CENTRE,
    _F_G,
    _F_I,
    _F_M,
    _F_SC,
    _F_TOE,
    WORK_SIZE,
    CompiledModel,
    compiled_model,
)
from mjgait.engines.analytic.linsolve import gauss_solve, gauss_solve_work, impulse_solve  # noqa: F401 - re-exported
from mjgait.infra.jit import njit
from mjgait.walker.geometry import CENTRE_ROW, S1, S2, T1, T2, TOE_ROW, point_conv, point_jac, point_pos
from mjgait.walker.torques import joint_torque

__all__ = [
    "CONTACT_ARC", "CONTACT_TOE", "CONTACT_NONE", "CONTACT_HELD", "CompiledModel", "compiled_model", "mass_force",
    "constraints", "rhs_into", "rhs_state_into", "rhs_state_torques_into", "impulse_solve", "potential_energy",
    "body_kinetic_energies", "WORK_SIZE",
]

CONTACT_ARC = 0
CONTACT_TOE = 1
CONTACT_NONE = 2
#: the hip and the stance leg held still: only the swing leg moves (the swing experiments)
CONTACT_HELD = 3

@njit(cache=True)
def mass_force(Q, Qd, model):
    """Reduced mass matrix (6, 6) and force vector (6,) of the free (flying) walker.

    ``Mbar = sum_i m_i J_i^T J_i + I_i e_i e_i^T`` and
    ``fbar = sum_i J_i^T (m_i g_i - m_i (dJ_i/dt) Qd) + Q_spring`` over the bodies i,
    with J_i the Jacobian of body i's CoM (the chain-point Jacobian of geometry.py,
    evaluated inline because this is the innermost loop of the integrator), gravity
    scaled per body by ``model.g_scale``.
    """
    work = np.empty(WORK_SIZE)
    _mass_force_torques(Q, Qd, 0, model, work)
    return work[0:36].reshape((6, 6)).copy(), work[36:42].copy()


@njit(cache=True, inline="always")
def _mass_force_torques(Q, Qd, od, model, work):
    """:func:`_mass_force_into` from the walker's tuple, then its joint torques where it has them."""
    _mass_force_into(Q, Qd, od, model.flat, work)
    if model.torque_on:
        _add_joint_torques(Q, Qd, od, model, work)


@njit(cache=True, _nrt=False)
def _mass_force_into(Q, Qd, od, fl, work):
    """mass_force writing M into work[0:36] (row-major 6x6) and f into work[36:42], without the joint
    torques (:func:`_add_joint_torques`, added next by :func:`_mass_force_torques`).

    ``fl``: the walker's :attr:`CompiledModel.flat`. The velocities are ``Qd[od:od + 6]``: the
    integrator passes its state y = (Q, Qd) as both ``Q`` and ``Qd`` with ``od = 6``.

    Scratch use: work[42:66]. No allocation: this runs ~13 times per integration step.
    """
    g = fl[_F_SC]
    gx = fl[_F_SC + 1]  # 0 on level ground (WalkerParams.slope_deg)
    for r in range(42):
        work[r] = 0.0
    # sines at work[42:48], cosines at work[48:54], a body's Jacobian rows at work[54:60] (x), work[60:66] (y)
    for k in range(2, 6):
        work[42 + k] = np.sin(Q[k])
        work[48 + k] = np.cos(Q[k])
    work[54] = 1.0
    work[55] = 0.0
    work[60] = 0.0
    work[61] = 1.0
    for i in range(7):
        m = fl[_F_M + i]
        cvx = 0.0
        cvy = 0.0
        for k in range(2, 6):
            ak = fl[_F_A + 6 * i + k]
            bk = fl[_F_B + 6 * i + k]
            jxk = ak * work[48 + k] - bk * work[42 + k]
            jyk = ak * work[42 + k] + bk * work[48 + k]
            work[54 + k] = jxk
            work[60 + k] = jyk
            w2 = Qd[od + k] * Qd[od + k]
            cvx -= w2 * jyk
            cvy += w2 * jxk
        gs = fl[_F_G + i]
        fx = -m * cvx
        if gx != 0.0:  # a slope: gravity along the floor (level ground is left bit for bit as it was)
            fx += m * gx * gs
        fy = -m * (g * gs + cvy)
        for r in range(6):
            mxr = m * work[54 + r]
            myr = m * work[60 + r]
            for c in range(r, 6):
                work[6 * r + c] += mxr * work[54 + c] + myr * work[60 + c]
            work[36 + r] += work[54 + r] * fx + work[60 + r] * fy
        ai = int(fl[_F_ANG + i])
        if ai >= 0:
            work[7 * ai] += fl[_F_I + i]
    for r in range(6):
        for c in range(r + 1, 6):
            work[6 * c + r] = work[6 * r + c]
    k = fl[_F_SC + 2]
    if k != 0.0:
        tq = -k * (Q[T1] - Q[T2])
        work[36 + T1] += tq
        work[36 + T2] -= tq


@njit(cache=True)
def _add_joint_torques(Q, Qd, od, model, work):
    """Add the joint torques (mjgait.walker.torques) to f (work[36:42]); their powers into work[140:143]
    (velocities ``Qd[od:od + 6]``, as in :func:`_mass_force_into`)."""
    tab = model.torque
    t = model.clock[0]
    ts = model.clock[1]
    tk = joint_torque(tab, 0, t, ts, Q[T2] - Q[S2], Qd[od + T2] - Qd[od + S2])  # swing knee flexion
    th = joint_torque(tab, 1, t, ts, Q[T2] - Q[T1], Qd[od + T2] - Qd[od + T1])  # swing hip (between the legs)
    ta = joint_torque(tab, 2, t, ts, Q[T1], Qd[od + T1])  # stance hip (stance thigh vs upright trunk)
    work[36 + T2] += tk + th
    work[36 + S2] -= tk
    work[36 + T1] += ta - th
    work[140] = tk * (Qd[od + T2] - Qd[od + S2])
    work[141] = th * (Qd[od + T2] - Qd[od + T1])
    work[142] = ta * Qd[od + T1]


@njit(cache=True)
def constraints(Q, Qd, pa, pb, scalars, contact, sw_locked, st_locked, K0):
    """Constraint Jacobian D (nc, 6), convective term (nc,) = (dD/dt) Qd and residual (nc,).

    Rows, in order: stance contact (2 rows: x, y; none for CONTACT_NONE),
    stance knee lock (if ``st_locked``), swing knee lock (if ``sw_locked``).
    ``K0`` is the contact's x constant: for the arc, centre_x + R*shank_st; for the toe, toe x.
    ``pa``, ``pb``, ``scalars``: the point table and scalars of ModelArrays.
    """
    R = scalars[0].radius_m
    crouch = scalars[0].crouch_rad
    nc = (2 if contact != CONTACT_NONE else 0) + (1 if st_locked else 0) + (1 if sw_locked else 0)
    D = np.zeros((nc, 6))
    cv = np.zeros(nc)
    res = np.zeros(nc)
    r = 0
    if contact != CONTACT_NONE:
        row = CENTRE_ROW if contact == CONTACT_ARC else TOE_ROW  # of the stance leg
        J = point_jac(Q, pa[row], pb[row])
        c2 = point_conv(Q, Qd, pa[row], pb[row])
        p = point_pos(Q, pa[row], pb[row])
        for j in range(6):
            D[0, j] = J[0, j]
            D[1, j] = J[1, j]
        cv[0] = c2[0]
        cv[1] = c2[1]
        if contact == CONTACT_ARC:
            # rolling: the centre moves by -R per radian of foot rotation, at height R
            D[0, S1] += R
            res[0] = p[0] + R * Q[S1] - K0
            res[1] = p[1] - R
        else:
            res[0] = p[0] - K0
            res[1] = p[1]
        r = 2
    if st_locked:
        D[r, T1] = 1.0
        D[r, S1] = -1.0
        res[r] = Q[T1] - Q[S1] - crouch
        r += 1
    if sw_locked:
        D[r, T2] = 1.0
        D[r, S2] = -1.0
        res[r] = Q[T2] - Q[S2] - crouch
        r += 1
    return D, cv, res


@njit(cache=True)
def rhs_into(Q, Qd, model, contact, sw_locked, K0):
    """Single-support accelerations into model.work[132:138], contact multipliers into model.work[138:140],
    the locked swing knee's reaction torque into model.work[143] (0 when the knee is free).

    Eq. (22) is solved by the null-space method, which gives the same solution as
    the augmented system with fewer operations: the admissible velocities are
    ``Qd = G u`` with ``u`` the free coordinates (stance shank, swing thigh, and the
    swing shank while the knee is free); the stance contact rows of D have the
    identity in the hip columns, so ``G = [-D_angles L; L]`` with L the knee-lock
    map, and a particular solution of ``D Qdd = -(dD/dt) Qd`` is ``w = (-cv, 0)``.
    Then ``(G^T M G) udd = G^T (f - M w)``, ``Qdd = G udd + w``, and the contact
    multipliers follow from the hip rows, ``lam = f[0:2] - (M Qdd)[0:2]``; the
    stance normal force is ``-lam[1]``. The stance knee is always locked. With
    CONTACT_NONE the hip is free and ``lam`` is zero; with CONTACT_HELD only the swing
    leg's coordinates are free (the rest keep their velocity, which the caller sets to 0)
    and ``lam`` is zero. No allocation (``work`` has WORK_SIZE entries).
    """
    _rhs_tuple(Q, Qd, 0, model, contact, sw_locked)


@njit(cache=True, inline="always")
def rhs_state_into(y, fl, work, contact, sw_locked):
    """:func:`rhs_into` without joint torques at the state ``y = (Q, Qd)`` (12,), given the walker's
    :attr:`CompiledModel.flat` and scratch ``work`` instead of the tuple (the integrator's stages: see
    :class:`CompiledModel` on why), into ``work`` as there."""
    _mass_force_into(y, y, 6, fl, work)
    _solve_modes(y, 6, fl, work, contact, sw_locked)


@njit(cache=True)
def rhs_state_torques_into(y, model, contact, sw_locked):
    """:func:`rhs_into` at the state ``y = (Q, Qd, ...)``, joint torques included where the walker has them
    (their clock, ``model.clock``, set by the caller)."""
    _rhs_tuple(y, y, 6, model, contact, sw_locked)


@njit(cache=True, inline="always")
def _rhs_tuple(Q, Qd, od, model, contact, sw_locked):
    """The right-hand side from the walker's tuple (velocities ``Qd[od:od + 6]``), joint torques included."""
    work = model.work
    _mass_force_torques(Q, Qd, od, model, work)
    _solve_modes(Qd, od, model.flat, work, contact, sw_locked)


@njit(cache=True, _nrt=False)
def _solve_modes(Qd, od, fl, work, contact, sw_locked):
    """:func:`_reduced_solve` for the walking modes with constant flags, so that each inlined copy has its
    matrix sizes as compile-time constants: the same operations in the same order as the general copy
    (rhs_into_general). One compiled function, which both forms of the right-hand side call."""
    free_hip = contact == CONTACT_NONE
    held = contact == CONTACT_HELD
    if free_hip or held:
        _reduced_solve(Qd, od, fl, work, contact, sw_locked, free_hip, held)
    elif sw_locked:
        _reduced_solve(Qd, od, fl, work, contact, True, False, False)
    else:
        _reduced_solve(Qd, od, fl, work, contact, False, False, False)


@njit(cache=True)
def rhs_into_general(Q, Qd, model, contact, sw_locked, K0):
    """:func:`rhs_into` without its mode-specialised copies (the flags at run time): the reference that
    the tests compare it with, bit for bit."""
    work = model.work
    _mass_force_torques(Q, Qd, 0, model, work)
    _reduced_solve(Qd, 0, model.flat, work, contact, sw_locked, contact == CONTACT_NONE, contact == CONTACT_HELD)


@njit(cache=True, inline="always")
def _reduced_solve(Qd, od, fl, work, contact, sw_locked, free_hip, held):
    """The null-space solve of :func:`rhs_into` after the mass matrix and force are in ``work`` (velocities
    ``Qd[od:od + 6]``, the walker's numbers ``fl``: see :func:`_mass_force_into`)."""
    nsw = 1 if sw_locked else 2
    nu = (2 if free_hip else 0) + (0 if held else 1) + nsw
    # G is 6 x nu row-major at work[66:90]; w at work[90:96]
    for r in range(66, 96):
        work[r] = 0.0
    o = 2 if free_hip else 0  # the stance leg's column
    if free_hip:
        work[66 + 0 * nu + 0] = 1.0
        work[66 + 1 * nu + 1] = 1.0
    if not held:
        work[66 + 2 * nu + o] = 1.0
        work[66 + 3 * nu + o] = 1.0
    o_sw = o if held else o + 1  # the swing leg's first column
    work[66 + 4 * nu + o_sw] = 1.0
    if sw_locked:
        work[66 + 5 * nu + o_sw] = 1.0
    else:
        work[66 + 5 * nu + o_sw + 1] = 1.0
    if not free_hip and not held:
        pt = _F_CENTRE if contact == CONTACT_ARC else _F_TOE  # the stance leg's contact point
        R = fl[_F_SC + 3]
        cvx = 0.0
        cvy = 0.0
        for k in range(2, 6):
            ak = fl[pt + k]
            bk = fl[pt + 6 + k]
            sk = work[42 + k]
            ck = work[48 + k]
            jxk = ak * ck - bk * sk
            jyk = ak * sk + bk * ck
            if contact == CONTACT_ARC and k == S1:
                jxk += R
            w2 = Qd[od + k] * Qd[od + k]
            cvx -= w2 * (ak * sk + bk * ck)
            cvy += w2 * (ak * ck - bk * sk)
            for c in range(nu):
                gk = work[66 + k * nu + c]
                work[66 + c] -= jxk * gk
                work[66 + nu + c] -= jyk * gk
        work[90] = -cvx
        work[91] = -cvy
    # MG (6 x nu) at work[96:120]; A (nu x nu) at work[120:129]; b at work[129:132]; f - M w at work[144:150].
    # G is mostly zeros (its angle rows pick one free coordinate each): a product with a zero entry of G
    # adds exactly zero to its sum, so with the swing knee free it is skipped (the same sums, bit for bit;
    # with the knee locked the matrices are small enough that the test costs more than it saves)
    dense = sw_locked
    for k in range(6):
        work[144 + k] = work[36 + k] - work[6 * k] * work[90] - work[6 * k + 1] * work[91]
    for r in range(6):
        for c in range(nu):
            acc = 0.0
            for k in range(6):
                gk = work[66 + k * nu + c]
                if dense or gk != 0.0:
                    acc += work[6 * r + k] * gk
            work[96 + r * nu + c] = acc
    for c in range(nu):
        for r in range(nu):
            acc = 0.0
            for k in range(6):
                gk = work[66 + k * nu + r]
                if dense or gk != 0.0:
                    acc += gk * work[96 + k * nu + c]
            work[120 + r * nu + c] = acc
        acc = 0.0
        for k in range(6):
            gk = work[66 + k * nu + c]
            if dense or gk != 0.0:
                acc += gk * work[144 + k]
        work[129 + c] = acc
    gauss_solve_work(work, 120, 129, nu)
    for r in range(6):
        acc = work[90 + r]
        for c in range(nu):
            acc += work[66 + r * nu + c] * work[129 + c]
        work[132 + r] = acc
    if free_hip or held:
        work[138] = 0.0
        work[139] = 0.0
    else:
        for r in range(2):
            acc = 0.0
            for c in range(6):
                acc += work[6 * r + c] * work[132 + c]
            work[138 + r] = work[36 + r] - acc
    # the locked swing knee's reaction torque (+: the stop pushes the knee towards flexion): the
    # generalized force of its lock on the swing shank, -(M Qdd - f)[S2] (no other constraint acts there)
    if sw_locked:
        acc = 0.0
        for c in range(6):
            acc += work[6 * S2 + c] * work[132 + c]
        work[143] = work[36 + S2] - acc
    else:
        work[143] = 0.0


@njit(cache=True)
def body_kinetic_energies(Q, Qd, model):
    """Kinetic energy (7,) of each body, J."""
    body_a = model.body_a
    body_b = model.body_b
    body_m = model.body_m
    body_I = model.body_I
    body_ang = model.body_ang
    out = np.zeros(body_m.shape[0])
    for i in range(body_m.shape[0]):
        J = point_jac(Q, body_a[i], body_b[i])
        vx = 0.0
        vy = 0.0
        for j in range(6):
            vx += J[0, j] * Qd[j]
            vy += J[1, j] * Qd[j]
        e = 0.5 * body_m[i] * (vx * vx + vy * vy)
        ai = body_ang[i]
        if ai >= 0:
            e += 0.5 * body_I[i] * Qd[ai] * Qd[ai]
        out[i] = e
    return out


@njit(cache=True)
def potential_energy(Q, model):
    """Gravitational plus hip-spring potential energy, J (floor at y = 0; on a slope, zero at x = y = 0
    and ``m (g cos(s) y - g sin(s) x)`` per body, x along the slope)."""
    sc = model.scalars[0]
    gx = sc.gravity_forward_m_s2
    e = 0.0
    for i in range(model.body_m.shape[0]):
        p = point_pos(Q, model.body_a[i], model.body_b[i])
        e += model.body_m[i] * sc.gravity_m_s2 * p[1]
        if gx != 0.0:
            e -= model.body_m[i] * gx * p[0]
    d = Q[T1] - Q[T2]
    return e + 0.5 * sc.hip_k_Nm_per_rad * d * d
