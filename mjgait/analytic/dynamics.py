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
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import point_conv, point_jac, point_pos

__all__ = [
    "CONTACT_ARC", "CONTACT_TOE", "CONTACT_NONE", "mass_force", "constraints", "rhs",
    "impulse_solve", "kinetic_energy", "potential_energy", "body_kinetic_energies",
]

CONTACT_ARC = 0
CONTACT_TOE = 1
CONTACT_NONE = 2

# scal layout (see geometry.ModelArrays): R, crouch, k, g, toe angle, heel angle, toe fwd, toe up


@njit(cache=True)
def mass_force(Q, Qd, body_a, body_b, body_m, body_I, body_ang, scal, g_scale):
    """Reduced mass matrix (6, 6) and force vector (6,) of the free (flying) walker.

    ``g_scale`` (7,) multiplies gravity per body (1 everywhere for the walker; the
    discussion experiments switch gravity off on the swing leg).
    """
    M = np.zeros((6, 6))
    f = np.zeros(6)
    g = scal[3]
    for i in range(body_m.shape[0]):
        m = body_m[i]
        J = point_jac(Q, body_a[i], body_b[i])
        cv = point_conv(Q, Qd, body_a[i], body_b[i])
        for r in range(6):
            for c in range(6):
                M[r, c] += m * (J[0, r] * J[0, c] + J[1, r] * J[1, c])
            f[r] += -m * g * g_scale[i] * J[1, r] - m * (J[0, r] * cv[0] + J[1, r] * cv[1])
        ai = body_ang[i]
        if ai >= 0:
            M[ai, ai] += body_I[i]
    k = scal[2]
    if k != 0.0:
        tq = -k * (Q[2] - Q[4])
        f[2] += tq
        f[4] -= tq
    return M, f


@njit(cache=True)
def constraints(Q, Qd, pa, pb, scal, contact, sw_locked, st_locked, K0):
    """Constraint Jacobian D (nc, 6), convective term (nc,) = (dD/dt) Qd and residual (nc,).

    Rows, in order: stance contact (2 rows: x, y; none for CONTACT_NONE),
    stance knee lock (if ``st_locked``), swing knee lock (if ``sw_locked``).
    ``K0`` is the contact's x constant: for the arc, centre_x + R*shank_st; for the toe, toe x.
    """
    R = scal[0]
    crouch = scal[1]
    nc = (2 if contact != CONTACT_NONE else 0) + (1 if st_locked else 0) + (1 if sw_locked else 0)
    D = np.zeros((nc, 6))
    cv = np.zeros(nc)
    res = np.zeros(nc)
    r = 0
    if contact == CONTACT_ARC:
        J = point_jac(Q, pa[2], pb[2])
        c2 = point_conv(Q, Qd, pa[2], pb[2])
        p = point_pos(Q, pa[2], pb[2])
        for j in range(6):
            D[0, j] = J[0, j]
            D[1, j] = J[1, j]
        D[0, 3] += R
        cv[0] = c2[0]
        cv[1] = c2[1]
        res[0] = p[0] + R * Q[3] - K0
        res[1] = p[1] - R
        r = 2
    elif contact == CONTACT_TOE:
        J = point_jac(Q, pa[3], pb[3])
        c2 = point_conv(Q, Qd, pa[3], pb[3])
        p = point_pos(Q, pa[3], pb[3])
        for j in range(6):
            D[0, j] = J[0, j]
            D[1, j] = J[1, j]
        cv[0] = c2[0]
        cv[1] = c2[1]
        res[0] = p[0] - K0
        res[1] = p[1]
        r = 2
    if st_locked:
        D[r, 2] = 1.0
        D[r, 3] = -1.0
        res[r] = Q[2] - Q[3] - crouch
        r += 1
    if sw_locked:
        D[r, 4] = 1.0
        D[r, 5] = -1.0
        res[r] = Q[4] - Q[5] - crouch
        r += 1
    return D, cv, res


@njit(cache=True)
def _augmented(M, D):
    n = M.shape[0]
    nc = D.shape[0]
    A = np.zeros((n + nc, n + nc))
    A[:n, :n] = M
    A[n:, :n] = D
    A[:n, n:] = D.T
    return A


@njit(cache=True)
def rhs(Q, Qd, body_a, body_b, body_m, body_I, body_ang, pa, pb, scal, g_scale, contact, sw_locked, K0):
    """Accelerations (6,) and constraint multipliers (nc,) in single support (eq. 22).

    The stance knee is always locked; the stance normal force is ``-lam[1]``.
    """
    M, f = mass_force(Q, Qd, body_a, body_b, body_m, body_I, body_ang, scal, g_scale)
    D, cv, _ = constraints(Q, Qd, pa, pb, scal, contact, sw_locked, True, K0)
    A = _augmented(M, D)
    nc = D.shape[0]
    b = np.zeros(6 + nc)
    b[:6] = f
    b[6:] = -cv
    x = np.linalg.solve(A, b)
    return x[:6], x[6:]


@njit(cache=True)
def impulse_solve(M, D, Qd_minus, gen_impulse):
    """Velocity after an impulse with constraints D held (eqs. 28, 31 with e = 0).

    Solves ``[[M, D^T], [D, 0]] [Qd+; rho] = [M Qd- + gen_impulse; 0]``.
    Returns (Qd+ (6,), rho (nc,)); the constraint impulse on the walker is ``-D^T rho``.
    """
    nc = D.shape[0]
    A = _augmented(M, D)
    b = np.zeros(6 + nc)
    b[:6] = M @ Qd_minus + gen_impulse
    x = np.linalg.solve(A, b)
    return x[:6], x[6:]


@njit(cache=True)
def body_kinetic_energies(Q, Qd, body_a, body_b, body_m, body_I, body_ang):
    """Kinetic energy (7,) of each body, J."""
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
def kinetic_energy(Q, Qd, body_a, body_b, body_m, body_I, body_ang):
    return body_kinetic_energies(Q, Qd, body_a, body_b, body_m, body_I, body_ang).sum()


@njit(cache=True)
def potential_energy(Q, body_a, body_b, body_m, scal):
    """Gravitational plus hip-spring potential energy, J (floor at y = 0)."""
    e = 0.0
    for i in range(body_m.shape[0]):
        p = point_pos(Q, body_a[i], body_b[i])
        e += body_m[i] * scal[3] * p[1]
    k = scal[2]
    d = Q[2] - Q[4]
    return e + 0.5 * k * d * d
