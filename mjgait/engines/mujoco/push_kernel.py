"""The push-off with duration inside the compiled step loop: :class:`KernelPushoff`.

The force of :class:`~mjgait.engines.mujoco.perturb.LateStancePushoff` is a function of time and of
the stance foot's contact point, so it needs no Python per step: :func:`push_before` (called by
:func:`mjgait.engines.mujoco.kernel.advance` before every ``mj_step``, before its snapshot) computes it
and applies it with MuJoCo's own ``mj_applyFT`` into ``qfrc_applied``, and :func:`push_settle` books the
last forced step (impulse, the floor's impulse on the feet, work) once its length is known. They are the
reference class's ``before_step`` and ``_settle``, the same float expressions in the same order; small
matrix-vector products (the forced point in the foot's frame, its velocity, the contact forces in
world axes) are written out as sums, so those readouts may differ from numpy's in the last bits.

The floor's impulse needs MuJoCo's contact list, which the compiled code reads through two views of
the ``MjData``'s memory (:func:`contact_views`): its ``ncon`` and its ``contact`` array (a fixed place in
its arena). Both are checked against the bindings before every step (:meth:`KernelPushoff.usable`);
where a check fails, the controller runs the reference class instead.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from mjgait.engines.mujoco import mjlib
from mjgait.infra.jit import njit
from mjgait.walker.sole import sole_lowest_world

__all__ = ["KernelPushoff", "contact_views", "push_before", "push_settle"]

# --- float state (pst): the sums, then the pending step (t0, |F|, F, the point in the foot's frame, v0)
(S_DELIV, S_APP, S_FLOOR, S_WORK, S_LIFT, S_T0, S_FMAG, S_F, S_LOC, S_V0, S_SCR) = (0, 1, 4, 7, 8, 9, 10, 11, 14,
                                                                                  17, 20)
N_PST = S_SCR + 24  # + scratch: point, force, torque (zero), contact force (6), forced point, jacobian (3 x nv)
# --- integer state and constants (pis)
(Q_PENDING, Q_STEPS, Q_OVERFLOW, Q_ON, Q_BODY, Q_FIXED_DIR, Q_SH, Q_SK, Q_SA, Q_IX, Q_IZ, Q_GEOMS,
 Q_NMAX, Q_FRAME, Q_G1, Q_G2, Q_STRIDE8, Q_STRIDE4, N_PIS) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 15, 16, 17, 18,
                                                              19, 20, 21)
# --- float constants (pcf): P, T, window, timestep, a fixed direction, then the sole (kernel.CF_* order)
C_P, C_T, C_T0, C_T1, C_DT, C_DIR, C_LT, C_LS, C_SOLE, N_PCF = 0, 1, 2, 3, 4, 5, 8, 9, 10, 20
PEND_NONE, PEND_FORCE, PEND_FLOOR = 0, 1, 2
NMAX_CONTACTS = 256


def contact_views(data, model) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int, int, int]] | None:
    """Views of ``data``'s ``ncon`` (int32, (1,)) and contact array (float64 and int32 over the same bytes),
    with the offsets (frame in float64s, geom1 and geom2 in int32s, the stride in bytes); None where
    they cannot be set up (no contact now to locate the array, or ``ncon`` not where expected)."""
    if data.ncon < 1:
        return None
    tm = data.timer.duration  # mjData: ... warning[], timer[mjNTIMER], ncon: the int after the timers
    addr = tm.ctypes.data + tm.shape[0] * tm.strides[0]
    ncon = np.ctypeslib.as_array((ctypes.c_int32 * 1).from_address(addr))
    con = data.contact
    base, stride = con.dist.ctypes.data, con.frame.strides[0]
    if int(ncon[0]) != data.ncon or stride % 8:
        return None
    n = min(NMAX_CONTACTS, int(model.narena) // stride)
    raw = (ctypes.c_char * (n * stride)).from_address(base)
    cf = np.frombuffer(raw, dtype=np.float64)
    ci = np.frombuffer(raw, dtype=np.int32)
    offs = ((con.frame.ctypes.data - base) // 8, (con.geom1.ctypes.data - base) // 4,
            (con.geom2.ctypes.data - base) // 4, stride)
    return ncon, cf, ci, offs


@njit(cache=True, nogil=True)
def _point_velocity(mp, dp, body, pt_at, pst, qvel):
    """mj_jac at the world point ``pst[pt_at:pt_at+3]`` of ``body``, times qvel (into a 3-tuple)."""
    jac = pst[S_SCR + 18:]
    nv = qvel.shape[0]
    mjlib.mj_jac(mp, dp, jac.ctypes.data, 0, pst[pt_at:].ctypes.data, body)
    v = np.zeros(3)
    for i in range(3):
        s = 0.0
        for j in range(nv):
            s += jac[i * nv + j] * qvel[j]
        v[i] = s
    return v


@njit(cache=True, nogil=True)
def _floor_force(mp, dp, pis, g0, g1, ncon, cons_f, cons_i, pst, out):
    """WalkerSim.foot_floor_force: the floor's world force on the foot geoms (g0, g1) over the last
    step, into ``out`` (3,); more contacts than the views hold set ``Q_OVERFLOW``."""
    f6 = pst[S_SCR + 9:S_SCR + 15]
    fx = fy = fz = 0.0
    n = ncon[0]
    if n > pis[Q_NMAX]:
        pis[Q_OVERFLOW] = 1
        n = pis[Q_NMAX]
    s8, s4 = pis[Q_STRIDE8], pis[Q_STRIDE4]
    for c in range(n):
        a, b = cons_i[c * s4 + pis[Q_G1]], cons_i[c * s4 + pis[Q_G2]]
        in_b = b == g0 or b == g1
        if not (in_b or a == g0 or a == g1):
            continue
        mjlib.mj_contactForce(mp, dp, c, f6.ctypes.data)
        fr = c * s8 + pis[Q_FRAME]
        wx = cons_f[fr] * f6[0] + cons_f[fr + 3] * f6[1] + cons_f[fr + 6] * f6[2]
        wy = cons_f[fr + 1] * f6[0] + cons_f[fr + 4] * f6[1] + cons_f[fr + 7] * f6[2]
        wz = cons_f[fr + 2] * f6[0] + cons_f[fr + 5] * f6[1] + cons_f[fr + 8] * f6[2]
        if in_b:
            fx += wx
            fy += wy
            fz += wz
        else:
            fx += -wx
            fy += -wy
            fz += -wz
    out[0], out[1], out[2] = fx, fy, fz


@njit(cache=True, nogil=True)
def push_settle(mp, dp, t_now, qvel, xpos, xmat, ncon, cons_f, cons_i, pst, pis):
    """LateStancePushoff._settle: book the pending step (``t_now``: the time it ended)."""
    pend = pis[Q_PENDING]
    if pend == PEND_NONE:
        return
    h = t_now - pst[S_T0]
    pst[S_DELIV] += pst[S_FMAG] * h
    for i in range(3):
        pst[S_APP + i] += pst[S_F + i] * h
    tot = np.zeros(3)
    for leg in range(2):
        _floor_force(mp, dp, pis, pis[Q_GEOMS + 2 * leg], pis[Q_GEOMS + 2 * leg + 1], ncon, cons_f, cons_i, pst, tot)
        for i in range(3):
            pst[S_FLOOR + i] += tot[i] * h
    pis[Q_PENDING] = PEND_NONE
    if pend == PEND_FLOOR:
        return
    mjlib.mj_kinematics(mp, dp)
    mjlib.mj_comPos(mp, dp)
    b = pis[Q_BODY]
    pw = S_SCR + 15
    lx, ly, lz = pst[S_LOC], pst[S_LOC + 1], pst[S_LOC + 2]
    for i in range(3):
        pst[pw + i] = xpos[b, i] + (xmat[b, 3 * i] * lx + xmat[b, 3 * i + 1] * ly + xmat[b, 3 * i + 2] * lz)
    vp = _point_velocity(mp, dp, b, pw, pst, qvel)
    s = 0.0
    for i in range(3):
        s += pst[S_F + i] * (0.5 * (pst[S_V0 + i] + vp[i]))
    pst[S_WORK] += s * h


@njit(cache=True, nogil=True)
def push_before(mp, dp, t, qpos, qvel, qfrc, xpos, xmat, ncon, cons_f, cons_i, pst, pis, pcf):
    """LateStancePushoff.before_step at time ``t``: book the last step, then this step's force."""
    push_settle(mp, dp, t, qvel, xpos, xmat, ncon, cons_f, cons_i, pst, pis)
    dt = pcf[C_DT]
    w = (min(t + dt, pcf[C_T1]) - max(t, pcf[C_T0])) / dt
    if w <= 0.0:
        if pis[Q_STEPS]:  # the window is over (heel strike later than predicted)
            qfrc[:] = 0.0
            pst[S_T0], pst[S_FMAG] = t, 0.0
            pst[S_F:S_F + 3] = 0.0
            pis[Q_PENDING] = PEND_FLOOR
        return
    mjlib.mj_kinematics(mp, dp)
    mjlib.mj_comPos(mp, dp)
    sh, sk, sa, ix, iz = pis[Q_SH], pis[Q_SK], pis[Q_SA], pis[Q_IX], pis[Q_IZ]
    th = qpos[sh]
    shk = th + qpos[sk]
    ax = qpos[ix] + pcf[C_LT] * math.sin(th) + pcf[C_LS] * math.sin(shk)
    az = qpos[iz] - pcf[C_LT] * math.cos(th) - pcf[C_LS] * math.cos(shk)
    so = C_SOLE
    x, z, _ = sole_lowest_world(ax, az, shk + qpos[sa], pcf[so], pcf[so + 1], pcf[so + 2], pcf[so + 3],
                                pcf[so + 4], pcf[so + 5], pcf[so + 6], pcf[so + 7], pcf[so + 8])
    pt = S_SCR
    pst[pt], pst[pt + 1], pst[pt + 2] = x, 0.0, z
    pst[S_LIFT] = max(pst[S_LIFT], z)
    if pis[Q_FIXED_DIR]:
        ux, uy, uz = pcf[C_DIR], pcf[C_DIR + 1], pcf[C_DIR + 2]
    else:
        ux, uy, uz = qpos[ix] - x, 0.0 - 0.0, qpos[iz] - z
        nrm = math.sqrt(ux * ux + uy * uy + uz * uz)
        ux, uy, uz = ux / nrm, uy / nrm, uz / nrm
    fmag = pcf[C_P] / pcf[C_T] * min(w, 1.0)
    fo = S_SCR + 3
    pst[fo], pst[fo + 1], pst[fo + 2] = ux * fmag, uy * fmag, uz * fmag
    pst[fo + 3:fo + 6] = 0.0
    qfrc[:] = 0.0
    b = pis[Q_BODY]
    mjlib.mj_applyFT(mp, dp, pst[fo:].ctypes.data, pst[fo + 3:].ctypes.data, pst[pt:].ctypes.data, b,
                     qfrc.ctypes.data)
    dx, dy, dz = x - xpos[b, 0], 0.0 - xpos[b, 1], z - xpos[b, 2]
    for i in range(3):  # xmat' (point - xpos)
        pst[S_LOC + i] = xmat[b, i] * dx + xmat[b, 3 + i] * dy + xmat[b, 6 + i] * dz
    v0 = _point_velocity(mp, dp, b, pt, pst, qvel)
    pst[S_T0], pst[S_FMAG] = t, fmag
    for i in range(3):
        pst[S_F + i] = pst[fo + i]
        pst[S_V0 + i] = v0[i]
    pis[Q_PENDING] = PEND_FORCE
    pis[Q_STEPS] += 1


class KernelPushoff:
    """:class:`~mjgait.engines.mujoco.perturb.LateStancePushoff`'s force and readouts with its state in
    arrays that the compiled loop updates (``pst``, ``pis``, ``pcf``); the same interface for the step
    (``t_start``, ``work``, :meth:`finish`, :meth:`summary`). ``views``: :func:`contact_views`."""

    def __init__(self, ctrl, leg: str, impulse_Ns: float, duration_s: float, t_start_s: float,
                 direction: np.ndarray | None, views) -> None:
        self.ctrl, self.leg = ctrl, leg
        self.P, self.T = float(impulse_Ns), float(duration_s)
        self.t_start, self.t_stop = float(t_start_s), float(t_start_s) + float(duration_s)
        self.ncon, self.cons_f, self.cons_i, offs = views
        wm = ctrl.wm
        S = wm.ids[leg]
        pis = self.pis = np.zeros(N_PIS, dtype=np.int64)
        pis[Q_ON], pis[Q_BODY], pis[Q_FIXED_DIR] = 1, S.foot, direction is not None
        pis[Q_SH], pis[Q_SK], pis[Q_SA], pis[Q_IX], pis[Q_IZ] = S.hip_q, S.knee_q, S.ankle_q, wm.rootx_q, wm.rootz_q
        for j, lg in enumerate(("right", "left")):
            pis[Q_GEOMS + 2 * j], pis[Q_GEOMS + 2 * j + 1] = wm.ids[lg].arc, wm.ids[lg].toe
        pis[Q_NMAX] = self.cons_f.nbytes // offs[3]
        pis[Q_FRAME], pis[Q_G1], pis[Q_G2] = offs[:3]
        pis[Q_STRIDE8], pis[Q_STRIDE4] = offs[3] // 8, offs[3] // 4
        pcf = self.pcf = np.zeros(N_PCF)
        pcf[[C_P, C_T, C_T0, C_T1, C_DT]] = self.P, self.T, self.t_start, self.t_stop, ctrl.dt
        if direction is not None:
            pcf[C_DIR:C_DIR + 3] = np.asarray(direction, float) / np.linalg.norm(direction)
        pcf[C_LT], pcf[C_LS] = wm._Lt, wm._Ls
        pcf[C_SOLE:C_SOLE + 9] = wm.sole
        self.pst = np.zeros(N_PST + 3 * ctrl.model.nv)
        d = ctrl.data
        self.args = (d.qpos, d.qvel, d.qfrc_applied, d.xpos, d.xmat, self.ncon, self.cons_f, self.cons_i,
                     self.pst, pis, pcf)

    @staticmethod
    def usable(ctrl, views) -> bool:
        """The views still show ``ctrl.data``'s contacts (checked at a step's start)."""
        d = ctrl.data
        return (views is not None and d.ncon > 0 and int(views[0][0]) == d.ncon
                and d.contact.dist.ctypes.data == views[1].ctypes.data)

    @property
    def overflowed(self) -> bool:
        """A step had more contacts than the views hold (its floor impulse is short): rerun it."""
        return bool(self.pis[Q_OVERFLOW])

    @property
    def work(self) -> float:
        return float(self.pst[S_WORK])

    @property
    def delivered(self) -> float:
        return float(self.pst[S_DELIV])

    def finish(self) -> float:
        """At heel strike: book the last step, switch the force off; returns the rest of the impulse."""
        c = self.ctrl
        m, d = c.model, c.data
        push_settle(m._address, d._address, float(d.time), d.qvel, d.xpos, d.xmat, self.ncon, self.cons_f,
                    self.cons_i, self.pst, self.pis)
        d.qfrc_applied[:] = 0.0
        return max(self.P - self.delivered, 0.0)

    def summary(self, t_predicted_s: float) -> dict:
        pst = self.pst
        return {"t_start_s": self.t_start, "t_predicted_heel_strike_s": t_predicted_s, "duration_s": self.T,
                "delivered_Ns": self.delivered, "remaining_Ns": max(self.P - self.delivered, 0.0),
                "applied_impulse": pst[S_APP:S_APP + 3].copy(), "floor_impulse": pst[S_FLOOR:S_FLOOR + 3].copy(),
                "work_J": self.work, "stance_lift_max_m": float(pst[S_LIFT]), "steps": int(self.pis[Q_STEPS]),
                "t_first_s": None, "momentum_first": None, "momentum_end": None}
