"""Joint torques: one description (flat fields of :class:`~mjgait.walker.params.WalkerParams`), both engines.

A torque acts on the swing knee, the swing hip or the stance hip, each the sum of

* a constant ``<joint>_const_Nm`` over the window ``[start, end)``,
* a half-sine pulse ``<joint>_pulse_Nm * sin(pi (t - start) / (end - start))`` over ``(start, end)``,
* a spring ``-<joint>_k_Nm_per_rad * (angle - neutral)`` and a damper ``-<joint>_b_Nms_per_rad * rate``,

with the windows given in % of the reference swing time ``torque_ref_swing_s`` (t = pct/100 *
ref, t from the step's start, the new swing leg's toe-off). The swing duration is only known at
heel strike, so the windows are fixed in time: smooth in every parameter and state, and the same
in both engines. Joint angles and the sign of each torque (its power is torque x rate):

* knee: flexion ``thigh_sw - shank_sw``; + flexes (on the swing thigh +, on its shank -);
* swing hip: ``thigh_sw - thigh_st``; + moves the swing thigh forward and the stance thigh back
  (its spring term is the hip spring ``hip_k_Nm_per_rad`` again, allowed to be negative here);
* stance hip: ``thigh_st`` (the upper body is an upright point mass, so the stance thigh's
  angle is the hip angle); + on the stance thigh, the reaction on the upright trunk (not modelled
  as a body: the torque's work comes from outside the walker's coordinates).

Torques act during single support only (the impulses at heel strike are instantaneous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjgait.infra.jit import njit
from mjgait.walker.params import TORQUE_JOINTS

__all__ = ["TORQUE_JOINTS", "TorqueTerms", "JointTorques", "joint_torques", "torque_table", "torque_breakpoints",
           "joint_torque", "WORK_KEYS", "TABLE_COLS"]

#: energy_J keys of the work each joint's torque does over a step
WORK_KEYS = tuple(f"{j}_torque_work" for j in TORQUE_JOINTS)
#: columns of a row of the compiled table: constant, its window (s), pulse, its window (s), k, neutral (rad), b
TABLE_COLS = ("const_Nm", "const_t0_s", "const_t1_s", "pulse_Nm", "pulse_t0_s", "pulse_t1_s",
              "k_Nm_per_rad", "neutral_rad", "b_Nms_per_rad")
_SUFFIXES = ("const_Nm", "const_start_pct", "const_end_pct", "pulse_Nm", "pulse_start_pct", "pulse_end_pct",
             "k_Nm_per_rad", "neutral_deg", "b_Nms_per_rad")


@dataclass(frozen=True)
class TorqueTerms:
    """The terms of one joint's torque (the WalkerParams fields ``<joint>_<name>``)."""

    const_Nm: float = 0.0
    const_start_pct: float = 0.0
    const_end_pct: float = 0.0
    pulse_Nm: float = 0.0
    pulse_start_pct: float = 0.0
    pulse_end_pct: float = 0.0
    k_Nm_per_rad: float = 0.0
    neutral_deg: float = 0.0
    b_Nms_per_rad: float = 0.0

    @property
    def zero(self) -> bool:
        return self.const_Nm == 0.0 and self.pulse_Nm == 0.0 and self.k_Nm_per_rad == 0.0 and self.b_Nms_per_rad == 0.0


@dataclass(frozen=True)
class JointTorques:
    """A typed view of the torque fields of one WalkerParams (validated there)."""

    knee: TorqueTerms
    swing_hip: TorqueTerms
    stance_hip: TorqueTerms
    ref_swing_s: float

    @property
    def zero(self) -> bool:
        return self.knee.zero and self.swing_hip.zero and self.stance_hip.zero

    def fields(self) -> dict[str, float]:
        """The WalkerParams fields of this description (for ``params.replace(**...)``)."""
        out = {f"{j}_{s}": getattr(getattr(self, j), s) for j in TORQUE_JOINTS for s in _SUFFIXES}
        out["torque_ref_swing_s"] = self.ref_swing_s
        return out


def joint_torques(p) -> JointTorques:
    """The :class:`JointTorques` of a WalkerParams."""
    terms = {j: TorqueTerms(**{s: getattr(p, f"{j}_{s}") for s in _SUFFIXES}) for j in TORQUE_JOINTS}
    return JointTorques(**terms, ref_swing_s=p.torque_ref_swing_s)


def torque_table(p) -> np.ndarray:
    """(3, 9) table (rows :data:`TORQUE_JOINTS`, columns :data:`TABLE_COLS`) for :func:`joint_torque`."""
    jt = joint_torques(p)
    ref = jt.ref_swing_s / 100.0
    tab = np.zeros((len(TORQUE_JOINTS), len(TABLE_COLS)))
    for i, j in enumerate(TORQUE_JOINTS):
        t = getattr(jt, j)
        tab[i] = (t.const_Nm, t.const_start_pct * ref, t.const_end_pct * ref,
                  t.pulse_Nm, t.pulse_start_pct * ref, t.pulse_end_pct * ref,
                  t.k_Nm_per_rad, math.radians(t.neutral_deg), t.b_Nms_per_rad)
    return tab


def torque_breakpoints(tab: np.ndarray) -> list[float]:
    """Sorted window edges (s, > 0) of the active constants and pulses: the integration restarts there
    (a constant jumps, a half-sine's rate jumps)."""
    pts = set()
    for r in tab:
        for a, t0, t1 in ((r[0], r[1], r[2]), (r[3], r[4], r[5])):
            if a != 0.0 and t1 > t0:
                pts.update(x for x in (t0, t1) if x > 0.0)
    return sorted(pts)


@njit(cache=True)
def joint_torque(tab, j, t, t_seg, angle, rate):
    """Torque (N m) of joint ``j`` at time ``t`` (s from the step's start), joint angle and rate.

    ``t_seg`` decides whether a window is on (``start <= t_seg < end``): the start of the
    integration segment, which never straddles a window edge, so a constant is on over a whole
    segment including its end point (pass ``t_seg = t`` outside an integrator).
    """
    r = tab[j]
    tq = 0.0
    if r[0] != 0.0 and r[1] <= t_seg < r[2]:
        tq += r[0]
    if r[3] != 0.0 and r[4] <= t_seg < r[5]:
        tq += r[3] * math.sin(math.pi * (t - r[4]) / (r[5] - r[4]))
    if r[6] != 0.0:
        tq -= r[6] * (angle - r[7])
    if r[8] != 0.0:
        tq -= r[8] * rate
    return tq
