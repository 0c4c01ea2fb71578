"""The gait state machine on MuJoCo: one step of the walker, from heel strike to heel strike.

The controller decides; :class:`~mjgait.engines.mujoco.model.WalkerModel` reports. In one
step (stance leg ``st``, swing leg ``sw``):

* single support: stance knee and both ankles locked (``data.eq_active``), the
  stance foot's arc contact on, the swing foot's contacts off (the swing foot may
  pass through the floor in mid-swing, as the paper allows), swing knee free;
* toe: when the rolling contact reaches the toe end of the arc, the stance arc
  contact is switched off and the foot pivots on its toe sphere;
* knee strike: when the swing knee flexion falls back to the crouch angle, its
  lock is switched on (the stiff lock makes it a plastic impact);
* heel strike: when the swing sole reaches the floor inside the heel-strike
  window, the swing knee is locked (if it is not yet), the trailing foot's contacts
  are switched off and the push-off force ``P/dt`` is applied through
  ``mj_applyFT`` at the trailing contact point toward the hip during exactly one
  ``mj_step``; then the leading foot's contact is switched on and MuJoCo's stiff
  contact arrests it over ``settle_steps`` steps. (With a push-off duration, the
  late-stance force of :mod:`~mjgait.engines.mujoco.perturb` comes first; this impulse is its rest.)

Events are tested after every ``mj_step`` on fresh coordinates: the guards are
functions of ``qpos`` alone, evaluated in floats (no ``mj_kinematics``), in the compiled
loop of :mod:`~mjgait.engines.mujoco.kernel`, which hands each event to Python. Each event
time is then localised by sub-stepping: the state one step before the crossing is
kept as a snapshot (taken only when a guard's linear prediction says a crossing is
at most two steps away), restored, and integrated by one step of length
``f * dt`` with ``f`` the linear-interpolation fraction of the guard's crossing.
The time grid thus moves with each event, which keeps the step map a smooth
function of the initial state (finite-difference Jacobians need that).

Snapshots, switches and the push-off are :class:`~mjgait.engines.mujoco.sim.WalkerSim`'s; the step
itself is the hybrid automaton of :mod:`mjgait.engines.mujoco.step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjgait.engines.base import EngineOptions
from mjgait.engines.mujoco import kernel as kn
from mjgait.engines.mujoco.model import WalkerModel, other_leg
from mjgait.engines.mujoco.outcome import StepOutcome
from mjgait.engines.mujoco.perturb import LateStancePushoff, StepFailure, predicted_heel_strike
from mjgait.engines.mujoco.push_kernel import KernelPushoff, contact_views
from mjgait.engines.mujoco.sim import WalkerSim
from mjgait.engines.mujoco.step import MujocoStep
from mjgait.engines.mujoco.torque_driver import TorqueDriver
from mjgait.walker.results import Status
from mjgait.walker.sole import sole_lowest_world

__all__ = ["ControllerOptions", "StepOutcome", "GaitController"]


@dataclass(frozen=True)
class ControllerOptions(EngineOptions):
    """Options of the MuJoCo step (the shared ones: :class:`~mjgait.engines.base.EngineOptions`).

    settle_steps: steps after the (instantaneous) push-off during which the leading
        foot's contact arrests it; the step ends after them ("just after heel
        strike"). The stiff contact arrests the foot within one step (velocities
        within 7e-4 of the exact plastic impact, the rest is one step of gravity);
        the section state read after 1, 2 or 3 steps and referred back to the
        touch-down agrees to 1e-5, so 3 leaves a margin.
    knee_settle_steps: steps after the knee lock is switched on until the knee-strike
        energy loss is read.
    lift_tol_m: the stance contact point higher than this above the floor -> lifted.
        The stiff contact's penetration is < 1e-6 m, so 0.1 mm is a real lift.
    check_every: the cheap failure checks (lift, hip backwards, time limit) run every
        this many steps.
    record_every: a trajectory row is kept every this many steps (and at each event).
    toe_lift_at_sphere: on the toe, the lift check measures the toe sphere's lowest point, the point
        that carries the foot (True), or the arc's toe end (False, the former check: that end rises
        r (1 - cos phi) as the sphere rolls by phi, a "lift" of 0.1 mm at 0.45 rad past the toe).
    """

    settle_steps: int = 3
    knee_settle_steps: int = 10
    lift_tol_m: float = 1e-4
    check_every: int = 16
    record_every: int = 10
    toe_lift_at_sphere: bool = True


class GaitController(WalkerSim):
    """Runs steps of the walker (the gait state machine) on a :class:`WalkerSim`."""

    #: run a push-off with duration through the reference Python hook (a test switch)
    _python_pushoff = False

    def __init__(self, wm: WalkerModel, options: ControllerOptions | None = None) -> None:
        super().__init__(wm)
        self.options = options or ControllerOptions()
        p = wm.params
        # the compiled loop's constants (kernel.CI_* and CF_* order)
        self._ci = {}
        for stance in ("right", "left"):
            S, W = wm.ids[stance], wm.ids[other_leg(stance)]
            self._ci[stance] = [S.hip_q, S.knee_q, S.ankle_q, W.hip_q, W.knee_q, W.ankle_q,
                                wm.rootx_q, wm.rootz_q, wm.rootx_v]
        self._cf = [wm._Lt, wm._Ls, *wm.sole, wm.toe_shank_angle_rad, p.crouch_rad, self.options.heel_margin_m]

    def sole_xz(self, ql: list, h: int, k: int, a: int) -> tuple[float, float]:
        """The sole's lowest point (x, z) of the leg with qpos addresses (h, k, a) of its hip,
        knee and ankle, from ``ql`` (qpos as a list): the ankle from qpos in floats, then the one
        sole geometry (walker.sole); the same expressions as the compiled loop's."""
        wm = self.wm
        th = ql[h]
        shk = th + ql[k]
        ax = ql[wm.rootx_q] + wm._Lt * math.sin(th) + wm._Ls * math.sin(shk)
        az = ql[wm.rootz_q] - wm._Lt * math.cos(th) - wm._Ls * math.cos(shk)
        x, z, _ = sole_lowest_world(ax, az, shk + ql[a], *wm.sole)
        return x, z

    def _fail(self, code: int, fst: np.ndarray, o: ControllerOptions, y_fall: float) -> None:
        """Raise the StepFailure of the compiled loop's failure ``code``."""
        t = self.data.time
        if code == kn.C_FALL:
            raise StepFailure(Status.FALL, f"hip fell below {y_fall:.3f} m at t = {t:.4f} s")
        if code == kn.C_BACK:
            raise StepFailure(Status.HIP_BACKWARDS, f"hip moves backwards at t = {t:.4f} s")
        if code == kn.C_LIFT:
            raise StepFailure(Status.STANCE_FOOT_LIFT,
                              f"stance foot lifted {fst[kn.F_Z_ST] * 1e3:.2f} mm at t = {t:.4f} s")
        if code == kn.C_NO_HS:
            raise StepFailure(Status.NO_HEEL_STRIKE, f"no heel strike within {o.t_max_s:g} s")
        if code == kn.C_TRIPPED:
            raise StepFailure(Status.TRIPPED, f"the swing foot is on the floor when heel strike becomes "
                                              f"possible (t = {t:.3f} s): tripped")
        raise RuntimeError(f"unknown code {code} from the compiled step loop")  # pragma: no cover

    # ------------------------------------------------------------ the step
    def run_step(self, qpos: np.ndarray, qvel: np.ndarray, stance: str, pushoff_Ns: float, *,
                 record: bool = True, pushoff_direction: np.ndarray | None = None,
                 floor_m: float = 0.0, swing_floor_contact: bool = False,
                 pushoff_duration_s: float = 0.0, momentum: bool = False) -> StepOutcome:
        """One step from (qpos, qvel) (8,) with ``stance`` the stance leg, to just after
        the next heel strike; see the module docstring and :mod:`mjgait.engines.mujoco.perturb`
        for ``floor_m``, ``swing_floor_contact`` and ``pushoff_duration_s`` (this step's
        late-stance push-off; ``momentum``: its momentum readouts). Never raises
        on a failed step: the outcome's ``status`` says why (``mjgait.results.Status``)."""
        out = StepOutcome()
        self._push = None
        try:
            with kn.timers_off():  # MuJoCo's profiling timers would cost 17 % of the step
                if pushoff_duration_s > 0.0:
                    t_pred = predicted_heel_strike(self, qpos, qvel, stance, pushoff_Ns, floor_m=floor_m,
                                                   pushoff_direction=pushoff_direction,
                                                   swing_floor_contact=swing_floor_contact)
                    out.extra["pushoff_phase"] = {"t_predicted_heel_strike_s": t_pred}
                self.reset_to(qpos, qvel, stance)
                if pushoff_duration_s > 0.0:
                    self._push = self._pushoff(stance, pushoff_Ns, pushoff_duration_s,
                                               max(t_pred - pushoff_duration_s, 0.0), pushoff_direction, momentum)
                self._perturb = (float(floor_m), bool(swing_floor_contact))
                MujocoStep(self, out, stance, pushoff_Ns, record, pushoff_direction).run()
            if isinstance(self._push, KernelPushoff) and self._push.overflowed:  # more contacts than its views
                self._python_pushoff = True
                try:
                    return self.run_step(qpos, qvel, stance, pushoff_Ns, record=record,
                                         pushoff_direction=pushoff_direction, floor_m=floor_m,
                                         swing_floor_contact=swing_floor_contact,
                                         pushoff_duration_s=pushoff_duration_s, momentum=momentum)
                finally:
                    del self._python_pushoff
        except StepFailure as f:
            out.status, out.reason = f.status, f.reason
        if not np.all(np.isfinite(self.data.qpos)) or not np.all(np.isfinite(self.data.qvel)):
            out.status, out.reason = Status.SIM_ERROR, "non-finite MuJoCo state"
        if out.status == Status.OK:
            for n in self.data.warning.number:  # one array read (iterating the warnings costs 80 us)
                if n > 0:
                    out.status, out.reason = Status.SIM_ERROR, f"MuJoCo warning raised {n} times"
                    break
        return out

    def _pushoff(self, stance: str, pushoff_Ns: float, duration_s: float, t_start_s: float,
                 direction: np.ndarray | None, momentum: bool):
        """The push-off with duration of a step (after reset_to): in the compiled loop (KernelPushoff),
        or as the reference Python hook (LateStancePushoff) with the momentum readouts, with joint
        torques (their hook sets qfrc_applied too), where the contact views cannot be used, or while
        ``_python_pushoff`` is set (tests compare the two)."""
        views = getattr(self, "_contact_views", None)
        if views is None or not KernelPushoff.usable(self, views):
            views = self._contact_views = contact_views(self.data, self.model)
        if (momentum or self._python_pushoff or TorqueDriver.active(self.wm.params)
                or not KernelPushoff.usable(self, views)):
            return LateStancePushoff(self, stance, pushoff_Ns, duration_s, t_start_s, direction, momentum)
        return KernelPushoff(self, stance, pushoff_Ns, duration_s, t_start_s, direction, views)

    def _rec_buffer(self, max_steps: int, every: int) -> np.ndarray:
        """The (reused) buffer of trajectory rows for a step of at most ``max_steps`` steps."""
        rows = max_steps // every + 64  # + the start, the events and their sub-steps
        buf = getattr(self, "_rbuf", None)
        if buf is None or buf.shape[0] < rows:
            buf = self._rbuf = np.zeros((rows, 1 + self.model.nq + self.model.nv))
        return buf
