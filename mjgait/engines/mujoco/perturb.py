"""Perturbations of the MuJoCo step beyond the paper: a floor under the swing foot and a
push-off with duration (the floor step itself is a height in the controller's guards).

**Swing-floor contact** (:class:`SwingFloorContact`). The paper lets the swing foot pass
through the floor; with this option its contacts (arc capsule and toe sphere, the
stance contact's friction and impedance) are on during swing:

* from the first instant its sole is ``LIFT_M`` above the floor (right after toe-off
  the trailing foot still touches the floor it is leaving);
* until the heel-strike window opens (:func:`mjgait.walker.sole.heel_strike_allowed`);
  from then on the contacts are off again and heel strike is the usual localised event,
  so a gait whose swing foot never touches the floor is unchanged bit for bit. A swing
  foot still on the floor when the window opens has tripped (``Status.TRIPPED``).
* the arc capsule's contact is on only while its lowest point lies on the arc (the
  capsule is the whole circle; past the toe end the toe sphere is the lowest point of
  the foot). Past the heel end no geom stands for the sole's heel corner.

Each contact (from the first step with a contact force to the last) is logged:
``t_s`` (start, s from the step's start), ``duration_s``, ``impulse_Ns`` (normal
impulse, the integral of the normal force).

**Push-off with duration** (:class:`LateStancePushoff`, the reference; the controller runs the
same force and readouts inside its compiled loop, :mod:`mjgait.engines.mujoco.push_kernel`).
``T > 0``: the push-off is a force of magnitude ``P / T`` in late stance, over ``[t_hs* - T, t_hs]``, ending at heel
strike, as in human gait:

* ``t_hs*``, the predicted heel-strike time, is that of the *impulsive* step (T = 0)
  from the same start state, run first (:func:`predicted_heel_strike`). So the step
  map stays a deterministic, smooth function of the section state (a prediction from
  the previous step would make it depend on the history); the cost is a second run.
* The force acts on the stance (trailing) foot at its current floor contact point (arc
  lowest point or toe), toward the hip (or along a fixed direction), recomputed before
  every MuJoCo step. The stance foot's floor contact stays on (the floor pushes, never
  pulls), and the stance-lift failure check is off from ``t_hs* - T`` on: the force may
  lift the foot before heel strike.
* The window's start lies between MuJoCo steps: the step that contains it carries the
  force times the covered fraction of the step, so the delivered impulse is a smooth
  function of ``t_hs*``. The event-localising sub-steps carry the force of their step.
* At heel strike the undelivered rest ``P - sum(|F| h)`` (all of it when T = 0, none
  when heel strike comes at or after ``t_hs*``) is applied as the usual impulse before
  the collision, so the total is always exactly P and T = 0 is the paper's impulse.

Note the physics: a force at the contact point of a foot that rolls without slipping
does no work (that point is at rest) and the floor's reaction cancels it as long as it
stays inside the friction cone with a positive normal force. The push-off therefore
changes the motion only once its normal component exceeds the foot's load and lifts
the foot (``extra["pushoff_phase"]``: work, lift, delivered and remaining impulse).
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjgait.engines.mujoco.model import other_leg
from mjgait.walker.results import Status
from mjgait.walker.sole import heel_strike_allowed

__all__ = ["LIFT_M", "StepFailure", "SwingFloorContact", "LateStancePushoff", "predicted_heel_strike"]

#: the swing sole height (m) above which the swing foot's floor contact is switched on
LIFT_M = 1e-4


class StepFailure(Exception):
    """A failed MuJoCo step: ``status`` and ``reason``."""

    def __init__(self, status: str, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason


class SwingFloorContact:
    """The swing foot's floor contact during one step (see the module docstring)."""

    def __init__(self, ctrl, stance: str, sole_xz, margin_m: float) -> None:
        self.ctrl = ctrl
        self.stance = stance
        self.sw = other_leg(stance)
        self.sole_xz = sole_xz
        self.margin_m = margin_m
        self.state = "waiting"  # -> "armed" (contacts on) -> "done" (window open)
        #: the swing sole's height above the contact margin when the window opened (m; at most 0
        #: with a floor force on the foot), None before
        self.clearance_m: float | None = None
        self.log: list[dict] = []
        self._current: dict | None = None
        wm = ctrl.wm
        W, S = wm.ids[self.sw], wm.ids[stance]
        self._w = (W.hip_q, W.knee_q, W.ankle_q)
        self._s = (S.hip_q, S.knee_q, S.ankle_q)
        self._ix = wm.rootx_q
        self._a_toe = wm.params.toe_arc_angle_rad
        self._a_heel = wm.params.heel_arc_angle_rad

    @property
    def is_open(self) -> bool:
        """A contact is being logged (the last step had a floor force on the swing foot)."""
        return self._current is not None

    def _set(self, ql: list) -> None:
        phi = ql[self._w[0]] + ql[self._w[1]] + ql[self._w[2]]  # the swing foot's angle
        on_arc = self._a_heel <= -phi <= self._a_toe
        self.ctrl.set_foot_contact(self.sw, arc=on_arc, toe=True)

    def after_step(self, ql: list) -> None:
        """After each ``mj_step`` of the swing (``ql``: qpos as a list)."""
        if self.state == "done":
            return
        xs, zs = self.sole_xz(ql, *self._w)
        if self.state == "waiting":
            if zs > LIFT_M:
                self.state = "armed"
                self._set(ql)
            return
        d = self.ctrl.data
        fz = float(self.ctrl.foot_floor_force(self.sw)[2])
        if fz > 0.0:
            if self._current is None:
                self._current = {"t_s": float(d.time), "duration_s": 0.0, "impulse_Ns": 0.0}
                self.log.append(self._current)
            self._current["impulse_Ns"] += fz * self.ctrl.dt
            self._current["duration_s"] = float(d.time) - self._current["t_s"]
        else:
            self._current = None
        xst = self.sole_xz(ql, *self._s)[0]
        if ql[self._w[0]] > 0.0 and heel_strike_allowed(xs, ql[self._ix], xst, self.margin_m):
            self.clearance_m = zs - self.ctrl.margin if fz <= 0.0 else min(zs - self.ctrl.margin, 0.0)
            if zs <= self.ctrl.margin or fz > 0.0:
                raise StepFailure(Status.TRIPPED, f"the swing foot is on the floor when heel strike becomes "
                                            f"possible (t = {d.time:.3f} s): tripped")
            self.finish()
        else:
            self._set(ql)

    def finish(self) -> None:
        """Swing contacts off (heel strike from here on is the usual event)."""
        if self.state != "done":
            self.ctrl.set_foot_contact(self.sw, arc=False, toe=False)
            self.state = "done"


def predicted_heel_strike(ctrl, qpos, qvel, stance: str, pushoff_Ns: float, **step_options) -> float:
    """The heel-strike time (s from the step's start) of the impulsive step from (qpos, qvel)
    with the same options; raises :class:`StepFailure` when that step has none."""
    pred = ctrl.run_step(qpos, qvel, stance, pushoff_Ns, record=False, pushoff_duration_s=0.0, **step_options)
    if not np.isfinite(pred.t_heel_strike):
        raise StepFailure(pred.status, f"no predicted heel strike for the push-off with duration: {pred.reason}")
    return float(pred.t_heel_strike)


class LateStancePushoff:
    """The force ``impulse / duration`` on ``leg``'s foot over ``[t_start, t_start + duration]``
    (see the module docstring). The controller calls :meth:`before_step` before each
    ``mj_step`` (before its snapshot) and :meth:`finish` at heel strike.
    ``momentum``: also read the walker's linear momentum at the first forced step and at
    heel strike (tests)."""

    def __init__(self, ctrl, leg: str, impulse_Ns: float, duration_s: float, t_start_s: float,
                 direction: np.ndarray | None = None, momentum: bool = False) -> None:
        self.ctrl, self.leg = ctrl, leg
        self.P, self.T = float(impulse_Ns), float(duration_s)
        self.t_start, self.t_stop = float(t_start_s), float(t_start_s) + float(duration_s)
        self.direction = None if direction is None else np.asarray(direction, float) / np.linalg.norm(direction)
        self.body = ctrl.wm.ids[leg].foot
        self.momentum = momentum
        self.delivered = 0.0            # sum |F| h (N s)
        self.applied = np.zeros(3)      # sum F h
        self.floor = np.zeros(3)        # the floor's impulse on both feet from the first forced step on
        self.work = 0.0                 # sum F . v h (v: the forced point's mean velocity over the step)
        self.lift_max = 0.0             # the highest the contact point rose above the floor (m)
        self.steps = 0
        self.t_first = None
        self.p_first = self.p_end = None
        self._pending = None            # (t0, |F|, F, the point in the foot's frame, its velocity at t0)

    def started(self, t: float) -> bool:
        return t >= self.t_start

    def _momentum(self) -> np.ndarray:
        m, d = self.ctrl.model, self.ctrl.data
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        return float(m.body_mass.sum()) * d.subtree_linvel[0].copy()

    def _settle(self) -> None:
        """Book the last forced step, whose length is now known (localised or not)."""
        if self._pending is None:
            return
        ctrl = self.ctrl
        m, d = ctrl.model, ctrl.data
        t0, fmag, f, local, v0 = self._pending
        h = float(d.time) - t0
        self.delivered += fmag * h
        self.applied += f * h
        for lg in ("right", "left"):
            self.floor += ctrl.foot_floor_force(lg) * h
        if local is None:  # after the window: the floor's impulse only
            self._pending = None
            return
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        pw = d.xpos[self.body] + d.xmat[self.body].reshape(3, 3) @ local
        self.work += float(f @ (0.5 * (v0 + ctrl.point_velocity(self.body, pw)))) * h  # trapezoid in time
        self._pending = None

    def before_step(self) -> None:
        ctrl = self.ctrl
        m, d = ctrl.model, ctrl.data
        self._settle()
        t = float(d.time)
        w = (min(t + ctrl.dt, self.t_stop) - max(t, self.t_start)) / ctrl.dt
        if w <= 0.0:
            if self.steps:  # the window is over (heel strike later than predicted)
                d.qfrc_applied[:] = 0.0
                self._pending = (t, 0.0, np.zeros(3), None, None)
            return
        if self.momentum and self.t_first is None:
            self.t_first, self.p_first = t, self._momentum()
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        point = ctrl.pushoff_point(self.leg)
        self.lift_max = max(self.lift_max, float(point[2]))
        if self.direction is None:
            u = np.array([d.qpos[ctrl.wm.rootx_q], 0.0, d.qpos[ctrl.wm.rootz_q]]) - point
            u /= np.linalg.norm(u)
        else:
            u = self.direction
        fmag = self.P / self.T * min(w, 1.0)
        f = u * fmag
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(m, d, f, np.zeros(3), point, self.body, d.qfrc_applied)
        local = d.xmat[self.body].reshape(3, 3).T @ (point - d.xpos[self.body])
        self._pending = (t, fmag, f, local, ctrl.point_velocity(self.body, point))
        self.steps += 1

    def finish(self) -> float:
        """At heel strike: book the last step, switch the force off; returns the rest of the
        impulse (N s, >= 0) to apply impulsively."""
        self._settle()
        self.ctrl.data.qfrc_applied[:] = 0.0
        if self.momentum and self.t_first is not None:
            self.p_end = self._momentum()
        return max(self.P - self.delivered, 0.0)

    def summary(self, t_predicted_s: float) -> dict:
        return {"t_start_s": self.t_start, "t_predicted_heel_strike_s": t_predicted_s, "duration_s": self.T,
                "delivered_Ns": self.delivered, "remaining_Ns": max(self.P - self.delivered, 0.0),
                "applied_impulse": self.applied.copy(), "floor_impulse": self.floor.copy(), "work_J": self.work,
                "stance_lift_max_m": self.lift_max, "steps": self.steps, "t_first_s": self.t_first,
                "momentum_first": self.p_first, "momentum_end": self.p_end}
