"""Event-driven explicit Runge-Kutta integration of one continuous phase, compiled with numba.

The scheme is Dormand and Prince's 8(5,3) pair (DOP853) with the usual step-size
control; its Butcher tableau and the coefficients of its 7th-order continuous extension
are read from SciPy (``scipy.integrate._ivp``) as data. Whole phases run in compiled code,
so there is no Python work per integration step.

A recorded trajectory is sampled on a fixed time grid from the continuous extension of
each accepted step (three more right-hand sides per step), so recording does not change
the steps taken: a recorded step map is bit-identical to an unrecorded one.

Events are scalar functions with a direction, in the shape of ``solve_ivp`` events.
A sign change over an accepted step is located by the Illinois (regula falsi)
method on the length of a *fresh* DOP853 step from the start of that step, so an
event time and state carry the integrator's full order of accuracy rather than an
interpolant's.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from mjgait.engines.analytic.dynamics import rhs_state_into, rhs_state_torques_into
from mjgait.engines.analytic.events import (  # noqa: F401 - the event names: re-exported, their home is events
    EV_DIRECTION,
    EV_KNEE_RELEASE,
    EV_NAMES,
    EV_STANCE_LIFT,
    N_EV,
    REARM_HEIGHT_M,
    events_into,
    is_before,
    lower,
)
from mjgait.infra.jit import njit

__all__ = ["EV_NAMES", "EV_DIRECTION", "N_EV", "integrate_phase", "phase_rhs", "event_values", "phase_mode",
           "phase_limits"]

_NS = _dop.N_STAGES  # 12
_B = np.ascontiguousarray(_dop.B)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_NX = _dop.N_STAGES_EXTENDED  # 16: the stages, the end point, and three for the continuous extension
_AX = np.ascontiguousarray(_dop.A)
_CX = np.ascontiguousarray(_dop.C)
_DX = np.ascontiguousarray(_dop.D)  # (4, 16)



def phase_mode(contact: int, sw_locked: bool, K0: float) -> tuple[int, bool, float]:
    """The continuous mode of a phase as :func:`integrate_phase` takes it: the stance contact
    (``CONTACT_ARC``, ``CONTACT_TOE``), whether the swing knee is locked, and the contact's x
    constant (m; the arc: centre x + R * shank_st, the toe: its x). The types are fixed here
    (int, bool, float), so that the compiled integrator is specialised once."""
    return int(contact), bool(sw_locked), float(K0)


def phase_limits(rtol: float, atol: float, h_max: float, y_fall: float, y_floor: float,
                 rec_dt: float) -> tuple[float, ...]:
    """The step's constants as :func:`integrate_phase` takes them (see there), as floats."""
    return float(rtol), float(atol), float(h_max), float(y_fall), float(y_floor), float(rec_dt)


@njit(cache=True)
def phase_rhs(y, model, contact, sw_locked, K0):
    """dy/dt and the multipliers (3,) for y = (Q, Qd) (12,) in single support: the stance contact's (2)
    and the locked swing knee's reaction torque (N m, + pushing; 0 with the knee free).

    ``model``: a :class:`mjgait.engines.analytic.dynamics.CompiledModel` (its scratch array is used).
    With joint torques the state is y = (Q, Qd, t, W) (16,): the time since the step's start and
    the work done by each joint's torque (mjgait.walker.torques), whose rates are 1 and the joint powers.
    """
    dy = np.empty(y.shape[0])
    _rhs_row(y, model, contact, sw_locked, K0, dy)
    return dy, _multipliers(model.work)


@njit(cache=True, inline="always")
def _multipliers(work):
    """The multipliers (3,) that the last right-hand side left in ``work``: the stance contact's (2) and the
    locked swing knee's reaction torque."""
    lam = np.empty(3)
    lam[0] = work[138]
    lam[1] = work[139]
    lam[2] = work[143]
    return lam


@njit(cache=True, _nrt=False)
def _flat_stage(y, fl, work, contact, sw_locked, K, s):
    """dy/dt at the state y (12,) into row s of K, from :func:`rhs_state_into` on the flat array ``fl``: what
    :func:`_rhs_row` computes, without passing the walker's tuple of arrays."""
    rhs_state_into(y, fl, work, contact, sw_locked)
    for i in range(6):
        K[s, i] = y[6 + i]
        K[s, 6 + i] = work[132 + i]


@njit(cache=True)
def _rhs_row(y, model, contact, sw_locked, K0, out):
    """dy/dt of :func:`phase_rhs` into ``out`` (n,), without allocating (the stages' inner call); the
    contact multipliers stay in ``model.work[138:140]``."""
    n = y.shape[0]
    work = model.work
    if n > 12:
        model.clock[0] = y[12]
    rhs_state_torques_into(y, model, contact, sw_locked)
    for i in range(6):
        out[i] = y[6 + i]
        out[6 + i] = work[132 + i]
    if n > 12:
        out[12] = 1.0
        for i in range(3):
            out[13 + i] = work[140 + i]


@njit(cache=True)
def event_values(y, model, contact, sw_locked, K0, y_fall, y_floor=0.0):
    """All event functions (N_EV,) at state y; see EV_NAMES and :func:`mjgait.engines.analytic.events.events_into`.
    ``y_floor``: the height (m) of the floor under the swing foot (heel strike is its sole reaching it)."""
    _, lam = phase_rhs(y, model, contact, sw_locked, K0)
    g = np.empty(N_EV)
    events_into(g, y, lam, model.flat, contact, y_fall, y_floor)
    return g


@njit(cache=True, _nrt=False)
def _stages(y, h, K, s_from, s_to, model, contact, sw_locked, K0, yy):
    """Stages s_from..s_to-1 of DOP853 (its extended tableau) into K, from the stages before them.

    Without joint torques each stage's right-hand side is :func:`rhs_state_into` on the walker's flat
    array (what :func:`_rhs_row` computes, without passing the walker's tuple of arrays once per stage:
    see :class:`mjgait.engines.analytic.dynamics.CompiledModel`)."""
    n = y.shape[0]
    flat = n == 12 and not model.torque_on  # no joint torques: the flat array (and no time or work entries)
    fl = model.flat
    work = model.work
    for s in range(s_from, s_to):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += _AX[s, j] * K[j, i]
            yy[i] = y[i] + h * acc
        if flat:
            _flat_stage(yy, fl, work, contact, sw_locked, K, s)
        else:
            _rhs_row(yy, model, contact, sw_locked, K0, K[s])


@njit(cache=True)
def _rk_step(y, k0, h, model, contact, sw_locked, K0, K, yy):
    """One DOP853 step of size h from y (with k0 = f(y)); fills K (13, 12), uses the buffer yy (12,).

    Returns (y_new, lam_new): the new state and the constraint multipliers there
    (from the last, first-same-as-last stage, which the event functions reuse).
    """
    n = y.shape[0]
    for i in range(n):  # rows copied element by element (see _record)
        K[0, i] = k0[i]
    _stages(y, h, K, 1, _NS, model, contact, sw_locked, K0, yy)
    y_new = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(_NS):
            acc += _B[j] * K[j, i]
        y_new[i] = y[i] + h * acc
    if n == 12 and not model.torque_on:  # the last stage on the flat array, as _stages computes the others
        _flat_stage(y_new, model.flat, model.work, contact, sw_locked, K, _NS)
        return y_new, _multipliers(model.work)
    _rhs_row(y_new, model, contact, sw_locked, K0, K[_NS])  # with joint torques, as _stages computes the others
    return y_new, _multipliers(model.work)


@njit(cache=True, _nrt=False)
def _err_norm(y, y_new, K, h, rtol, atol):
    n = y.shape[0]
    e5 = 0.0
    e3 = 0.0
    for i in range(n):
        sc = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        s5 = 0.0
        s3 = 0.0
        for j in range(_NS + 1):
            s5 += K[j, i] * _E5[j]
            s3 += K[j, i] * _E3[j]
        e5 += (s5 / sc) ** 2
        e3 += (s3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * n)


@njit(cache=True)
def _record(rec_t, rec_y, n_rec, t, y):
    """Append (t, y) to the record arrays if there is room; returns the new count."""
    if n_rec < rec_t.shape[0]:
        rec_t[n_rec] = t
        # element by element: an array assigned to a slice compiles numba's shape-error message (its string
        # formatting: about 2.5 s of CPU for each compiled entry point that has one)
        for i in range(12):
            rec_y[n_rec, i] = y[i]
        n_rec += 1
    return n_rec


@njit(cache=True, _nrt=False)
def _dense_coefficients(y, y_new, h, model, contact, sw_locked, K0, K, F, yy):
    """The continuous extension of the accepted step y -> y_new (size h) into F (7, n).

    ``K`` (16, n) holds the step's stages in rows 0-11 and f(y_new) in row 12; rows 13-15
    are filled here (three more right-hand sides). The interpolant is evaluated by :func:`_dense_at`.
    """
    n = y.shape[0]
    _stages(y, h, K, _NS + 1, _NX, model, contact, sw_locked, K0, yy)
    for i in range(n):
        dlt = y_new[i] - y[i]
        F[0, i] = dlt
        F[1, i] = h * K[0, i] - dlt
        F[2, i] = 2.0 * dlt - h * (K[_NS, i] + K[0, i])
        for r in range(4):
            acc = 0.0
            for j in range(_NX):
                acc += _DX[r, j] * K[j, i]
            F[3 + r, i] = h * acc


@njit(cache=True, _nrt=False)
def _dense_at(y, F, x, out):
    """The continuous extension at the step fraction x in [0, 1] into ``out`` (n,)."""
    n = y.shape[0]
    for i in range(n):
        acc = 0.0
        for r in range(6, -1, -1):  # nested form, x and (1 - x) alternating from the highest term
            acc += F[r, i]
            acc *= x if r % 2 == 0 else 1.0 - x
        out[i] = y[i] + acc


@njit(cache=True)
def _record_grid(rec_t, rec_y, n_rec, t, h, t_stop, rec_dt, y, F, buf, closed=False):
    """Append the grid samples k * rec_dt in (t, t_stop) (t_stop <= t + h) of the step from (t, y)
    with continuous extension F, or in (t, t_stop] when ``closed`` (an accepted step that ends on
    a grid time has that sample: the next step's interval starts after it); returns the new count."""
    k = np.floor(t / rec_dt) + 1.0
    while n_rec < rec_t.shape[0]:
        tk = k * rec_dt
        if tk > t_stop or (tk == t_stop and not closed):
            break
        if tk > t:  # t / rec_dt may round below a grid time that t is on: that sample is the last step's
            _dense_at(y, F, (tk - t) / h, buf)
            n_rec = _record(rec_t, rec_y, n_rec, tk, buf)
        k += 1.0
    return n_rec


@njit(cache=True)
def _event_on_extension(e, y, F, x, model, contact, sw_locked, K0, y_fall, y_floor, buf, lam, g):
    """Event function ``e`` at the step fraction x of the continuous extension F of the step from y
    (``buf``, ``g``: buffers for the state and the event functions there)."""
    _dense_at(y, F, x, buf)
    if e == EV_STANCE_LIFT or e == EV_KNEE_RELEASE:  # the reactions need the right-hand side there
        lam = phase_rhs(buf, model, contact, sw_locked, K0)[1]
    events_into(g, buf, lam, model.flat, contact, y_fall, y_floor)
    return g[e]


@njit(cache=True)
def _fresh_event_value(e, y, k0, hm, model, contact, sw_locked, K0, y_fall, y_floor, Kt, yy, g):
    """A fresh DOP853 step of length hm from y: (the state there, event ``e``'s value there); ``g``: a
    buffer for the event functions."""
    ym, lam_m = _rk_step(y, k0, hm, model, contact, sw_locked, K0, Kt, yy)
    events_into(g, ym, lam_m, model.flat, contact, y_fall, y_floor)
    return ym, g[e]


@njit(cache=True)
def _locate_event(e, y, k0, h, g0, g1, y_new, F, t, model, contact, sw_locked, K0, y_fall, y_floor, Kt, yy, buf,
                  gbuf):
    """The step length in (0, h] at which event ``e`` (value g0 at the step's start, g1 at its end,
    on the other side) is reached, and the state there from a fresh DOP853 step of that length (so
    an event state has the integrator's full accuracy, not the interpolant's).

    The crossing is found on the step's continuous extension F first (regula falsi, no fresh
    steps; accurate to the extension's ~1e-10 s), then corrected by Newton steps on fresh steps'
    event values (slope from the extension; from 1e-10 s away one step leaves ~1e-16 s): the
    state returned is on or past the event surface, with a correction below 1e-14 s (times the
    time, beyond 1 s). Where that does not come about in four fresh steps, the Illinois
    iteration on fresh steps over the bracket left decides, to a bracket of that width.
    """
    lam = np.zeros(3)
    tol = 1e-14 * max(1.0, abs(t))
    # 1. Illinois on the extension over the step fraction x in [0, 1]
    xa, ga, xb, gb = 0.0, g0, 1.0, g1
    side = 0
    for _it in range(100):
        xm = (xa * gb - xb * ga) / (gb - ga)
        if not (xa < xm < xb):
            xm = 0.5 * (xa + xb)
        gm = _event_on_extension(e, y, F, xm, model, contact, sw_locked, K0, y_fall, y_floor, buf, lam, gbuf)
        if is_before(gm, g0):
            xa, ga = xm, gm
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            xb, gb = xm, gm
            if side == 1:
                ga *= 0.5
            side = 1
        if (xb - xa) * h <= 0.1 * tol or gm == 0.0:
            break
    # dg/dh there, from the extension (central difference over 1e-6 of the step)
    xl, xr = max(0.0, xb - 1e-6), min(1.0, xb + 1e-6)
    slope = (_event_on_extension(e, y, F, xr, model, contact, sw_locked, K0, y_fall, y_floor, buf, lam, gbuf)
             - _event_on_extension(e, y, F, xl, model, contact, sw_locked, K0, y_fall, y_floor, buf, lam, gbuf)) \
        / ((xr - xl) * h)
    # 2. fresh steps: at the estimate, then Newton corrections; from before the surface they aim
    # just past it, and a point past it whose correction is below tol ends the search
    a_h, b_h, yb = 0.0, h, y_new
    ga_h, gb_h = g0, g1
    hm = xb * h
    if slope != 0.0 and np.isfinite(slope):
        for _k in range(4):
            if not (a_h < hm <= b_h):
                break
            ym, gm = _fresh_event_value(e, y, k0, hm, model, contact, sw_locked, K0, y_fall, y_floor, Kt, yy, gbuf)
            before = is_before(gm, g0)
            if before:
                a_h, ga_h = hm, gm
            else:
                b_h, gb_h, yb = hm, gm, ym
            d = -gm / slope
            if (not before and abs(d) <= tol) or b_h - a_h <= tol:
                return b_h, yb
            hm = hm + d + (0.5 * tol * (1.0 if d >= 0.0 else -1.0) if before else 0.0)
    # 3. Illinois on fresh steps over the bracket [a_h, b_h]
    ga, gb = ga_h, gb_h
    side = 0
    for _it in range(80):
        hm = (a_h * gb - b_h * ga) / (gb - ga)
        if not (a_h < hm < b_h):
            hm = 0.5 * (a_h + b_h)
        ym, gm = _fresh_event_value(e, y, k0, hm, model, contact, sw_locked, K0, y_fall, y_floor, Kt, yy, gbuf)
        if is_before(gm, g0):
            a_h = hm
            ga = gm
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            b_h = hm
            gb = gm
            yb = ym
            if side == 1:
                ga *= 0.5
            side = 1
        if b_h - a_h <= tol or gm == 0.0:
            break
    return b_h, yb


@njit(cache=True, nogil=True)
def integrate_phase(y0, t0, t_end, h0, model, mode, limits, active, rec, n_rec):
    """Integrate single support from (t0, y0) to the first active event or t_end.

    Parameters
    ----------
    y0 : (12,) state (Q, Qd), or (16,) (Q, Qd, t, W) with joint torques (see phase_rhs).
    h0 : first step size to try (s).
    model : the walker (:class:`mjgait.engines.analytic.dynamics.CompiledModel`).
    mode : (contact, sw_locked, K0), the phase's continuous mode (:func:`phase_mode`).
    limits : (rtol, atol, h_max, y_fall, y_floor, rec_dt), the step's constants (:func:`phase_limits`):
        tolerances, the largest step (s), the fall height (m), the height (m) of the floor under
        the swing foot (0: the stance foot's level) and the record spacing: rec_dt > 0 records the
        phase's start, the samples at the times k * rec_dt inside the phase (from each accepted
        step's continuous extension, which leaves the steps unchanged) and the state at the event
        that ends it; 0 records every accepted step.
    active : (N_EV,) int, 1 where the event is watched.
    rec : (rec_t, rec_y, g_min): preallocated record arrays (cap,), (cap, 12), whose rows from
        n_rec on are filled (when the capacity allows), and (N_EV,) the smallest value of each
        event function so far, lowered here at the phase's start and at every accepted step
        that does not cross an event (the step's margins).
    n_rec : rows of the record already filled.

    Returns
    -------
    (t, y, event, h_next, n_rec, ok): event is the index of the event that ended the phase
    (-1: t_end reached); ok is False when the step size collapsed.
    """
    contact, sw_locked, K0 = mode
    rtol, atol, h_max, y_fall, y_floor, rec_dt = limits
    rec_t, rec_y, g_min = rec
    n = y0.shape[0]
    K = np.empty((_NX, n))
    Kt = np.empty((_NS + 1, n))
    yy = np.empty(n)
    grid = rec_dt > 0.0
    F = np.empty((7, n))
    buf = np.empty(n)
    model.clock[1] = t0  # the torque windows' state over this phase (it never straddles an edge)
    t = t0
    y = y0.copy()
    k0, lam0 = phase_rhs(y, model, contact, sw_locked, K0)
    fl = model.flat
    g_old = np.empty(N_EV)  # the event functions at the step's start and end (swapped as it is accepted)
    g_new = np.empty(N_EV)
    gbuf = np.empty(N_EV)
    events_into(g_old, y, lam0, fl, contact, y_fall, y_floor)
    lower(g_min, g_old)
    h = min(h0, h_max)
    n_rec = _record(rec_t, rec_y, n_rec, t, y)
    while True:
        if t + h >= t_end:
            h = t_end - t
        y_new, lam_new = _rk_step(y, k0, h, model, contact, sw_locked, K0, K, yy)
        err = _err_norm(y, y_new, K, h, rtol, atol)
        if err > 1.0 or not np.all(np.isfinite(y_new)):
            fac = 0.2 if not np.isfinite(err) else max(0.2, 0.9 * err ** (-1.0 / 8.0))
            h *= fac
            if h < 1e-12:
                return t, y, -1, h, n_rec, False
            continue
        events_into(g_new, y_new, lam_new, fl, contact, y_fall, y_floor)
        dense = False  # the continuous extension of this step, formed when first needed
        # earliest event crossing in this step
        best = -1
        best_h = h
        best_y = y_new
        for e in range(N_EV):
            if active[e] == 0:
                continue
            d = EV_DIRECTION[e]
            if not ((d < 0 and g_old[e] > 0.0 and g_new[e] <= 0.0) or
                    (d > 0 and g_old[e] < 0.0 and g_new[e] >= 0.0)):
                continue
            if not dense:
                _dense_coefficients(y, y_new, h, model, contact, sw_locked, K0, K, F, yy)
                dense = True
            b_h, yb = _locate_event(e, y, k0, h, g_old[e], g_new[e], y_new, F, t, model, contact, sw_locked,
                                    K0, y_fall, y_floor, Kt, yy, buf, gbuf)
            if b_h < best_h or best < 0:
                best = e
                best_h = b_h
                best_y = yb
        if best >= 0:
            t_ev = t + best_h
            if grid:
                n_rec = _record_grid(rec_t, rec_y, n_rec, t, h, t_ev, rec_dt, y, F, buf)
            n_rec = _record(rec_t, rec_y, n_rec, t_ev, best_y)
            return t_ev, best_y, best, h, n_rec, True
        if grid:
            _dense_coefficients(y, y_new, h, model, contact, sw_locked, K0, K, F, yy)
            n_rec = _record_grid(rec_t, rec_y, n_rec, t, h, t + h, rec_dt, y, F, buf, True)
        t += h
        y = y_new
        k0 = K[_NS].copy()
        g_old, g_new = g_new, g_old
        lower(g_min, g_new)
        if not grid:
            n_rec = _record(rec_t, rec_y, n_rec, t, y)
        if t >= t_end:
            return t, y, -1, h, n_rec, True
        fac = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err ** (-1.0 / 8.0)))
        h = min(h * fac, h_max)
