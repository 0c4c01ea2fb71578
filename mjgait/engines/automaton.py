"""One step of the walker as a small hybrid automaton: the vocabulary and the shape both engines share.

A step runs from just after a heel strike (the Poincare section) to just after the next one.
Its state flows continuously in one **mode** at a time; **guards** end a flow; each guard's
event has one **reset** that maps the state across it and sets the next mode; heel strike
ends the step with the double-support transition and the **leg swap**; the **result** is a
:class:`~mjgait.walker.results.StepResult`. :class:`HybridStep` is that loop; each engine's
step is a subclass that fills in the flow, the resets and the swap
(:mod:`mjgait.engines.analytic.step`, :mod:`mjgait.engines.mujoco.controller`).

**Modes** (:class:`Mode`): the stance foot rolls on its arc (``rolling``) or pivots on its toe
(``toe_pivot``), or, in the swing experiments only, the hip and the stance leg are held still
(``held``); the swing knee is ``free`` or ``locked`` at the crouch angle. The stance knee and
both ankles are always locked.

**Events** (the guards' names, as they appear in ``StepResult.events``):

=================  =============================================  ============================================
event              guard                                          reset
=================  =============================================  ============================================
``toe``            the rolling contact reaches the arc's toe end   rolling -> toe_pivot; the toe becomes a
                                                                  hinge (no impact: the point is at rest)
``knee_strike``    swing knee flexion falls to the crouch angle    free -> locked: the knee-lock impulse
``heel_strike``    the swing sole reaches the floor inside the     push-off, then the heel collision
                   heel-strike window                             (:func:`mjgait.walker.sole.heel_strike_allowed`)
``scuff``          a floor crossing outside the window            none (the foot passes through the floor)
``knee_peak``      swing knee flexion velocity through 0          none (logged by the analytic engine)
``knee_release``   ``knee_stop = "unilateral"`` only: the locked  locked -> free (no impact: the knee is at
                   knee's stop reaction would pull                rest relative to the thigh)
                   (:mod:`mjgait.engines.contact_rules`)
=================  =============================================  ============================================

Failure guards end the step with a status (:class:`~mjgait.walker.results.Status`): the stance
foot lifts, the hip falls, the hip moves backwards, no heel strike within the time limit, the
swing foot trips (MuJoCo with floor contact); and the checks of the heel-strike transition:
the leading contact off the arc, a pulling heel impulse, a trailing foot that stays on the
floor, the hip moving backwards after an impulse.

**Margins** (``StepResult.margins``, :class:`Margins`): every guard and admissibility check as a
named signed number, positive = admissible, so that a border of the step map is a margin
crossing 0. The same key means the same check in both engines; a key appears where the
engine makes that check (:data:`MARGIN_KEYS`: the key, the engines, the meaning).
"Smallest over the step" is over the points where the engine evaluates the check (analytic:
the integrator's accepted steps and the phases' ends; MuJoCo: its check steps). A failed
step keeps the margins found up to its failure, and the failing check's margin is <= 0 (or,
where the failure is an event located on its surface, 0 to round-off). :data:`STATUS_MARGINS`
names the margins of each failure status.
"""

from __future__ import annotations

from typing import NamedTuple

from mjgait.walker.results import Status

__all__ = [
    "STANCE_ROLLING", "STANCE_TOE", "STANCE_HELD", "KNEE_FREE", "KNEE_LOCKED", "Mode",
    "TOE", "KNEE_STRIKE", "HEEL_STRIKE", "SCUFF", "KNEE_PEAK", "KNEE_RELEASE", "EVENT_NAMES",
    "MARGIN_KEYS", "STATUS_MARGINS", "Margins", "HybridStep", "knee_strike_lead_s",
]

STANCE_ROLLING, STANCE_TOE, STANCE_HELD = "rolling", "toe_pivot", "held"
KNEE_FREE, KNEE_LOCKED = "free", "locked"

TOE, KNEE_STRIKE, HEEL_STRIKE, SCUFF, KNEE_PEAK = "toe", "knee_strike", "heel_strike", "scuff", "knee_peak"
KNEE_RELEASE = "knee_release"
EVENT_NAMES = (TOE, KNEE_STRIKE, HEEL_STRIKE, SCUFF, KNEE_PEAK, KNEE_RELEASE)


class Mode(NamedTuple):
    """Which contact and locks are active in single support (see the module docstring)."""

    stance: str = STANCE_ROLLING
    swing_knee: str = KNEE_FREE

    @property
    def name(self) -> str:
        """``"<stance>/<swing knee>"``, e.g. ``"toe_pivot/locked"``."""
        return f"{self.stance}/{self.swing_knee}"


_A, _M, _B = ("analytic",), ("mujoco",), ("analytic", "mujoco")
#: margin key -> (engines that make the check, what it is; positive = admissible)
MARGIN_KEYS: dict[str, tuple[tuple[str, ...], str]] = {
    "stance_normal_force_N": (_A, "smallest normal force of the floor on the stance foot in single support"),
    "stance_foot_lift_margin_m": (_M, "lift tolerance (ControllerOptions.lift_tol_m) minus the stance contact "
                                      "point's largest height above the floor at the lift checks"),
    "hip_height_margin_m": (_B, "smallest height of the hip above the fall height (fall_fraction x leg length)"),
    "hip_speed_m_s": (_B, "smallest forward speed of the hip in single support"),
    "hip_speed_after_pushoff_m_s": (_B, "forward speed of the hip just after the push-off"),
    "hip_speed_after_heel_strike_m_s": (_B, "forward speed of the hip just after the heel collision"),
    "time_to_limit_s": (_B, "time limit (t_max_s) minus the heel-strike time; 0 when the limit ends the step"),
    "heel_strike_window_m": (_B, "at heel strike, how far the swing sole's lowest point is inside the heel-strike "
                                 "window: min(x_sole - x_hip - heel_margin_m, x_sole - x_stance_sole)"),
    "heel_contact_on_arc_rad": (_B, "at heel strike, the arc angle by which the leading sole's lowest point lies "
                                    "inside its arc: min(a_toe - a, a - a_heel), a = -(foot angle)"),
    "heel_normal_impulse_Ns": (_A, "normal impulse of the floor on the leading foot at heel strike (pushing)"),
    "leading_foot_down_speed_m_s": (_M, "downward speed of the leading sole's lowest point after the push-off "
                                        "(the analytic engine too with heel_strike = 'unilateral')"),
    "heel_friction_cone_margin_rad": (_M, "smallest, over the heel collision's steps, of the friction cone's "
                                          "half-angle minus the angle from the normal of the force that keeps the "
                                          "leading contact sticking (mujoco.friction): < 0 the heel slides (or "
                                          "lets go)"),
    "leading_foot_settle_margin_m": (_M, "lift tolerance minus the leading sole's height after the settle steps"),
    "trailing_foot_lift_speed_m_s": (_B, "upward speed of the trailing foot's contact point after heel strike"),
    "swing_clearance_at_window_m": (_M, "with swing_floor_contact: the swing sole's height above the contact "
                                        "margin when the heel-strike window opens (at most 0 with a floor force)"),
    "knee_strike_lead_s": (_B, "time from the knee strike to heel strike; negative when heel strike comes "
                               "first (see knee_strike_lead_s): a border of the mode sequence, not a failure"),
    "stance_foot_past_toe_rad": (_B, "at heel strike, the stance foot's rotation past the toe end of its arc "
                                     "(> 0: it pivots on its toe): a border of the mode sequence, not a failure"),
}

#: failure status -> its margins (each engine has at least one of them)
STATUS_MARGINS: dict[str, tuple[str, ...]] = {
    Status.STANCE_FOOT_LIFT: ("stance_normal_force_N", "stance_foot_lift_margin_m"),
    Status.FALL: ("hip_height_margin_m",),
    Status.HIP_BACKWARDS: ("hip_speed_m_s", "hip_speed_after_pushoff_m_s", "hip_speed_after_heel_strike_m_s"),
    Status.NO_HEEL_STRIKE: ("time_to_limit_s",),
    Status.CONTACT_OFF_ARC: ("heel_contact_on_arc_rad",),
    Status.HEEL_IMPULSE_TENSILE: ("heel_normal_impulse_Ns", "leading_foot_down_speed_m_s",
                                  "leading_foot_settle_margin_m"),
    Status.TRAILING_FOOT_STUCK: ("trailing_foot_lift_speed_m_s",),
    Status.TRIPPED: ("swing_clearance_at_window_m",),
}


class Margins(dict):
    """The step's margins (key -> float, see :data:`MARGIN_KEYS`); :meth:`as_floats` at the step's end."""

    def as_floats(self) -> Margins:
        """Every value as a Python float (the engines' numbers may be NumPy scalars)."""
        for k, x in self.items():
            self[k] = float(x)
        return self

    def lower(self, key: str, value: float) -> None:
        """Keep the smallest value seen for ``key`` (a check made more than once in a step)."""
        value = float(value)
        old = self.get(key)
        if old is None or value < old:
            self[key] = value


def knee_strike_lead_s(t_heel_strike_s: float, t_knee_strike_s: float | None, flexion_beyond_crouch_rad: float,
                       flexion_rate_rad_s: float) -> float:
    """The ``knee_strike_lead_s`` margin: ``t_hs - t_ks`` when the knee struck first; otherwise
    (heel strike with a bent knee) minus the time the knee would still need at its flexion speed,
    ``-(flexion - crouch) / |d flexion/dt|`` (continuous through 0 where the two events meet)."""
    if t_knee_strike_s is not None:
        return float(t_heel_strike_s - t_knee_strike_s)
    return -float(flexion_beyond_crouch_rad) / max(abs(float(flexion_rate_rad_s)), 1e-12)


class HybridStep:
    """The shape of one step of either engine: begin, then flow / reset until heel strike, then the
    heel-strike transition, the leg swap and the result. A subclass implements the methods below; the results
    go into its StepResult (or the engine's outcome) as they are found, and a failure raises the
    engine's ``StepFailure`` from wherever its guard or check fires."""

    #: the current mode
    mode: Mode

    def run(self) -> None:
        self.begin()
        while True:
            event = self.flow()
            if event == HEEL_STRIKE:
                break
            if event == TOE:
                self.reset_toe()
            elif event == KNEE_STRIKE:
                self.reset_knee_strike()
            else:  # pragma: no cover - flow() returns only these three
                raise RuntimeError(f"unknown event {event!r}")
        self.heel_strike()
        self.swap_legs()
        self.finish()

    def begin(self) -> None:
        """The start state and mode (the swing knee may stay locked from the start)."""
        raise NotImplementedError

    def flow(self) -> str:
        """The continuous dynamics of the current mode until a guard changes the mode or ends the step:
        returns ``TOE``, ``KNEE_STRIKE`` or ``HEEL_STRIKE`` (the events that need no reset, such as a
        scuff, are handled inside); a failure guard raises."""
        raise NotImplementedError

    def reset_toe(self) -> None:
        """rolling -> toe_pivot."""
        raise NotImplementedError

    def reset_knee_strike(self) -> None:
        """swing knee free -> locked (the knee-lock impulse)."""
        raise NotImplementedError

    def heel_strike(self) -> None:
        """The double-support transition at heel strike: push-off, then the heel collision, with their checks."""
        raise NotImplementedError

    def swap_legs(self) -> None:
        """The leading leg becomes the stance leg: the state after the step, in the next step's labelling."""
        raise NotImplementedError

    def finish(self) -> None:
        """The result: energies, extras, the recorded trajectory."""
        raise NotImplementedError
