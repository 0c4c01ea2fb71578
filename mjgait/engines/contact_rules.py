"""The unilateral constraints' rules, written once for both engines.

Every contact and stop of the walker is one-sided: it can push, never pull. A constraint
that is active keeps its reaction (the multiplier of the constrained equations) of one sign,
and the instant that reaction would change sign the constraint has to let go. Both engines
ask here, the analytic one with the exact multiplier of its constrained equations, MuJoCo
with the constraint force of its equality (``efc_force``); the sign conventions below make
the two the same number.

* **Knee stop** (the swing knee at the crouch angle): its reaction ``tau`` (N m) is the
  torque the stop exerts on the knee, positive when it pushes the knee towards flexion
  (the stop keeps the knee from extending past the crouch angle: compressive). With
  :data:`UNILATERAL` the stop holds while ``tau >= 0`` and releases the knee when
  ``tau < 0`` (holding it would need a pull, e.g. under an applied flexion torque); with
  :data:`LOCK` (the paper's rule, the default) a locked knee stays locked until heel strike
  whatever its reaction. At toe-off both rules lock the new swing knee only if it would
  otherwise extend past the stop (its free flexion acceleration < 0, i.e. ``tau > 0``).
* **Stance foot** (rolling or on its toe): holds while the floor's normal force is
  compressive; a pulling normal force is the ``stance_foot_lift`` failure of both engines.
* **Collision** (heel strike): a plastic impact at a contact point is admissible when the
  point approaches the floor (normal speed < 0 before) *and* the impulse that stops it is
  compressive (> 0): the two halves of the impact's complementarity
  (``impulse >= 0``, ``separation speed after >= 0``, one of them 0).
  :func:`collision_admissible` says which state is admissible where the two tests disagree.
"""

from __future__ import annotations

__all__ = ["LOCK", "UNILATERAL", "KNEE_STOP_RULES", "IMPULSE", "HEEL_STRIKE_RULES", "knee_stop_holds",
           "knee_stop_releases", "collision_admissible", "check_knee_stop"]

#: heel strike (WalkerParams.heel_strike): the sticking collision's normal impulse must push (the default)
IMPULSE = "impulse"
HEEL_STRIKE_RULES = (IMPULSE, "unilateral")
#: the paper's rule: once locked, the knee stays locked until heel strike
LOCK = "lock"
#: a one-sided stop: it holds while its reaction pushes and releases when it would pull
UNILATERAL = "unilateral"
KNEE_STOP_RULES = (LOCK, UNILATERAL)


def knee_stop_holds(reaction_Nm: float) -> bool:
    """Whether a one-sided knee stop can hold with the reaction ``reaction_Nm`` (positive: it pushes
    the knee towards flexion). 0 holds: the stop lets go only once holding would need a pull."""
    return reaction_Nm >= 0.0


def knee_stop_releases(rule: str, reaction_Nm: float) -> bool:
    """Whether a locked swing knee is released under ``rule`` with the stop's reaction ``reaction_Nm``
    (see the module docstring): never under :data:`LOCK`, when the reaction pulls under
    :data:`UNILATERAL`."""
    return rule == UNILATERAL and not knee_stop_holds(reaction_Nm)


def collision_admissible(approach_speed_m_s: float, normal_impulse_Ns: float) -> tuple[bool, str]:
    """Whether a plastic collision at a contact point is admissible, and why.

    ``approach_speed_m_s``: the point's normal speed towards the floor before the impact
    (> 0: approaching); ``normal_impulse_Ns``: the normal impulse of a sticking plastic
    impact that stops it (> 0: pushing). Complementarity of the impact (the impulse is
    >= 0, the separation speed after it is >= 0, and one of them is 0) admits the collision
    only when both are positive. Where the tests disagree:

    * approaching but the impulse would pull: the impact with this contact set is not
      admissible (no impulse >= 0 stops the point), the state with this collision is not;
      the step ends in the failure ``heel_impulse_tensile``;
    * not approaching but the impulse would push: no collision (impulse 0, the point
      leaves the floor or stays on it without a jump) is the admissible state.
    """
    approach = approach_speed_m_s > 0.0
    push = normal_impulse_Ns > 0.0
    if approach and push:
        return True, "the point approaches and the impulse pushes"
    if approach:
        return False, "the point approaches but a sticking impact would pull: no admissible impulse"
    if push:
        return False, "the point does not approach: no collision (impulse 0) is the admissible state"
    return False, "the point does not approach and the impulse would pull"


def check_knee_stop(rule: str, supported: frozenset[str] | tuple[str, ...], where: str) -> None:
    """Raise a one-line ``ValueError`` when ``rule`` is unknown or not in ``supported`` (the rules
    an engine or a study can use; ``where`` names it)."""
    from mjgait.walker.params import ParamError

    if rule not in KNEE_STOP_RULES:
        raise ParamError(f"unknown knee_stop {rule!r}: choose from {', '.join(KNEE_STOP_RULES)}")
    if rule not in supported:
        raise ParamError(f"knee_stop = {rule!r} is not available in {where} (it supports "
                         f"{', '.join(sorted(supported)) or 'none'})")
