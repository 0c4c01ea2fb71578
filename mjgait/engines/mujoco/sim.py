"""The walker's simulation on MuJoCo: bit-exact snapshots, contact and lock switches, readouts, impulses.

:class:`WalkerSim` owns one ``MjData`` of a compiled walker and every operation the
gait controller (:mod:`mjgait.engines.mujoco.controller`) builds its step from.

Snapshots (:class:`Snapshot`) hold ``mj_getState`` with
``FULLPHYSICS | EQ_ACTIVE | QFRC_APPLIED | WARMSTART`` and the model fields the
controller changes (``geom_contype``, ``geom_conaffinity``, ``geom_solimp``, ``geom_solref``,
``eq_data``, ``opt.timestep``); restoring one and rerunning is bit-exact.
(MuJoCo's ``FULLPHYSICS`` signature alone leaves out the equality switches and the
solver's warm start: runs restored from it diverge.)
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait.engines.mujoco.model import LEGS, WalkerModel, other_leg

__all__ = ["SNAPSHOT_SIG", "IMPACT_SOLIMP", "Snapshot", "WalkerSim"]

#: foot contact impedance (dmin, dmax, width) during the heel-strike collision: the
#: stiffest allowed, so the impact is over within one step (the XML's rolling
#: impedance has dmin 0.5 and would spread it over several)
IMPACT_SOLIMP = (0.9999, 0.9999, 1e-4)

#: state signature of a bit-exact snapshot (FULLPHYSICS alone leaves out the equality
#: switches and the solver's warm start)
SNAPSHOT_SIG = int(mujoco.mjtState.mjSTATE_FULLPHYSICS | mujoco.mjtState.mjSTATE_EQ_ACTIVE
                   | mujoco.mjtState.mjSTATE_QFRC_APPLIED | mujoco.mjtState.mjSTATE_WARMSTART)


@dataclass
class Snapshot:
    """A restorable copy of the simulation: data state plus the model fields the controller edits."""

    state: np.ndarray
    geom_contype: np.ndarray
    geom_conaffinity: np.ndarray
    geom_solimp: np.ndarray
    geom_solref: np.ndarray
    eq_data: np.ndarray
    timestep: float


class WalkerSim:
    """The walker's simulation on one ``MjData``: snapshots, switches, readouts, impulses.

    ``wm``: the compiled walker (:class:`WalkerModel`); the controller edits
    ``wm.model``'s contact switches and impedances, ``eq_data`` and (transiently)
    ``opt.timestep``,
    and :meth:`reset_to` sets all of them back, so each step is independent of the
    history of the model.
    """

    def __init__(self, wm: WalkerModel) -> None:
        self.wm = wm
        self.model = wm.model
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        self._nstate = mujoco.mj_stateSize(self.model, SNAPSHOT_SIG)
        self._snapbuf = np.zeros(self._nstate)
        self._contype0 = self.model.geom_contype.copy()
        self._conaff0 = self.model.geom_conaffinity.copy()
        self._solimp0 = self.model.geom_solimp.copy()
        self._solref0 = self.model.geom_solref.copy()
        self._eq_data0 = self.model.eq_data.copy()
        #: contact margin of the feet (m): the contact engages below this height
        self.margin = float(self.model.geom_margin[wm.ids["right"].arc])
        #: penetration below the margin at which the rolling contact is fully stiff (m)
        self.rest_depth = float(self.model.geom_solimp[wm.ids["right"].arc, 2])
        #: the leading foot's contact stiffness (1/s^2) during the heel-strike collision; None: the
        #: rolling contact's, as compiled (:class:`~mjgait.engines.mujoco.model.ContactSettings`)
        cs = wm.contacts
        self.impact_stiffness = None if cs.impact_stiffness_dt2 is None else cs.impact_stiffness(self.dt)

    # ------------------------------------------------------------ snapshots
    def snapshot(self) -> Snapshot:
        """A bit-exact copy of the simulation state and of the edited model fields."""
        s = np.empty(self._nstate)
        mujoco.mj_getState(self.model, self.data, s, SNAPSHOT_SIG)
        m = self.model
        return Snapshot(s, m.geom_contype.copy(), m.geom_conaffinity.copy(), m.geom_solimp.copy(),
                        m.geom_solref.copy(), m.eq_data.copy(), float(m.opt.timestep))

    def restore(self, snap: Snapshot) -> None:
        """Put the simulation back to ``snap`` (data state and model fields)."""
        m = self.model
        m.geom_contype[:] = snap.geom_contype
        m.geom_conaffinity[:] = snap.geom_conaffinity
        m.geom_solimp[:] = snap.geom_solimp
        m.geom_solref[:] = snap.geom_solref
        m.eq_data[:] = snap.eq_data
        m.opt.timestep = snap.timestep
        mujoco.mj_setState(m, self.data, snap.state, SNAPSHOT_SIG)

    # ------------------------------------------------------------ switches
    def set_foot_contact(self, leg: str, *, arc: bool, toe: bool) -> None:
        """Switch a foot's arc (capsule) and toe (sphere) contacts with the floor."""
        i = self.wm.ids[leg]
        self.model.geom_contype[i.arc] = 1 if arc else 0
        self.model.geom_contype[i.toe] = 1 if toe else 0

    def foot_floor_force(self, leg: str) -> np.ndarray:
        """World force (3,) of the floor on ``leg``'s foot geoms over the last ``mj_step``
        (the contact forces of that step, as ``mj_contactForce`` gives them)."""
        m, d = self.model, self.data
        i = self.wm.ids[leg]
        geoms = (i.arc, i.toe)
        f6 = np.zeros(6)
        total = np.zeros(3)
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            if g1 not in geoms and g2 not in geoms:
                continue
            mujoco.mj_contactForce(m, d, c, f6)
            fw = con.frame.reshape(3, 3).T @ f6[:3]  # contact frame -> world: on geom2, along the normal
            total += fw if g2 in geoms else -fw
        return total

    def lock_knee(self, leg: str, knee_qpos: float | None = None) -> None:
        """Lock a knee at ``knee_qpos`` (rad, = -flexion; default: the crouch lock)."""
        i = self.wm.ids[leg]
        self.model.eq_data[i.knee_lock, 0] = self.wm.knee_lock_qpos if knee_qpos is None else knee_qpos
        self.data.eq_active[i.knee_lock] = 1

    def unlock_knee(self, leg: str) -> None:
        self.data.eq_active[self.wm.ids[leg].knee_lock] = 0

    def reset_to(self, qpos: np.ndarray, qvel: np.ndarray, stance: str) -> None:
        """Start single support on ``stance`` at (qpos, qvel) (8,): stance knee and both
        ankles locked, swing knee free, stance arc contact on, all other contacts off,
        every edited model field back to its compiled value, time 0, no warm start."""
        m, d = self.model, self.data
        m.geom_contype[:] = self._contype0
        m.geom_conaffinity[:] = self._conaff0
        m.geom_solimp[:] = self._solimp0
        m.geom_solref[:] = self._solref0
        m.eq_data[:] = self._eq_data0
        m.opt.timestep = self.dt
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        # The section puts the stance sole exactly on the floor; MuJoCo's contact
        # reference is the foot margin (1 um) above it, and the rolling impedance
        # reaches its stiff value only at the width (2 um) of penetration below that.
        # Start the sole there (1 um below the floor): the contact is fully stiff from
        # the first evaluation (the initial knee test needs the supported dynamics),
        # and it then rises by < 0.5 um to its rolling equilibrium.
        d.qpos[self.wm.rootz_q] += self.margin - self.rest_depth
        sw = other_leg(stance)
        for leg in LEGS:
            d.eq_active[self.wm.ids[leg].ankle_lock] = 1
        self.lock_knee(stance)
        self.unlock_knee(sw)
        # the toe sphere is tangent to the arc at the toe: it takes over at the toe
        # event, not before (engaging it when it comes within the contact margin a few
        # steps earlier would tie a small impulse to the time grid)
        self.set_foot_contact(stance, arc=True, toe=False)
        self.set_foot_contact(sw, arc=False, toe=False)
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------ readouts
    def total_energy(self) -> float:
        """Kinetic + potential energy (J) of the current state (runs mj_forward)."""
        mujoco.mj_forward(self.model, self.data)
        return self.wm.total_energy(self.data)

    def point_velocity(self, body: int, point: np.ndarray, qvel: np.ndarray | None = None) -> np.ndarray:
        """World velocity (3,) of a world point fixed to ``body`` (kinematics must be fresh)."""
        jp = np.zeros((3, self.model.nv))
        mujoco.mj_jac(self.model, self.data, jp, None, np.asarray(point, dtype=float), body)
        return jp @ (self.data.qvel if qvel is None else qvel)

    def pushoff_point(self, leg: str) -> np.ndarray:
        """World point (3,) where ``leg``'s sole touches the floor (arc lowest point or toe)."""
        x, z = self.wm.contact_point_xz(self.data.qpos, leg)
        return np.array([x, 0.0, z])

    # ------------------------------------------------------------ impulses
    def apply_pushoff(self, leg: str, impulse_Ns: float, *, direction: np.ndarray | None = None,
                      instantaneous: bool = True) -> dict:
        """The push-off: force ``impulse/dt`` on ``leg``'s foot at its contact point,
        toward the hip (or along ``direction`` (3,)), during exactly one ``mj_step``.

        The velocity change of the force alone is the forced step's velocity minus
        that of the same step without the force (run first from a snapshot): the
        impulse's response through the locks, without the gravity of that step.
        ``instantaneous`` (the model's impulse): the state is then put back to the
        positions and time before the step with ``qvel + dqvel`` (the impulse moves
        nothing); otherwise the forced step's state is kept.

        Returns a dict: ``point`` (3,), ``direction`` (3,), ``qpos_before``,
        ``qvel_before``, ``dqvel``, ``qvel_after`` (8,). The caller sets the contacts
        and locks before.
        """
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        point = self.pushoff_point(leg)
        if direction is None:
            hip = np.array([d.qpos[self.wm.rootx_q], 0.0, d.qpos[self.wm.rootz_q]])
            u = hip - point
            u /= np.linalg.norm(u)
        else:
            u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        qpos0 = d.qpos.copy()
        qvel0 = d.qvel.copy()
        t0 = float(d.time)
        snap = self.snapshot()
        d.qfrc_applied[:] = 0.0
        mujoco.mj_step(m, d)
        base = d.qvel.copy()
        self.restore(snap)
        d.qfrc_applied[:] = 0.0
        force = u * (impulse_Ns / float(m.opt.timestep))
        mujoco.mj_applyFT(m, d, force, np.zeros(3), point, self.wm.ids[leg].foot, d.qfrc_applied)
        mujoco.mj_step(m, d)
        d.qfrc_applied[:] = 0.0
        dq = d.qvel - base
        if instantaneous:
            d.qpos[:] = qpos0
            d.qvel[:] = qvel0 + dq
            d.time = t0
        return {"point": point, "direction": u, "qvel_before": qvel0, "qpos_before": qpos0,
                "dqvel": dq.copy(), "qvel_after": d.qvel.copy()}

    def _localise(self, guard, f: float, *, tol: float = 1e-13, max_iter: int = 4) -> float:
        """From the snapshot one step before a crossing of ``guard`` (a function of
        ``qpos.tolist()``, falling through 0), integrate to the crossing: one step of
        length ``f * dt``, ``f`` refined by regula falsi (Illinois) on fresh sub-steps
        until ``|guard| < tol``. Leaves the data at the crossing; returns ``f``."""
        m, d = self.model, self.data
        dt = self.dt
        lo, hi = 0.0, 1.0
        g_lo = g_hi = None
        for it in range(max_iter + 1):
            mujoco.mj_setState(m, d, self._snapbuf, SNAPSHOT_SIG)
            m.opt.timestep = f * dt
            mujoco.mj_step(m, d)
            m.opt.timestep = dt
            g = guard(d.qpos.tolist())
            if abs(g) < tol or it == max_iter:
                break
            if g_lo is None:  # the first pass: the bracket's end values from the guard
                mujoco.mj_setState(m, d, self._snapbuf, SNAPSHOT_SIG)
                g_lo = guard(d.qpos.tolist())
                g_hi = g_lo + (g - g_lo) / f  # linear extrapolation to f = 1 (only a start)
            if g > 0.0:
                lo, g_lo = f, g
                g_hi *= 0.5 if it > 0 else 1.0
            else:
                hi, g_hi = f, g
                g_lo *= 0.5 if it > 0 else 1.0
            f_new = lo + (hi - lo) * g_lo / (g_lo - g_hi)
            if not (lo < f_new < hi):
                f_new = 0.5 * (lo + hi)
            f = f_new
        return f
