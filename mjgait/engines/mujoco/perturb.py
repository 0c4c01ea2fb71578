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

**Push-off with duration** (:func:`pushoff_with_duration`). ``T > 0``: the push-off
is the constant force ``P / T`` for ``T``, from heel strike on. The heel collision is
instantaneous (one or two MuJoCo steps), so it comes first: the heel strike takes the
leading foot's collision alone, with the trailing foot's contact left on (double
support), and the push-off then acts at the start of the next step on the trailing
(now swing) foot, whose knee stays locked and whose floor contact stays on while it
lasts (the floor can push on it but never pull, so it lifts off as the push-off and
the motion carry it). So the step map keeps the reduced section (both feet on the
floor just after the collision). ``T -> 0+`` is therefore *not* ``T = 0``: the paper's
impulse comes before the collision, a push-off with any duration after it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjgait.engines.mujoco.model import other_leg
from mjgait.walker.results import Status
from mjgait.walker.sole import heel_strike_allowed

__all__ = ["LIFT_M", "StepFailure", "SwingFloorContact", "pushoff_with_duration"]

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
        self.log: list[dict] = []
        self._current: dict | None = None
        wm = ctrl.wm
        W, S = wm.ids[self.sw], wm.ids[stance]
        self._w = (W.hip_q, W.knee_q, W.ankle_q)
        self._s = (S.hip_q, S.knee_q, S.ankle_q)
        self._ix = wm.rootx_q
        self._a_toe = wm.params.toe_arc_angle_rad
        self._a_heel = wm.params.heel_arc_angle_rad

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


def pushoff_with_duration(ctrl, stance: str, impulse_Ns: float, duration_s: float,
                          direction: np.ndarray | None, rec, record_every: int) -> dict:
    """The push-off of the previous heel strike spread over ``duration_s``, at the start of a
    step: trailing (swing) foot's contact and knee lock on, the constant force through
    :meth:`~mjgait.engines.mujoco.sim.WalkerSim.pushoff_phase`, then contact off and the
    knee free again (it starts at its extension limit: the controller's knee test decides
    whether it stays locked). Returns the phase's dict."""
    sw = other_leg(stance)
    wm, d = ctrl.wm, ctrl.data
    phi = wm.foot_angle(d.qpos, sw)
    on_arc = wm.params.heel_arc_angle_rad <= -phi <= wm.params.toe_arc_angle_rad
    ctrl.lock_knee(sw)
    ctrl.set_foot_contact(sw, arc=on_arc, toe=not on_arc)
    mujoco.mj_forward(ctrl.model, d)
    po = ctrl.pushoff_phase(sw, impulse_Ns, duration_s, direction=direction, every=rec, every_n=record_every)
    ctrl.set_foot_contact(sw, arc=False, toe=False)
    ctrl.unlock_knee(sw)
    mujoco.mj_forward(ctrl.model, d)
    return po
