"""The gait controller's inner loop, compiled: ``mj_step`` and the per-step guards in one numba function.

:func:`advance` runs MuJoCo steps of single support and, after each, the tests that
:mod:`mjgait.engines.mujoco.controller` makes on every step: the toe, knee-strike and
heel-strike guards with their linear crossing predictions (which decide the snapshots),
the swing-floor contact's state machine (:class:`~mjgait.engines.mujoco.perturb.SwingFloorContact`)
while its foot is far from the floor, and the failure checks. It calls MuJoCo's C
``mj_step`` and ``mj_getState`` directly (by symbol, from the ``libmujoco`` that the
``mujoco`` package ships), with the GIL released, and returns to the controller only
when Python has work to do (see the ``C_*`` codes): an event to localise, a knee-strike
loss to read, a scuff to log, a failure, the swing foot near the
floor, or ``max_steps`` steps done (1 while joint torques act: their Python hooks run around
every step). A push-off with duration runs inside the loop
(:mod:`~mjgait.engines.mujoco.push_kernel`).

The guards are the same float expressions as before (and :func:`sole_lowest_world`, the
one sole geometry), evaluated in the same order, so the step map is unchanged bit for bit;
``tests/test_mujoco_kernel.py`` holds it to the results of the former pure-Python loop.

The controller's state that persists between calls lives in the arrays ``ist`` (int64,
indices ``I_*``) and ``fst`` (float64, ``F_*``); constants in ``ci`` (``CI_*``) and ``cf``
(``CF_*``).

Caveat: a MuJoCo *error* (not a warning) inside these calls is not turned into a Python
exception (MuJoCo's default handler ends the process); the walker's small fixed model
raises none (its arena holds every contact it can make).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import threading
from collections.abc import Iterator

import numpy as np

from mjgait.engines.mujoco import push_kernel as pk
from mjgait.engines.mujoco.mjlib import library_path
from mjgait.engines.mujoco.mjlib import mj_getState as _mj_getState
from mjgait.engines.mujoco.mjlib import mj_step as _mj_step
from mjgait.infra.jit import njit
from mjgait.walker.sole import sole_lowest_world

__all__ = ["advance", "library_path", "no_push", "timers_off", "warm"]


#: MuJoCo's timer callback: the Python bindings install one (reading a clock about 16 times per
#: mj_step, 17 % of the walker's step); NULL switches MuJoCo's profiling timers (``MjData.timer``) off
_TIME_CALLBACK = ctypes.c_void_p.in_dll(ctypes.CDLL(library_path()), "mjcb_time")
_timers = {"lock": threading.Lock(), "depth": 0, "saved": None}


def _after_fork_in_child() -> None:
    # a child forked while another thread ran a step: no step runs here, the timers come back
    if _timers["depth"]:
        _TIME_CALLBACK.value = _timers["saved"]
    _timers.update(lock=threading.Lock(), depth=0, saved=None)


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_after_fork_in_child)


@contextlib.contextmanager
def timers_off() -> Iterator[None]:
    """MuJoCo's profiling timers off in this process while the block runs (nested and concurrent
    blocks: off from the first entry to the last exit, then the callback is put back). They are
    diagnostics only (``MjData.timer``); no result depends on them."""
    with _timers["lock"]:
        if _timers["depth"] == 0:
            _timers["saved"] = _TIME_CALLBACK.value
            _TIME_CALLBACK.value = None
        _timers["depth"] += 1
    try:
        yield
    finally:
        with _timers["lock"]:
            _timers["depth"] -= 1
            if _timers["depth"] == 0:
                _TIME_CALLBACK.value = _timers["saved"]

# --- return codes
C_LIMIT, C_DONE, C_SWING, C_FALL, C_BACK, C_LIFT, C_NO_HS, C_TRIPPED = range(8)
# --- integer state
(I_K, I_SNAP_K, I_TAKE_SNAP, I_SNAPPED, I_ON_TOE, I_SW_LOCKED, I_KNEE_ARMED, I_HEEL_WATCH, I_KS_PENDING,
 I_SWING, I_SWING_OPEN, I_EV, I_SCUFF, I_KS_DUE, I_REC_DUE, I_NREC, N_IST) = range(17)
# --- float state
# (F_M_*: the margins the loop's checks find, the smallest over the step; see mjgait.engines.automaton)
F_TIME, F_G_TOE, F_G_KNEE, F_Z_PREV, F_EVENT, F_Z_ST, F_M_FALL, F_M_BACK, F_M_LIFT, F_M_TRIP, N_FST = range(11)
# --- integer constants
(CI_SH, CI_SK, CI_SA, CI_WH, CI_WK, CI_WA, CI_IX, CI_IZ, CI_VX, CI_N_MAX, CI_CHECK_EVERY, CI_RECORD_EVERY,
 CI_ARC_W, CI_TOE_W, CI_SIG, N_CI) = range(16)
# --- float constants
(CF_LT, CF_LS, CF_R, CF_CX, CF_CY, CF_A_TOE, CF_A_HEEL, CF_TOE_F, CF_TOE_U, CF_HEEL_F, CF_HEEL_U, CF_TOE_PHI,
 CF_CROUCH, CF_HS_MARGIN, CF_Z_TOUCH, CF_Y_FALL, CF_LIFT_TOL, CF_T_LIFT_OFF, CF_DT, CF_LIFT_M, CF_CONTACT_MARGIN,
 CF_NEAR_M, CF_TOE_SX, CF_TOE_SZ, CF_TOE_RAD, N_CF) = range(26)
# --- events (I_EV) and swing-contact states (I_SWING)
EV_NONE, EV_TOE, EV_KNEE, EV_HEEL = range(4)
SW_OFF, SW_WAITING, SW_ARMED, SW_DONE = range(4)
SWING_STATES = {"waiting": SW_WAITING, "armed": SW_ARMED, "done": SW_DONE}
SWING_NAMES = {v: k for k, v in SWING_STATES.items()}
#: the swing foot's contact capsule lower than this (m) at a step's start: that step may have
#: a floor contact (MuJoCo's contact margin is 1e-6 m), so Python's SwingFloorContact reads the
#: contact forces; higher, there is none and the compiled loop runs its state machine
NEAR_M = 1e-3


@njit(cache=True, nogil=True)
def _sole(q, h, k, a, ix, iz, cf):
    """The leg's sole lowest point (x, z) from qpos (the controller's ``sole_xz``)."""
    th = q[h]
    shk = th + q[k]
    ax = q[ix] + cf[CF_LT] * math.sin(th) + cf[CF_LS] * math.sin(shk)
    az = q[iz] - cf[CF_LT] * math.cos(th) - cf[CF_LS] * math.cos(shk)
    x, z, _ = sole_lowest_world(ax, az, shk + q[a], cf[CF_R], cf[CF_CX], cf[CF_CY], cf[CF_A_TOE], cf[CF_A_HEEL],
                                cf[CF_TOE_F], cf[CF_TOE_U], cf[CF_HEEL_F], cf[CF_HEEL_U])
    return x, z


@njit(cache=True, nogil=True)
def _circle_low(q, h, k, a, iz, cf):
    """Lowest z of the foot's whole arc circle (its contact capsule): no floor contact of
    the foot's geoms is possible above ``CF_NEAR_M`` (the toe sphere lies inside the circle)."""
    th = q[h]
    shk = th + q[k]
    az = q[iz] - cf[CF_LT] * math.cos(th) - cf[CF_LS] * math.cos(shk)
    phi = shk + q[a]
    return az + cf[CF_CX] * math.sin(phi) + cf[CF_CY] * math.cos(phi) - cf[CF_R]


@njit(cache=True, nogil=True)
def _toe_low(q, h, k, a, iz, cf):
    """Lowest z of the leg's toe sphere (its centre ``CF_TOE_SX``, ``CF_TOE_SZ`` in the foot frame, radius
    ``CF_TOE_RAD``): the stance foot's point of contact while it pivots on its toe. The arc's toe end, the
    sole's lowest point there, rises r (1 - cos phi) above it as the sphere rolls by phi."""
    th = q[h]
    shk = th + q[k]
    az = q[iz] - cf[CF_LT] * math.cos(th) - cf[CF_LS] * math.cos(shk)
    phi = shk + q[a]
    return az + cf[CF_TOE_SX] * math.sin(phi) + cf[CF_TOE_SZ] * math.cos(phi) - cf[CF_TOE_RAD]


@njit(cache=True, nogil=True)
def _swing_contacts(q, contype, ci, cf):
    """SwingFloorContact._set: the swing toe on, its arc on while the lowest point is on the arc."""
    phi = q[ci[CI_WH]] + q[ci[CI_WK]] + q[ci[CI_WA]]
    contype[ci[CI_ARC_W]] = 1 if cf[CF_A_HEEL] <= -phi <= cf[CF_A_TOE] else 0
    contype[ci[CI_TOE_W]] = 1


@njit(cache=True, nogil=True)
def _guard(g, gp, f_event, ev, code, ist):
    """One falling event guard after a step: g now, gp a step ago. A crossing (g <= 0) at the step
    fraction gp / (gp - g) earlier than ``f_event`` becomes the event ``code``; otherwise, if the
    linear prediction says the next step will cross, ask for a snapshot. Returns (f_event, ev)."""
    if g <= 0.0:
        f = gp / (gp - g)
        if f < f_event:
            return f, code
    elif 3.0 * g - 2.0 * gp <= 0.0:
        ist[I_TAKE_SNAP] = 1
    return f_event, ev


@njit(cache=True, nogil=True)
def advance(mp, dp, snap_ptr, qpos, qvel, contype, rbuf, ist, fst, ci, cf, push, max_steps, post):
    """Run steps until Python has work (returns a ``C_*`` code); ``post``: finish the current
    step from the heel guard on (after Python's swing-contact step, ``C_SWING``). Every
    ``record_every`` steps a row (time, qpos, qvel) goes into ``rbuf[ist[I_NREC]]``.
    ``push``: the arguments of :func:`~mjgait.engines.mujoco.push_kernel.push_before` after the
    time (:class:`~mjgait.engines.mujoco.push_kernel.KernelPushoff`'s ``args``), its force applied
    before every step when on. ``max_steps`` 0: nothing (:func:`warm`)."""
    if max_steps <= 0:
        return C_LIMIT
    _, _, qfrc, xpos, xmat, ncon, cons_f, cons_i, pst, pis, pcf = push
    push_on = pis[pk.Q_ON] != 0
    sh, sk, sa = ci[CI_SH], ci[CI_SK], ci[CI_SA]
    wh, wk, wa = ci[CI_WH], ci[CI_WK], ci[CI_WA]
    ix, iz = ci[CI_IX], ci[CI_IZ]
    toe_phi, crouch, z_touch = cf[CF_TOE_PHI], cf[CF_CROUCH], cf[CF_Z_TOUCH]
    margin, dt = cf[CF_HS_MARGIN], cf[CF_DT]
    check_every, record_every = ci[CI_CHECK_EVERY], ci[CI_RECORD_EVERY]
    k = ist[I_K]
    t = fst[F_TIME]
    n = 0
    while True:
        if not post:
            swing = ist[I_SWING]
            low_prev = _circle_low(qpos, wh, wk, wa, iz, cf) if swing == SW_ARMED else 1.0
            if push_on:  # the push-off with duration: this step's force (before the snapshot)
                pk.push_before(mp, dp, t, qpos, qvel, qfrc, xpos, xmat, ncon, cons_f, cons_i, pst, pis, pcf)
            if ist[I_TAKE_SNAP]:
                _mj_getState(mp, dp, snap_ptr, ci[CI_SIG])
                ist[I_SNAP_K] = k
                ist[I_SNAPPED] = 1
            else:
                ist[I_SNAPPED] = 0
            _mj_step(mp, dp)
            t += dt
            k += 1
            n += 1
            ist[I_TAKE_SNAP] = 0
            ist[I_EV] = EV_NONE
            ist[I_SCUFF] = 0
            ist[I_KS_DUE] = 0
            ist[I_REC_DUE] = 0
            f_event = 2.0
            ev = EV_NONE
            # --- toe: the rolling contact reaches the toe end
            if not ist[I_ON_TOE]:
                g = qpos[sh] + qpos[sk] + qpos[sa] - toe_phi
                f_event, ev = _guard(g, fst[F_G_TOE], f_event, ev, EV_TOE, ist)
                fst[F_G_TOE] = g
            # --- knee strike: swing flexion falls back to the crouch angle (armed once flexed)
            if not ist[I_SW_LOCKED]:
                g = -qpos[wk] - crouch
                if ist[I_KNEE_ARMED]:
                    f_event, ev = _guard(g, fst[F_G_KNEE], f_event, ev, EV_KNEE, ist)
                elif g > 1e-9:
                    ist[I_KNEE_ARMED] = 1
                fst[F_G_KNEE] = g
            # --- the swing foot's floor contact (perturb.SwingFloorContact.after_step)
            if swing == SW_WAITING:
                if _sole(qpos, wh, wk, wa, ix, iz, cf)[1] > cf[CF_LIFT_M]:
                    ist[I_SWING] = SW_ARMED
                    _swing_contacts(qpos, contype, ci, cf)
            elif swing == SW_ARMED:
                if ist[I_SWING_OPEN] or low_prev < cf[CF_NEAR_M]:
                    # a floor force is possible: Python reads it (then calls back with post)
                    fst[F_EVENT] = f_event
                    ist[I_EV] = ev
                    ist[I_K] = k
                    fst[F_TIME] = t
                    return C_SWING
                # far from the floor: no contact in the last step, no force
                xs, zs = _sole(qpos, wh, wk, wa, ix, iz, cf)
                xst = _sole(qpos, sh, sk, sa, ix, iz, cf)[0]
                if qpos[wh] > 0.0 and xs > qpos[ix] + margin and xs > xst:  # heel_strike_allowed
                    fst[F_M_TRIP] = zs - cf[CF_CONTACT_MARGIN]
                    if zs <= cf[CF_CONTACT_MARGIN]:
                        ist[I_K] = k
                        fst[F_TIME] = t
                        return C_TRIPPED
                    contype[ci[CI_ARC_W]] = 0
                    contype[ci[CI_TOE_W]] = 0
                    ist[I_SWING] = SW_DONE
                else:
                    _swing_contacts(qpos, contype, ci, cf)
        else:  # the step Python's swing-contact test interrupted: it counts as this call's
            f_event = fst[F_EVENT]
            ev = ist[I_EV]
            post = False
            n = 1
        # --- heel strike: the swing sole crosses the floor downward inside the window
        if qpos[wh] > 0.0:
            xs, zs = _sole(qpos, wh, wk, wa, ix, iz, cf)
            zs -= z_touch
            if not ist[I_HEEL_WATCH]:
                ist[I_HEEL_WATCH] = 1
                fst[F_Z_PREV] = zs
            else:
                zp = fst[F_Z_PREV]
                if zs <= 0.0 < zp:
                    xst = _sole(qpos, sh, sk, sa, ix, iz, cf)[0]
                    if xs > qpos[ix] + margin and xs > xst:  # heel_strike_allowed
                        f = zp / (zp - zs)
                        if f < f_event:
                            f_event, ev = f, EV_HEEL
                    else:
                        ist[I_SCUFF] = 1  # scuffing in mid-swing (Python logs it)
                elif zs > 0.0 and 3.0 * zs - 2.0 * zp <= 0.0:
                    ist[I_TAKE_SNAP] = 1
                fst[F_Z_PREV] = zs
        ist[I_K] = k
        fst[F_TIME] = t
        fst[F_EVENT] = f_event
        ist[I_EV] = ev
        # --- failures (and their margins)
        m_fall = qpos[iz] - cf[CF_Y_FALL]
        if m_fall < fst[F_M_FALL]:
            fst[F_M_FALL] = m_fall
        if qpos[iz] < cf[CF_Y_FALL]:
            return C_FALL
        if k % check_every == 0:
            vx = qvel[ci[CI_VX]]
            if vx < fst[F_M_BACK]:
                fst[F_M_BACK] = vx
            if vx < 0.0:
                return C_BACK
            # the stance foot's contact point: the sole's lowest point, or on the toe the toe sphere's
            # (CF_TOE_RAD < 0: the sole's there too, the former check; ControllerOptions.toe_lift_at_sphere)
            if ist[I_ON_TOE] and cf[CF_TOE_RAD] >= 0.0:
                zst = _toe_low(qpos, sh, sk, sa, iz, cf)
            else:
                zst = _sole(qpos, sh, sk, sa, ix, iz, cf)[1]
            if t < cf[CF_T_LIFT_OFF] and cf[CF_LIFT_TOL] - zst < fst[F_M_LIFT]:
                fst[F_M_LIFT] = cf[CF_LIFT_TOL] - zst
            if zst > cf[CF_LIFT_TOL] and t < cf[CF_T_LIFT_OFF]:
                fst[F_Z_ST] = zst
                return C_LIFT
            if k >= ci[CI_N_MAX]:
                return C_NO_HS
        if k == ist[I_KS_PENDING]:
            ist[I_KS_DUE] = 1
        if record_every and k % record_every == 0:
            ist[I_REC_DUE] = 1
            row = rbuf[ist[I_NREC]]
            row[0] = t
            nq = qpos.shape[0]
            for i in range(nq):
                row[1 + i] = qpos[i]
            for i in range(qvel.shape[0]):
                row[1 + nq + i] = qvel[i]
            ist[I_NREC] += 1
        if ev != EV_NONE or ist[I_SCUFF] or ist[I_KS_DUE]:
            return C_DONE
        if n >= max_steps:
            return C_LIMIT


def no_push() -> tuple:
    """``advance``'s ``push`` argument when no push-off with duration acts (off, with the types of
    :class:`~mjgait.engines.mujoco.push_kernel.KernelPushoff`'s ``args``)."""
    f, f2, i4 = np.zeros(1), np.zeros((1, 1)), np.zeros(1, dtype=np.int32)
    return (f, f, f, f2, f2, i4, f, i4, f, np.zeros(pk.N_PIS, dtype=np.int64), f)


def warm() -> None:
    """Load the compiled loop now (from numba's cache, or compile it), with the argument types of
    the controller's calls: a process that then forks workers (a sweep's pool) hands it on to them."""
    f, i = np.zeros(1), np.zeros(1, dtype=np.int64)
    advance(0, 0, 0, f, f, np.zeros(1, dtype=np.int32), np.zeros((1, 1)), i, f, i, f, no_push(), 0, False)
    _, _, _, xpos, xmat, ncon, cons_f, cons_i, pst, pis, _ = no_push()
    pk.push_settle(0, 0, 0.0, f, xpos, xmat, ncon, cons_f, cons_i, pst, pis)  # nothing pending: returns
    sole_lowest_world(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.1, -0.1, 0.0, 0.0, 0.0, 0.0)
