"""The exact hybrid model: one step of the walker as an event-driven ODE with impulse maps.

A step runs from just after a heel strike (the Poincare section) to just after the
next one. Single support alternates between phases (stance foot rolling on its arc,
then pivoting on its toe; swing knee free, then locked); events end the phases:

* toe: the rolling contact reaches the toe end of the arc; the toe becomes a hinge
  (no impact: the contact point is at rest at that instant);
* knee strike: swing knee flexion falls back to the crouch angle; a perfectly
  inelastic impulse locks the knee (eq. 31 with the knee row added);
* heel strike: the swing foot's sole reaches the floor (guarded, see
  :meth:`~mjgait.engines.analytic.step.AnalyticStep.heel_guard`); then push-off (eq. 28) and the heel
  collision (eq. 31, e = 0) at one instant, and the legs swap roles;
* failures: stance foot lift (normal force < 0), fall (hip below half the leg
  length), hip moving backwards (checked during the phases and after each
  impulse), no heel strike within the time limit.

The step itself is the hybrid automaton of :mod:`mjgait.engines.analytic.step`; this module
is the engine's API (:class:`AnalyticEngine`) and its options (:class:`StepOptions`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.engines.analytic import CAPABILITIES
from mjgait.engines.analytic.impacts import StepFailure, Transition, double_support
from mjgait.engines.analytic.step import AnalyticStep
from mjgait.engines.automaton import HEEL_STRIKE, KNEE_STRIKE
from mjgait.engines.base import EngineOptions
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status, StepResult
from mjgait.walker.section import SectionError, heuristic_guess

__all__ = ["AnalyticEngine", "StepOptions", "Transition", "double_support"]


@dataclass(frozen=True)
class StepOptions(EngineOptions):
    """Numerical and model options of the analytic step (the shared ones: :class:`EngineOptions`).

    rtol, atol: integration tolerances (rtol 1e-10 keeps fixed points within 1e-8 of rtol 1e-12's).
    record_dt_s: spacing of the recorded trajectory: the samples at k * record_dt_s come from the
        integrator's 7th-order continuous extension of each step, beside the exact states at the
        phases' starts and events; recording leaves the integration steps, and so the step map,
        unchanged (bit for bit). 0: every accepted integration step is recorded instead.
    max_step_s: the integrator's largest step (s).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    record_dt_s: float = 2e-3
    max_step_s: float = 1.0
    #: "compiled" (DOP853 in numba, the default) or "scipy" (solve_ivp's DOP853 on the same
    #: compiled right-hand side: the reference driver for checks and the benchmark baseline)
    integrator: str = "compiled"


class AnalyticEngine:
    """The paper's TMT model (appendix A.2-A.7) with exact event localisation.

    The step options beyond the walk's (``floor_m``, ``start``) exist for the paper's discussion
    experiments: ``pushoff_angle_rad`` fixes the push-off direction (from the vertical, + forward)
    instead of pointing it at the hip; ``gravity_scale`` (7,) scales gravity per body (upper body,
    stance thigh, shank, foot, swing thigh, shank, foot); ``hip_held`` holds the hip and the
    stance leg still (only the swing leg moves); ``until="knee_strike"`` ends the step at the
    swing knee's strike (see :meth:`step`). The swing experiments
    (:mod:`mjgait.studies.experiments.swing`) use the last three.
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
             start: tuple[np.ndarray, np.ndarray] | None = None, gravity_scale: np.ndarray | None = None,
             hip_held: bool = False, until: str = HEEL_STRIKE) -> StepResult:
        """One step from the reduced section state ``v`` (3,); see mjgait.results.

        ``floor_m``: height (m) of the floor that this step's heel strike lands on,
        relative to the stance foot's floor (negative: a step down); the end state is
        shifted so that the new stance contact is at (0, 0) again
        (``StepResult.state_after_swap``, (12,)). ``start``: a full start state
        (Q (6,), Qd (6,)) with the stance contact at (0, 0), instead of ``v``'s (the
        step after a floor change, whose trailing foot is off the stance floor).

        ``until="knee_strike"``: single support only, until the swing knee strikes (or the time
        limit ``options.t_max_s``); the guards are the toe, the knee strike, the stance foot's
        lift and the fall; the result has no ``v_end``, ``extra["ended_by"]`` says what ended it
        ("knee_strike", "knee_locked" where the knee never unlocks, "time_limit", or the failing
        guard) and the trajectory is kept whatever the status. ``hip_held`` needs it."""
        v = np.asarray(v, dtype=float).copy()
        if until not in (HEEL_STRIKE, KNEE_STRIKE):
            raise ValueError(f"until must be {HEEL_STRIKE!r} or {KNEE_STRIKE!r}, got {until!r}")
        if hip_held and until != KNEE_STRIKE:
            raise ValueError("hip_held needs until='knee_strike' (a held hip has no heel strike)")
        res = StepResult(engine=self.name, params=params, status=Status.OK, reason="", v_start=v)
        try:
            step = AnalyticStep(self.options, v, params, res, record=record, pushoff_angle_rad=pushoff_angle_rad,
                                floor_m=float(floor_m), start=start, gravity_scale=gravity_scale,
                                hip_held=bool(hip_held), until=until)
            if until == HEEL_STRIKE:
                step.run()
            else:
                step.run_until_knee_strike()
        except StepFailure as f:
            res.status, res.reason, res.v_end = f.status, f.reason, None
        except SectionError as e:
            res.status, res.reason, res.v_end = Status.INVALID_STATE, str(e), None
        return res

    def step_many(self, vs: list[np.ndarray], params: WalkerParams, **step_options) -> list[StepResult]:
        """``[step(v, params, record=False, **step_options) for v in vs]``, in this thread.

        The phases integrate in compiled code without the GIL, so these maps could run on two threads
        (:func:`mjgait.engines.base.map_threads`, as the MuJoCo engine's do, bit for bit the same), but an
        analytic map is short (about 0.35 ms on a 2-core machine), a third of it Python between its four
        compiled phases: two threads hand the GIL back and forth at every phase, and measured that way the
        six Floquet maps took 2.5-3.1 ms (median) against 2.2 ms in one thread, and a continuation point
        5.4-5.9 ms against 3.8-4.3 ms (docs/performance.md)."""
        return [self.step(v, params, record=False, **step_options) for v in vs]

    def initial_guess(self, params: WalkerParams) -> np.ndarray:
        """A rough section state for a cold start (see mjgait.gait.solve.cold_start)."""
        return heuristic_guess(params)
