"""The joint torques (:mod:`mjgait.walker.torques`) on MuJoCo: ``qfrc_applied`` set before every ``mj_step``.

The controller calls :meth:`TorqueDriver.apply` before each step (so a snapshot taken then holds
the torque of that step) and :meth:`after_step` after it. MuJoCo coordinates: the hip hinge is the
thigh's angle from the vertical (the root does not rotate), the knee hinge is ``shank - thigh`` =
-flexion. A torque pair (+tau on thigh_sw, -tau on shank_sw) is the generalised force ``-tau`` on
the knee hinge; the swing-hip pair is ``+tau`` on the swing hip and ``-tau`` on the stance hip; the
stance-hip torque is ``+tau`` on the stance hip.

Each torque is evaluated at the middle of the coming step (time) and at its start (state): the
half-sine to second order, a constant's edges to within one timestep. Its work is tau times the
joint angle's change over the step (exact for the semi-implicit Euler position update).
"""

from __future__ import annotations

import functools

import numpy as np

from mjgait.walker.torques import joint_torque, torque_table

__all__ = ["TorqueDriver"]


class TorqueDriver:
    """Applies one WalkerParams' joint torques during one step (stance leg ids ``S``, swing ``W``)."""

    def __init__(self, params, S, W) -> None:
        self.tab = torque_table(params)
        self.S, self.W = S, W
        self.work = np.zeros(3)
        self._tau = np.zeros(3)
        self._ang = np.zeros(3)
        self._snap = (self.work.copy(), self._tau.copy(), self._ang.copy())

    @staticmethod
    @functools.lru_cache(maxsize=64)
    def active(params) -> bool:
        """Whether ``params`` (a WalkerParams, hashable) has any joint torque (cached: asked every step)."""
        tab = torque_table(params)
        return bool(np.any(tab[:, [0, 3, 6, 8]] != 0.0))

    def angles(self, qpos) -> np.ndarray:
        S, W = self.S, self.W
        return np.array([-qpos[W.knee_q], qpos[W.hip_q] - qpos[S.hip_q], qpos[S.hip_q]])

    def apply(self, d, dt: float) -> None:
        """Set ``d.qfrc_applied`` for the step of length ``dt`` from ``d.time``."""
        S, W = self.S, self.W
        q, v = d.qpos, d.qvel
        ang = self.angles(q)
        rate = (-v[W.knee_v], v[W.hip_v] - v[S.hip_v], v[S.hip_v])
        t = float(d.time) + 0.5 * dt
        tau = self._tau
        for j in range(3):
            tau[j] = joint_torque(self.tab, j, t, t, ang[j], rate[j])
        f = d.qfrc_applied
        f[:] = 0.0
        f[W.knee_v] = -tau[0]
        f[W.hip_v] = tau[1]
        f[S.hip_v] = tau[2] - tau[1]
        self._ang = ang

    def after_step(self, d) -> None:
        self.work += self._tau * (self.angles(d.qpos) - self._ang)

    def snapshot(self) -> None:
        """Remember the work, torque and angles at a controller snapshot (taken after apply)."""
        self._snap = (self.work.copy(), self._tau.copy(), self._ang.copy())

    def after_localise(self, d) -> None:
        """The step from the snapshot was redone with another length: redo its work."""
        w, tau, ang = self._snap
        self.work = w + tau * (self.angles(d.qpos) - ang)
