"""The exact hybrid model: one step of the walker as an event-driven ODE with impulse maps.

A step runs from just after a heel strike (the Poincare section) to just after the
next one. Single support alternates between phases (stance foot rolling on its arc,
then pivoting on its toe; swing knee free, then locked); events end the phases:

* toe: the rolling contact reaches the toe end of the arc; the toe becomes a hinge
  (no impact: the contact point is at rest at that instant);
* knee strike: swing knee flexion falls back to the crouch angle; a perfectly
  inelastic impulse locks the knee (eq. 31 with the knee row added);
* heel strike: the swing foot's sole reaches the floor (guarded, see
  :meth:`AnalyticEngine._heel_guard`); then push-off (eq. 28) and the heel
  collision (eq. 31, e = 0) at one instant, and the legs swap roles;
* failures: stance foot lift (normal force < 0), fall (hip below half the leg
  length), hip moving backwards (checked during the phases and after each
  impulse), no heel strike within the time limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjgait.engines.analytic import CAPABILITIES
from mjgait.engines.analytic.dynamics import (
    CONTACT_ARC,
    CONTACT_TOE,
    compiled_model,
    constraints,
    potential_energy,
)
from mjgait.engines.analytic.impacts import StepFailure, Transition, double_support, knee_strike
from mjgait.engines.analytic.integrate import EV_NAMES, integrate_phase, integrate_phase_scipy, phase_rhs
from mjgait.engines.base import EngineOptions, map_threads
from mjgait.infra.jit import njit
from mjgait.walker.geometry import IX, IY, S1, S2, T1, T2, model_arrays, point_pos, sole_lowest
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status, StepResult
from mjgait.walker.section import SectionError, heuristic_guess, knee_unlock, section_to_full
from mjgait.walker.sole import heel_strike_allowed
from mjgait.walker.torques import WORK_KEYS, torque_breakpoints

__all__ = ["AnalyticEngine", "StepOptions", "Transition", "double_support"]

EV = {name: i for i, name in enumerate(EV_NAMES)}


@dataclass(frozen=True)
class StepOptions(EngineOptions):
    """Numerical and model options of the analytic step (the shared ones: :class:`EngineOptions`).

    rtol, atol: integration tolerances (rtol 1e-10 keeps fixed points within 1e-8 of rtol 1e-12's).
    record_dt_s: spacing of the recorded trajectory: the samples at k * record_dt_s come from the
        integrator's 7th-order continuous extension of each step, beside the exact states at the
        phases' starts and events; recording leaves the integration steps, and so the step map,
        unchanged (bit for bit).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    record_dt_s: float = 2e-3
    #: "compiled" (DOP853 in numba, the default) or "scipy" (solve_ivp's DOP853 on the same
    #: compiled right-hand side: the reference driver for checks and the benchmark baseline)
    integrator: str = "compiled"


class AnalyticEngine:
    """The paper's TMT model (appendix A.2-A.7) with exact event localisation.

    ``g_scale`` (7,) may scale gravity per body (upper body, stance thigh, shank,
    foot, swing thigh, shank, foot); ``pushoff_angle_rad`` fixes the push-off
    direction (from the vertical, + forward) instead of pointing it at the hip.
    Both exist for the paper's discussion experiments.
    """

    name = "analytic"
    #: what the step map can do (declared in :mod:`mjgait.engines.analytic`)
    capabilities = CAPABILITIES
    newton_tol = CAPABILITIES.newton_tol

    def __init__(self, options: StepOptions | None = None) -> None:
        self.options = options or StepOptions()

    # -- public API ---------------------------------------------------------------
    def step(self, v: np.ndarray, params: WalkerParams, *, record: bool = True,
             pushoff_angle_rad: float | None = None, floor_m: float = 0.0,
             start: tuple[np.ndarray, np.ndarray] | None = None) -> StepResult:
        """One step from the reduced section state ``v`` (3,); see mjgait.results.

        ``floor_m``: height (m) of the floor that this step's heel strike lands on,
        relative to the stance foot's floor (negative: a step down); the end state is
        shifted so that the new stance contact is at (0, 0) again
        (``StepResult.state_after_swap``, (12,)). ``start``: a full start state
        (Q (6,), Qd (6,)) with the stance contact at (0, 0), instead of ``v``'s (the
        step after a floor change, whose trailing foot is off the stance floor)."""
        v = np.asarray(v, dtype=float).copy()
        res = StepResult(engine=self.name, params=params, status=Status.OK, reason="", v_start=v)
        try:
            self._run(v, params, res, record=record, pushoff_angle_rad=pushoff_angle_rad,
                      floor_m=float(floor_m), start=start)
        except StepFailure as f:
            res.status, res.reason, res.v_end = f.status, f.reason, None
        except SectionError as e:
            res.status, res.reason, res.v_end = Status.INVALID_STATE, str(e), None
        return res

    def step_many(self, vs: list[np.ndarray], params: WalkerParams, **step_options) -> list[StepResult]:
        """``[step(v, params, record=False, **step_options) for v in vs]``, on two threads where two
        cores are free (:func:`mjgait.engines.base.map_threads`): the phases integrate in compiled
        code without the GIL, each thread with its own scratch arrays, so the results are bit-identical."""
        return map_threads(lambda v: self.step(v, params, record=False, **step_options), list(vs))

    def initial_guess(self, params: WalkerParams) -> np.ndarray:
        """A rough section state for a cold start (see mjgait.gait.solve.cold_start)."""
        return heuristic_guess(params)

    # -- internals ----------------------------------------------------------------
    def _run(self, v, p: WalkerParams, res: StepResult, *, record: bool, pushoff_angle_rad,
             floor_m: float = 0.0, start=None) -> None:
        o = self.options
        m = model_arrays(p)
        model = compiled_model(m)
        if start is None:
            Q, Qd, _ = section_to_full(v, p)
        else:
            Q, Qd = (np.array(a, dtype=float) for a in start)
        Qd, e_unlock = knee_unlock(Q, Qd, p)
        # with joint torques the state carries the time and each torque's work (phase_rhs)
        y = np.concatenate([Q, Qd, np.zeros(4)]) if model.torque_on else np.concatenate([Q, Qd])
        breaks = [b for b in torque_breakpoints(model.torque) if b < o.t_max_s] if model.torque_on else []
        R = p.foot_radius_m
        contact = CONTACT_ARC
        K0 = float(point_pos(Q, *m.point("centre", 0))[0] + R * Q[S1])
        sw_locked = False
        armed = True
        peak_done = False
        y_fall = o.fall_fraction * p.leg_length_m
        cap = int(o.t_max_s / o.record_dt_s) + 400 if record else 1
        rec_t = np.empty(cap)
        rec_y = np.empty((cap, 12))
        n_rec = 0
        h = 1e-3
        t = 0.0
        e_ks = 0.0
        max_res = 0.0
        events: list[tuple[str, float]] = []
        res.events = events
        # The unlocked swing knee starts at its extension limit with zero velocity: if
        # gravity and the hip motion would extend it further, it stays locked.
        dy, _ = phase_rhs(y, model, contact, False, K0)
        if e_unlock == 0.0 and dy[6 + T2] - dy[6 + S2] < 0.0:  # knee flexion acceleration (dy = (Qd, Qdd))
            sw_locked = True
            events.append(("knee_strike", 0.0))
            res.t_knee_strike_s = 0.0
        active = np.zeros(len(EV_NAMES), dtype=np.int64)
        integrate = integrate_phase if o.integrator == "compiled" else integrate_phase_scipy
        rec_dt = o.record_dt_s if record else 0.0
        while True:
            active[:] = 0
            active[EV["toe"]] = contact == CONTACT_ARC
            active[EV["knee_strike"]] = not sw_locked
            active[EV["heel_crossing"]] = armed
            active[EV["heel_rearm"]] = not armed
            active[EV["stance_lift"]] = 1
            active[EV["fall"]] = 1
            active[EV["hip_backwards"]] = 1
            active[EV["knee_peak"]] = (not sw_locked) and (not peak_done)
            while breaks and breaks[0] <= t:  # the torque windows' edges: phases restart there
                breaks.pop(0)
            t_end = breaks[0] if breaks else o.t_max_s
            t, y, ev, h, n_rec, ok = integrate(
                y, t, t_end, model, contact, sw_locked, K0, y_fall, active, o.rtol, o.atol,
                max(h, 1e-6), 1.0, rec_t, rec_y, n_rec, floor_m, rec_dt)
            if not ok:
                raise StepFailure(Status.SIM_ERROR, f"integration step size collapsed at t = {t:.4f} s")
            if ev < 0 and t_end < o.t_max_s:
                y = self._project(y, m, contact, sw_locked, K0)
                y[12] = t
                continue
            if ev < 0:
                raise StepFailure(Status.NO_HEEL_STRIKE, f"no heel strike within {o.t_max_s:g} s")
            name = EV_NAMES[ev]
            if name == "toe":
                contact = CONTACT_TOE
                K0 = float(point_pos(y[:6], *m.point("toe", 0))[0])
                events.append(("toe", t))
                res.t_toe_pivot_s = t
            elif name == "knee_strike":
                qd_new, loss, r = knee_strike(y[:6], y[6:12], model, contact, K0)
                max_res = max(max_res, r)
                y[6:12] = qd_new
                e_ks += loss
                sw_locked = True
                events.append(("knee_strike", t))
                res.t_knee_strike_s = t
                if y[6 + IX] <= 0.0:
                    raise StepFailure(Status.HIP_BACKWARDS, f"hip moves backwards after knee strike (t = {t:.3f} s)")
            elif name == "heel_crossing":
                if self._heel_guard(y[:6], m):
                    events.append(("heel_strike", t))
                    break
                # A crossing outside the guard is scuffing, which the model allows (the
                # foot passes through the floor in mid-swing); stop watching for heel
                # strike until the foot has come up through the floor again.
                armed = False
                events.append(("scuff", t))
            elif name == "heel_rearm":
                armed = True
            elif name == "knee_peak":
                peak_done = True
                events.append(("knee_peak", t))
            elif name == "stance_lift":
                raise StepFailure(Status.STANCE_FOOT_LIFT,
                                  f"stance foot would lift (normal force < 0) at t = {t:.3f} s")
            elif name == "fall":
                raise StepFailure(Status.FALL, f"hip fell below {y_fall:.3f} m at t = {t:.3f} s")
            elif name == "hip_backwards":
                raise StepFailure(Status.HIP_BACKWARDS, f"hip moves backwards at t = {t:.3f} s")
            y = self._project(y, m, contact, sw_locked, K0)
        # ---- heel strike: push-off then collision, at one instant -------------------
        _, _, r = constraints(y[:6], y[6:12], m.pa, m.pb, m.scalars, contact, sw_locked, True, K0)
        max_res = max(max_res, float(np.max(np.abs(r))))
        res.knee_locked_by_impact = not sw_locked
        Q = y[:6].copy()
        tr = double_support(Q, y[6:12].copy(), p, contact, pushoff_angle_rad, model)
        # ---- legs swap roles; shift x so that the new contact is at 0 -------------------
        perm = np.array([IX, IY, T2, S2, T1, S1])
        Qn = Q[perm].copy()
        Qn[IX] -= tr.lead_contact_x
        Qn[IY] -= floor_m  # the new stance contact (on the floor at floor_m) to y = 0
        Qdn = tr.qd_after_heel_strike[perm]
        res.v_end = np.array([Qn[S1], Qdn[S1], Qdn[T2]])
        res.step_time_s = t
        res.step_length_m = tr.lead_contact_x
        res.pushoff_direction_deg = math.degrees(math.atan2(tr.pushoff_direction[0], tr.pushoff_direction[1]))
        res.energy_J = {
            "pushoff": tr.pushoff_J,
            "pushoff_swing_leg": tr.pushoff_swing_leg_J,
            "pushoff_body": tr.pushoff_J - tr.pushoff_swing_leg_J,
            "heel_strike_loss": tr.heel_strike_loss_J,
            "knee_strike_loss": e_ks,
            "knee_unlock": e_unlock,
        }
        for i, k in enumerate(WORK_KEYS):  # the work of each joint torque over the step (0 without)
            res.energy_J[k] = float(y[13 + i]) if model.torque_on else 0.0
        res.state_after_swap = np.concatenate([Qn, Qdn])
        res.extra = {
            "max_constraint_residual": max_res,
            "heel_normal_impulse_Ns": tr.heel_normal_impulse_Ns,
            "trailing_contact_vy_m_s": tr.trailing_contact_vy_m_s,
            "pushoff_direction": tr.pushoff_direction,
            "pushoff_point": tr.pushoff_point,
            "state_before_pushoff": np.concatenate([Q, tr.qd_before]),
            "qd_after_pushoff": tr.qd_after_pushoff,
            "qd_after_heel_strike": tr.qd_after_heel_strike,
            "energy_total_end_J": float(tr.ke_bodies_before.sum() + potential_energy(Q, model)),
        }
        if record:
            if n_rec >= cap:
                raise StepFailure(Status.SIM_ERROR, "trajectory record overflowed")
            res.t = rec_t[:n_rec].copy()
            res.q = rec_y[:n_rec, :6].copy()
            res.qd = rec_y[:n_rec, 6:12].copy()

    def _heel_guard(self, Q: np.ndarray, m) -> bool:
        """Whether the swing sole's floor crossing at ``Q`` is a heel strike
        (:func:`mjgait.walker.sole.heel_strike_allowed`)."""
        xs, _, _ = sole_lowest(Q, m.pa, m.pb, m.scalars, 1)
        xst, _, _ = sole_lowest(Q, m.pa, m.pb, m.scalars, 0)
        return heel_strike_allowed(xs, Q[IX], xst, self.options.heel_margin_m)

    @staticmethod
    def _project(y: np.ndarray, m, contact: int, sw_locked: bool, K0: float) -> np.ndarray:
        """Remove integration drift from the constraints at a phase start (:func:`_project_drift`)."""
        return _project_drift(y, m.pa, m.pb, m.scalars, contact, sw_locked, K0)


@njit(cache=True)
def _project_drift(y, pa, pb, scalars, contact, sw_locked, K0):
    """A copy of y with the integration drift removed from the constraints at a phase start.

    Knee locks fix the shank angles from the thighs; the contact rows carry the
    identity in the hip columns, so the hip position and velocity absorb the
    contact residuals (drift is O(1e-12), so one pass suffices).
    """
    y = y.copy()
    crouch = scalars[0].crouch_rad
    y[S1] = y[T1] - crouch
    y[6 + S1] = y[6 + T1]
    if sw_locked:
        y[S2] = y[T2] - crouch
        y[6 + S2] = y[6 + T2]
    D, _, r = constraints(y[:6], y[6:12], pa, pb, scalars, contact, False, False, K0)
    for i in range(r.shape[0]):
        y[i] -= r[i]
    # D depends on the angles only (the hip columns are the identity), so it holds after the shift
    for i in range(D.shape[0]):
        acc = 0.0
        for k in range(6):
            acc += D[i, k] * y[6 + k]
        y[6 + i] -= acc
    return y
