"""Engine-independent results: one step (:class:`StepResult`) and one periodic gait.

Both engines (analytic, MuJoCo) return a :class:`StepResult`, so the shooting
solver, the measures, the plots and the cross-check never ask which engine made
it.

Coordinates of a trajectory row ``q`` (shape (6,)), always labelled by the role
the legs have *in this step* (leg "st" = stance leg of the step, "sw" = swing leg):

    index  0      1      2         3         4         5
    name   hip_x  hip_y  thigh_st  shank_st  thigh_sw  shank_sw
    unit   m      m      rad       rad       rad       rad

Angles are segment angles from the vertical, positive when the distal end is
ahead of the proximal end (+x). The foot is rigid with the shank (ankle locked
at 0), so the foot angle equals the shank angle. Knee flexion = thigh - shank.

The Poincare section is "just after heel strike, legs swapped". Its reduced
state (shape (3,)) is::

    v = (shank_st [rad], d shank_st/dt [rad/s], d thigh_sw/dt [rad/s])

Everything else at the section follows from it: the stance knee is locked at the
crouch angle and its foot rolls on its arc (so the hip follows from shank_st);
the swing (trailing) leg's knee is locked at the crouch angle with zero relative
velocity, and its foot touches the floor (so its thigh angle follows from the
geometry). See :func:`mjgait.walker.section.section_to_full`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from mjgait.walker.params import WalkerParams

__all__ = [
    "COORD_NAMES", "SECTION_NAMES", "ENERGY_KEYS", "MEASURE_KEYS", "StepResult", "Status",
]

COORD_NAMES = ("hip_x", "hip_y", "thigh_st", "shank_st", "thigh_sw", "shank_sw")
SECTION_NAMES = ("shank_st_rad", "shank_st_rad_s", "thigh_sw_rad_s")
#: energy terms of a step (J); the work of the joint torques and the knee's toe-off impulse
#: (mjgait.walker.torques, WalkerParams.knee_omega0_rad_s) are 0 without them. On a periodic gait
#: pushoff + knee_unlock + the torque works = heel_strike_loss + knee_strike_loss.
ENERGY_KEYS = ("pushoff", "pushoff_swing_leg", "pushoff_body", "heel_strike_loss", "knee_strike_loss",
               "knee_unlock", "knee_torque_work", "swing_hip_torque_work", "stance_hip_torque_work")
#: scalar outcome measures (README, "Outcome measures"; energy_J and floquet_abs apart).
MEASURE_KEYS = (
    "speed_m_s", "step_frequency_steps_s", "step_length_m", "peak_knee_flexion_deg",
    "delta_kfs_deg", "peak_knee_flexion_pct", "knee_strike_pct", "foot_clearance_mm",
    "speed_froude", "step_length_per_leg",
)


class Status(StrEnum):
    """Outcome of a step, a gait search or a study point.

    Members are strings (their value goes into CSV and JSON as it is, and compares
    equal to the plain string); ``Status.X.message`` says what the status means.
    """

    def __new__(cls, value: str, message: str) -> "Status":
        obj = str.__new__(cls, value)
        obj._value_ = value
        obj.message = message
        return obj

    OK = "ok", "the step succeeded, or the periodic gait is stable"
    STANCE_FOOT_LIFT = "stance_foot_lift", "the normal force under the stance foot would become negative"
    TRAILING_FOOT_STUCK = "trailing_foot_stuck", "the trailing foot would not leave the floor after heel strike"
    HEEL_IMPULSE_TENSILE = "heel_impulse_tensile", "the leading foot's impulse would pull on the floor"
    FALL = "fall", "the hip fell below the fall height"
    NO_HEEL_STRIKE = "no_heel_strike", "no heel strike within the time limit"
    HIP_BACKWARDS = "hip_backwards", "the hip moves backwards"
    TRIPPED = "tripped", "the swing foot was on the floor when heel strike became possible"
    CONTACT_OFF_ARC = "contact_off_arc", "the heel-strike contact lies outside the arc (its toe or heel end)"
    INVALID_STATE = "invalid_state", "the section state has no valid walker configuration"
    SIM_ERROR = "sim_error", "the integrator or simulator failed"
    NOT_CONVERGED = "not_converged", "Newton found no fixed point of the step map"
    UNSTABLE = "unstable", "the periodic gait has a Floquet multiplier outside the unit circle"
    SKIPPED = "skipped", "a study point not solved: its continuation branch had ended"
    ERROR = "error", "the solver raised an error at this point"
    TARGET_NOT_REACHED = "target_not_reached", "the held measures could not be reached at this point"


@dataclass
class StepResult:
    """One step of the walker, from just after a heel strike to just after the next.

    Arrays: ``t`` (n,) s from the start of the step; ``q``, ``qd`` (n, 6) in the
    coordinates of :data:`COORD_NAMES` (m, rad; m/s, rad/s). Event times are in s
    from the start of the step. ``v_end`` is the reduced section state after the
    next heel strike with the legs swapped (None when the step failed).
    """

    engine: str
    params: WalkerParams
    status: str
    reason: str
    v_start: np.ndarray
    v_end: np.ndarray | None = None
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    qd: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    step_time_s: float = float("nan")
    step_length_m: float = float("nan")
    t_knee_strike_s: float | None = None
    t_toe_pivot_s: float | None = None
    #: (event name, time s) in the order they happened
    events: list[tuple[str, float]] = field(default_factory=list)
    #: energies of the impulses at the end of the step and of the knee strike, J (ENERGY_KEYS)
    energy_J: dict[str, float] = field(default_factory=dict)
    #: True when the heel strike came before the knee strike (the impact locked the knee)
    knee_locked_by_impact: bool = False
    #: direction of the push-off impulse at the end of the step, deg from the vertical, + forward
    pushoff_direction_deg: float = float("nan")
    #: the full state (12,) = (q, qd) just after the next heel strike, legs swapped, the new stance
    #: contact at (0, 0): where the next step starts when the reduced section cannot describe it
    #: (a floor step leaves the trailing foot off the new floor); None when the step failed
    state_after_swap: np.ndarray | None = None
    #: the swing foot's floor contacts during the step (MuJoCo with floor contact): one dict each
    #: (time, % cycle, duration, normal impulse)
    swing_floor_contacts: list[dict[str, float]] = field(default_factory=list)
    #: the hybrid model's guards and admissibility checks as signed margins, positive = admissible
    #: (key -> value in the key's unit; mjgait.engines.automaton.MARGIN_KEYS); a failed step keeps
    #: those found up to its failure
    margins: dict[str, float] = field(default_factory=dict)
    #: engine-specific extras (not relied on by generic code)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK
