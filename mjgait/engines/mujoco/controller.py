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

Snapshots, switches and the push-off are :class:`~mjgait.engines.mujoco.sim.WalkerSim`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait.engines.base import EngineOptions
from mjgait.engines.mujoco import kernel as kn
from mjgait.engines.mujoco.model import WalkerModel, other_leg
from mjgait.engines.mujoco.outcome import StepOutcome
from mjgait.engines.mujoco.perturb import (
    LIFT_M,
    LateStancePushoff,
    StepFailure,
    SwingFloorContact,
    predicted_heel_strike,
)
from mjgait.engines.mujoco.sim import IMPACT_SOLIMP, SNAPSHOT_SIG, WalkerSim
from mjgait.engines.mujoco.torque_driver import TorqueDriver
from mjgait.walker.results import Status
from mjgait.walker.sole import sole_lowest_world
from mjgait.walker.torques import WORK_KEYS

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
    """

    settle_steps: int = 3
    knee_settle_steps: int = 10
    lift_tol_m: float = 1e-4
    check_every: int = 16
    record_every: int = 10


class GaitController(WalkerSim):
    """Runs steps of the walker (the gait state machine) on a :class:`WalkerSim`."""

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
                    self._push = LateStancePushoff(self, stance, pushoff_Ns, pushoff_duration_s,
                                                   max(t_pred - pushoff_duration_s, 0.0), pushoff_direction,
                                                   momentum)
                    out.extra["pushoff_phase"] = {"t_predicted_heel_strike_s": t_pred}
                self.reset_to(qpos, qvel, stance)
                self._perturb = (float(floor_m), bool(swing_floor_contact))
                self._run(out, stance, pushoff_Ns, record, pushoff_direction)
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

    def _run(self, out: StepOutcome, stance: str, pushoff_Ns: float, record: bool,
             pushoff_direction: np.ndarray | None) -> None:
        wm, m, d, o = self.wm, self.model, self.data, self.options
        p = wm.params
        sw = other_leg(stance)
        S, W = wm.ids[stance], wm.ids[sw]
        dt = self.dt
        step = mujoco.mj_step
        snapbuf = self._snapbuf
        sh, sk, sa = S.hip_q, S.knee_q, S.ankle_q
        wh, wk, wa = W.hip_q, W.knee_q, W.ankle_q
        R = wm._R
        a_toe, a_heel = p.toe_arc_angle_rad, p.heel_arc_angle_rad
        toe_phi = wm.toe_shank_angle_rad
        crouch = p.crouch_rad
        margin = o.heel_margin_m
        z_touch = 0.5 * self.margin  # the sole height at which heel strike is localised
        y_fall = o.fall_fraction * p.leg_length_m
        n_max = int(math.ceil(o.t_max_s / dt))
        sole_xz = self.sole_xz

        # trajectory rows (time, qpos, qvel): the compiled loop writes them every record_every
        # steps, Python at the start and at each event
        rbuf = self._rec_buffer(n_max + o.check_every, o.record_every)
        ist = np.zeros(kn.N_IST, dtype=np.int64)
        nq = m.nq

        def rec() -> None:
            row = rbuf[ist[kn.I_NREC]]
            row[0] = d.time
            row[1:1 + nq] = d.qpos
            row[1 + nq:] = d.qvel
            ist[kn.I_NREC] += 1

        floor_m, sw_contact_on = self._perturb
        z_touch_hs = z_touch + floor_m  # the heel strike lands on the floor at floor_m
        push = self._push  # the late-stance push-off with duration (perturb.py), or None
        swing = SwingFloorContact(self, stance, sole_xz, margin) if sw_contact_on else None
        out.extra["swing_floor_contacts"] = swing.log if swing is not None else []
        ql = d.qpos.tolist()
        K_start = wm.arc_centre_xz(d.qpos, stance)[0] + R * wm.foot_angle(d.qpos, stance)
        slip = 0.0
        toe_x0 = 0.0
        on_toe = False
        # --- joint torques (mjgait.walker.torques): qfrc_applied before every step
        tq = TorqueDriver(p, S, W) if TorqueDriver.active(p) else None
        if tq is not None:
            tq.apply(d, dt)
            mujoco.mj_forward(m, d)
        # The free swing knee starts at its extension limit with zero relative velocity:
        # if the dynamics would extend it further, it stays locked (as the analytic model).
        # With a toe-off knee velocity (knee_omega0_rad_s) it is flexing: free.
        sw_locked = False
        if p.knee_omega0_rad_s == 0.0 and -d.qacc[W.knee_v] < 0.0:
            self.lock_knee(sw)
            sw_locked = True
            out.events.append(("knee_strike", 0.0))
            out.t_knee_strike = 0.0
        if record:
            rec()

        # the compiled loop (kernel.advance) runs the steps and their guards; Python handles
        # what it returns: events, knee-strike losses, trajectory rows, scuffs, failures and
        # the swing foot near the floor (SwingFloorContact), and, with joint torques or a
        # push-off with duration, their hooks around every step
        fst = np.zeros(kn.N_FST)
        ist[kn.I_SNAP_K] = -10
        ist[kn.I_SW_LOCKED] = sw_locked
        ist[kn.I_KS_PENDING] = -1
        ist[kn.I_SWING] = kn.SW_OFF if swing is None else kn.SWING_STATES[swing.state]
        fst[kn.F_G_TOE] = ql[sh] + ql[sk] + ql[sa] - toe_phi
        fst[kn.F_Z_PREV] = 1.0  # swing sole height at the previous test (>0: above the floor)
        ci = np.array(self._ci[stance] + [n_max, o.check_every, o.record_every if record else 0,
                                          W.arc, W.toe, SNAPSHOT_SIG], dtype=np.int64)
        cf = np.array(self._cf + [z_touch_hs, y_fall, o.lift_tol_m,
                                  math.inf if push is None else push.t_start, dt, LIFT_M, self.margin, kn.NEAR_M])
        qpos, qvel, contype = d.qpos, d.qvel, m.geom_contype
        args = (m._address, d._address, snapbuf.ctypes.data, qpos, qvel, contype, rbuf, ist, fst, ci, cf)
        per_step = 1 if (tq is not None or push is not None) else 1 << 40
        advance = kn.advance
        e_before_ks = 0.0
        e_ks = 0.0
        while True:
            if tq is not None:
                tq.apply(d, dt)
            if push is not None:
                push.before_step()
            fst[kn.F_TIME] = d.time
            code = advance(*args, per_step, False)
            if tq is not None:
                if ist[kn.I_SNAPPED]:
                    tq.snapshot()
                tq.after_step(d)
            while code == kn.C_SWING:  # the swing foot near the floor: its contact step in Python
                swing.after_step(qpos.tolist())
                ist[kn.I_SWING] = kn.SWING_STATES[swing.state]
                ist[kn.I_SWING_OPEN] = swing.is_open
                code = advance(*args, per_step, True)
            if swing is not None:
                swing.state = kn.SWING_NAMES[int(ist[kn.I_SWING])]
            if ist[kn.I_SCUFF]:
                # scuffing in mid-swing is no collision (the paper lets the foot pass through
                # the floor); the guard watches for the next downward crossing
                out.events.append(("scuff", d.time))
            if code != kn.C_DONE:
                if code == kn.C_LIMIT:
                    continue
                self._fail(code, fst, o, y_fall)
            k = int(ist[kn.I_K])
            if ist[kn.I_KS_DUE]:
                e_ks += e_before_ks - self.total_energy()
                ist[kn.I_KS_PENDING] = -1
            ev = int(ist[kn.I_EV])
            if ev == kn.EV_NONE:
                continue

            # --- an event crossed during the last step: localise it by sub-stepping
            if ist[kn.I_SNAP_K] == k - 1:
                if ev == kn.EV_TOE:
                    def guard(q: list) -> float:
                        return q[sh] + q[sk] + q[sa] - toe_phi
                elif ev == kn.EV_KNEE:
                    def guard(q: list) -> float:
                        return -q[wk] - crouch
                else:
                    def guard(q: list) -> float:
                        return sole_xz(q, wh, wk, wa)[1] - z_touch_hs
                self._localise(guard, float(fst[kn.F_EVENT]))
                if tq is not None:
                    tq.after_localise(d)
                if record:
                    if ist[kn.I_REC_DUE]:  # the row of the crossing step: replaced by the event's
                        ist[kn.I_NREC] -= 1
                    rec()
            else:
                out.n_unlocalised += 1
            ql = d.qpos.tolist()
            t = d.time
            if ev == kn.EV_TOE:
                ist[kn.I_ON_TOE] = on_toe = True
                self.set_foot_contact(stance, arc=False, toe=True)
                out.events.append(("toe", t))
                out.t_toe = t
                slip += abs(wm.arc_centre_xz(d.qpos, stance)[0] + R * wm.foot_angle(d.qpos, stance)
                            - K_start)
                toe_x0 = wm.toe_xz(d.qpos, stance)[0]
            elif ev == kn.EV_KNEE:
                e_before_ks = self.total_energy()
                self.lock_knee(sw)
                ist[kn.I_SW_LOCKED] = sw_locked = True
                ist[kn.I_KS_PENDING] = k + o.knee_settle_steps
                out.events.append(("knee_strike", t))
                out.t_knee_strike = t
            else:
                out.events.append(("heel_strike", t))
                break
            # the guards restart from the event state
            fst[kn.F_G_TOE] = ql[sh] + ql[sk] + ql[sa] - toe_phi
            fst[kn.F_G_KNEE] = -ql[wk] - crouch
            if ist[kn.I_HEEL_WATCH]:
                fst[kn.F_Z_PREV] = sole_xz(ql, wh, wk, wa)[1] - z_touch_hs
            ist[kn.I_TAKE_SNAP] = 0
        ks_pending = int(ist[kn.I_KS_PENDING])

        # ------------------------------------------------ heel strike
        po_rest = pushoff_Ns if push is None else push.finish()
        if push is not None:
            out.extra["pushoff_phase"] = push.summary(out.extra["pushoff_phase"]["t_predicted_heel_strike_s"])
        out.n_steps = k
        t_hs = d.time
        out.t_heel_strike = t_hs
        if ks_pending >= 0:  # the knee strike had not settled yet: read its loss now
            e_ks += e_before_ks - self.total_energy()
        if on_toe:
            slip += abs(wm.toe_xz(d.qpos, stance)[0] - toe_x0)
        else:
            slip += abs(wm.arc_centre_xz(d.qpos, stance)[0] + R * wm.foot_angle(d.qpos, stance) - K_start)
        out.extra["stance_slip_m"] = slip
        lock_dev = max(abs(float(d.qpos[sk]) - wm.knee_lock_qpos), abs(float(d.qpos[sa])),
                       abs(float(d.qpos[wa])))
        out.extra["lock_deflection_rad"] = lock_dev
        # where the leading sole touches: it must be the arc, not its toe or heel end
        phi_l = wm.foot_angle(d.qpos, sw)
        if not (a_heel <= -phi_l <= a_toe):
            raise StepFailure(Status.CONTACT_OFF_ARC, "heel strike contact is the "
                        f"{'toe' if -phi_l > a_toe else 'heel'} end, not the arc")
        out.heel_contact_x = wm.arc_lowest_xz(d.qpos, sw)[0]
        out.extra["new_stance_shank_at_hs_rad"] = wm.foot_angle(d.qpos, sw)
        if not sw_locked:
            # heel strike with a bent swing knee: the impact locks it where it is
            self.lock_knee(sw, float(d.qpos[wk]))
            out.knee_locked_by_impact = True
        out.energy_J["knee_strike_loss"] = e_ks
        out.extra["qpos_hs"] = d.qpos.copy()
        if swing is not None:
            swing.finish()
        for i, key in enumerate(WORK_KEYS):
            out.energy_J[key] = float(tq.work[i]) if tq is not None else 0.0
        d.qfrc_applied[:] = 0.0  # the torques act in single support only
        mujoco.mj_forward(m, d)
        # push-off (with duration: the rest of it): neither foot constrained, knees and ankles locked
        self.set_foot_contact(stance, arc=False, toe=False)
        self.set_foot_contact(sw, arc=False, toe=False)
        po = self.apply_pushoff(stance, po_rest, direction=pushoff_direction)
        # energy split at the (unchanged) configuration of the impulse
        mujoco.mj_forward(m, d)
        v0 = po["qvel_before"]
        v1 = v0 + po["dqvel"]
        ke0, ke1 = wm.kinetic_energy(d, v0), wm.kinetic_energy(d, v1)
        leg0, leg1 = wm.leg_kinetic_energy(d, stance, v0), wm.leg_kinetic_energy(d, stance, v1)
        out.energy_J["pushoff"] = ke1 - ke0 + (push.work if push is not None else 0.0)
        out.energy_J["pushoff_swing_leg"] = leg1 - leg0
        out.energy_J["pushoff_body"] = (ke1 - ke0) - (leg1 - leg0)
        out.extra["pushoff_point"] = po["point"]
        out.extra["pushoff_direction"] = po["direction"]
        out.extra["pushoff_dqvel"] = po["dqvel"]
        if d.qvel[wm.rootx_v] <= 0.0:
            raise StepFailure(Status.HIP_BACKWARDS, "hip moves backwards after push-off")
        if floor_m != 0.0:
            # the heel strike lands on the floor at floor_m: with no contact on, move the
            # walker by -floor_m instead of the floor (MuJoCo keeps the world's geoms where
            # they were compiled), so the leading foot meets the floor at 0
            d.qpos[wm.rootz_q] -= floor_m
        # heel collision through MuJoCo's contact: the leading foot's contacts on
        e_after_po = self.total_energy()
        cp = wm.arc_lowest_xz(d.qpos, sw)
        vz_lead = float(self.point_velocity(W.foot, np.array([cp[0], 0.0, cp[1]]))[2])
        out.extra["leading_vz_after_pushoff_m_s"] = vz_lead
        if vz_lead >= 0.0:
            raise StepFailure(Status.HEEL_IMPULSE_TENSILE,
                        f"the leading foot moves up after push-off ({vz_lead:.3g} m/s): no heel strike")
        self.set_foot_contact(sw, arc=True, toe=False)
        # the impact impedance for the collision (the rolling one is softer at tiny
        # penetrations, see models/walker.xml); reset_to puts the rolling one back
        m.geom_solimp[W.arc, :3] = IMPACT_SOLIMP
        for _ in range(o.settle_steps):
            step(m, d)
        mujoco.mj_forward(m, d)
        e_end = wm.total_energy(d)
        out.energy_J["heel_strike_loss"] = e_after_po - e_end
        # the leading foot must now be on the floor, the trailing foot off it
        zl = sole_xz(d.qpos.tolist(), wh, wk, wa)[1]
        if zl > o.lift_tol_m:
            raise StepFailure(Status.HEEL_IMPULSE_TENSILE,
                        f"the leading foot left the floor after heel strike ({zl * 1e3:.2f} mm)")
        vt = self.point_velocity(S.foot, po["point"])
        out.extra["trailing_vz_m_s"] = float(vt[2])
        if vt[2] <= 0.0:
            raise StepFailure(Status.TRAILING_FOOT_STUCK,
                        f"trailing foot does not leave the floor (contact velocity {vt[2]:.3g} m/s)")
        if d.qvel[wm.rootx_v] <= 0.0:
            raise StepFailure(Status.HIP_BACKWARDS, "hip moves backwards after heel strike")
        vl = self.point_velocity(W.foot, np.array([out.heel_contact_x, 0.0, 0.0]))
        out.extra["leading_contact_speed_m_s"] = float(np.hypot(vl[0], vl[2]))
        self._finish(out, record, rbuf[:ist[kn.I_NREC]])

    def _rec_buffer(self, max_steps: int, every: int) -> np.ndarray:
        """The (reused) buffer of trajectory rows for a step of at most ``max_steps`` steps."""
        rows = max_steps // every + 64  # + the start, the events and their sub-steps
        buf = getattr(self, "_rbuf", None)
        if buf is None or buf.shape[0] < rows:
            buf = self._rbuf = np.zeros((rows, 1 + self.model.nq + self.model.nv))
        return buf

    def _finish(self, out: StepOutcome, record: bool, rows: np.ndarray) -> None:
        d = self.data
        out.t_end = d.time
        out.qpos_end = d.qpos.copy()
        out.qvel_end = d.qvel.copy()
        out.qacc_end = d.qacc.copy()
        if record:
            nq = self.model.nq
            out.rec_t = rows[:, 0].copy()
            out.rec_qpos = rows[:, 1:1 + nq].copy()
            out.rec_qvel = rows[:, 1 + nq:].copy()
