"""The impulse maps of the exact hybrid model: knee strike, push-off and heel strike (eqs. 28 and 31, e = 0).

Each map is the velocity jump of an impulse at one configuration, with constraints
held (:func:`mjgait.engines.analytic.dynamics.impulse_solve`):

* :func:`knee_strike`: the swing knee locks at the crouch angle, the stance contact
  and the stance knee lock are held;
* :func:`push_off`: an impulse of magnitude ``pushoff_Ns`` at the trailing (stance)
  foot's contact point, neither foot constrained, all knees locked;
* :func:`heel_strike`: the leading (swing) foot starts rolling from rest, the
  trailing foot is free, all knees locked;
* :func:`double_support`: push-off, then heel strike, with the engine's checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjgait.engines.analytic.dynamics import (
    CONTACT_ARC,
    CONTACT_NONE,
    CompiledModel,
    body_kinetic_energies,
    compiled_model,
    constraints,
    impulse_solve,
    mass_force,
)
from mjgait.engines.contact_rules import UNILATERAL, collision_admissible
from mjgait.infra.jit import njit
from mjgait.walker.geometry import (
    CENTRE_ROW,
    IX,
    IY,
    N_POINT_PER_LEG,
    S1,
    S2,
    T1,
    model_arrays,
    point_jac,
    point_pos,
    pushoff_point,
    sole_lowest,
)
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

__all__ = ["StepFailure", "Transition", "knee_strike", "push_off", "heel_strike", "double_support"]


class StepFailure(Exception):
    """A step ends in a failure ``status`` (a :class:`mjgait.walker.results.Status`) for ``reason``."""

    def __init__(self, status: str, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason


@njit(cache=True)
def knee_strike(Q, Qd, model, contact, K0):
    """The swing knee's perfectly inelastic lock (eq. 31 with the knee row added).

    The stance contact (``contact``, with its x constant ``K0``) and the stance knee
    lock are held; ``model`` is a :class:`CompiledModel`. Returns ``(Qd+, energy lost
    [J], residual)``: the largest residual of the held constraints at ``Q`` (the swing
    knee's own row, the event function, excluded).
    """
    M, _ = mass_force(Q, Qd, model)
    D, _, r = constraints(Q, Qd, model.pa, model.pb, model.scalars, contact, True, True, K0)
    qd, _ = impulse_solve(M, D, Qd, np.zeros(6))
    loss = body_kinetic_energies(Q, Qd, model).sum() - body_kinetic_energies(Q, qd, model).sum()
    res = 0.0
    for i in range(r.shape[0] - 1):
        res = max(res, abs(r[i]))
    return qd, loss, res


@njit(cache=True)
def _pushoff_impulse(Q, Qd, model, a, b, impulse):
    """Velocity after the impulse (2,) at the chain point (a, b), all knees locked, no foot held."""
    M, _ = mass_force(Q, Qd, model)
    Dc, _, _ = constraints(Q, Qd, model.pa, model.pb, model.scalars, CONTACT_NONE, True, True, 0.0)
    qd, _ = impulse_solve(M, Dc, Qd, point_jac(Q, a, b).T @ impulse)
    return qd


def push_off(Q: np.ndarray, Qd: np.ndarray, p: WalkerParams, model: CompiledModel, contact: int,
             pushoff_angle_rad: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Push-off (eq. 28): the impulse ``p.pushoff_Ns * u`` at the trailing foot's contact point.

    The point is the arc point under the arc centre, or the toe when ``contact`` is
    CONTACT_TOE; ``u`` points at the hip, or at ``pushoff_angle_rad`` from the vertical
    (+ forward). Neither foot is constrained, both knees stay locked. Returns
    ``(Qd+, u, point (2,), point Jacobian (2, 6))``.
    """
    angle = math.nan if pushoff_angle_rad is None else float(pushoff_angle_rad)
    return _push_off(Q, Qd, model, contact, float(p.pushoff_Ns), angle)


@njit(cache=True)
def _push_off(Q, Qd, model, contact, impulse_Ns, angle):
    """:func:`push_off` compiled; ``angle`` NaN: towards the hip."""
    a, b = pushoff_point(Q, model.pa, model.pb, model.scalars, contact != CONTACT_ARC)
    cp = point_pos(Q, a, b)
    u = np.empty(2)
    if np.isnan(angle):
        u[0] = Q[IX] - cp[0]
        u[1] = Q[IY] - cp[1]
        nu = np.sqrt(u[0] * u[0] + u[1] * u[1])
        u[0] /= nu
        u[1] /= nu
    else:
        u[0] = np.sin(angle)
        u[1] = np.cos(angle)
    qd = _pushoff_impulse(Q, Qd, model, a, b, impulse_Ns * u)
    return qd, u, cp, point_jac(Q, a, b)


@njit(cache=True)
def _double_support(Q, Qd, model, contact, impulse_Ns, angle, trailing_free):
    """The numbers of :func:`double_support` in one compiled call (``trailing_free``: the trailing knee
    released at the collision, :func:`heel_strike`): (Qd after push-off, u, push-off
    point, its Jacobian, Qd after heel strike, heel impulses rho, the leading sole's (x, kind),
    body kinetic energies before, after push-off and after heel strike)."""
    ke0 = body_kinetic_energies(Q, Qd, model)
    qd1, u, cp, Jp = _push_off(Q, Qd, model, contact, impulse_Ns, angle)
    ke1 = body_kinetic_energies(Q, qd1, model)
    xl, _, kind = sole_lowest(Q, model.pa, model.pb, model.scalars, 1)
    qd2, rho = heel_strike(Q, qd1, model, trailing_free)
    ke2 = body_kinetic_energies(Q, qd2, model)
    return qd1, u, cp, Jp, qd2, rho, xl, kind, ke0, ke1, ke2


@njit(cache=True)
def heel_strike(Q, Qd, model, trailing_free=False):
    """Heel strike (eq. 31, e = 0): the leading (swing) foot rolls from rest on its arc, the
    trailing foot is free, both knees stay locked; ``model`` is a :class:`CompiledModel`.

    ``trailing_free`` (``WalkerParams.trailing_knee_at_heel_strike`` "free"): the trailing knee is
    released at the collision (its lock row dropped), unless the impulse would then extend it past
    its stop: the stop is one-sided, so it then holds and the collision is the locked one.

    Returns ``(Qd+, rho)``: the constraint impulse on the walker is ``-D^T rho`` with D the
    leading foot's rolling rows (x, y) then the knee locks held, so ``-rho[1]`` is the normal impulse.
    """
    M, _ = mass_force(Q, Qd, model)
    if trailing_free:
        Dl, _, _ = constraints(Q, Qd, model.pa, model.pb, model.scalars, CONTACT_NONE, True, False, 0.0)
        qd, rho = impulse_solve(M, _leading_rows(Q, model, Dl), Qd, np.zeros(6))
        if qd[T1] - qd[S1] >= 0.0:  # the trailing knee flexes (thigh - shank grows): the stop lets it go
            return qd, rho
    Dc, _, _ = constraints(Q, Qd, model.pa, model.pb, model.scalars, CONTACT_NONE, True, True, 0.0)
    return impulse_solve(M, _leading_rows(Q, model, Dc), Qd, np.zeros(6))


@njit(cache=True)
def _leading_rows(Q, model, Dk):
    """The leading foot's rolling rows (x, y) on top of the knee-lock rows ``Dk``."""
    row = CENTRE_ROW + N_POINT_PER_LEG  # the swing leg's arc centre
    D = np.zeros((2 + Dk.shape[0], 6))
    Jp = point_jac(Q, model.pa[row], model.pb[row])
    for j in range(6):  # element by element (see integrate._record)
        D[0, j] = Jp[0, j]
        D[1, j] = Jp[1, j]
        for k in range(Dk.shape[0]):
            D[2 + k, j] = Dk[k, j]
    D[0, S2] += model.scalars[0].radius_m  # rolling: centre_x + R * shank, as geometry.rolling_jac
    return D


@dataclass
class Transition:
    """The double-support transition at heel strike: push-off (eq. 28), then the heel collision
    (eq. 31, e = 0), with the work each does. Velocities (6,) in the step's labelling."""

    qd_before: np.ndarray
    qd_after_pushoff: np.ndarray
    qd_after_heel_strike: np.ndarray
    pushoff_J: float
    pushoff_swing_leg_J: float
    heel_strike_loss_J: float
    heel_normal_impulse_Ns: float
    trailing_contact_vy_m_s: float
    pushoff_direction: np.ndarray
    pushoff_point: np.ndarray
    lead_contact_x: float
    ke_bodies_before: np.ndarray


def double_support(Q: np.ndarray, Qd: np.ndarray, p: WalkerParams, contact: int,
                   pushoff_angle_rad: float | None = None, model: CompiledModel | None = None,
                   margins: dict | None = None) -> Transition:
    """Push-off under the trailing (stance) foot, then the leading (swing) foot's collision.

    Both at configuration ``Q`` with all joints locked (:func:`push_off`, then
    :func:`heel_strike`). Raises :class:`StepFailure` when the leading impulse would
    pull, the trailing foot would not leave the floor, the hip would move backwards,
    or the leading contact is off the arc. ``model`` defaults to ``p``'s. ``margins``: a dict
    that receives each check's margin (mjgait.engines.automaton.MARGIN_KEYS) before the checks.
    """
    m = model_arrays(p)
    if model is None:
        model = compiled_model(m)
    angle = math.nan if pushoff_angle_rad is None else float(pushoff_angle_rad)
    free = p.trailing_knee_at_heel_strike == "free"
    if free and pushoff_angle_rad is not None and p.pushoff_Ns != 0.0:
        # the section state's trailing knee rate is rebuilt from a push-off towards the hip
        raise ValueError("trailing_knee_at_heel_strike = 'free' needs the push-off towards the hip")
    Qd1, u, cp, Jp, Qd2, rho, xl, kind, ke_bodies0, ke_bodies1, ke_bodies2 = _double_support(
        Q, Qd, model, contact, float(p.pushoff_Ns), angle, free)
    dke = ke_bodies1 - ke_bodies0
    normal_impulse = float(-rho[1])
    vy_trailing = float((Jp @ Qd2)[1])
    # the leading sole's lowest point is below its arc centre: its normal speed after the push-off
    # is the centre's (the rolling rows of heel_strike)
    unilateral = p.heel_strike == UNILATERAL
    if unilateral:
        row = CENTRE_ROW + N_POINT_PER_LEG
        down_speed = -float((point_jac(Q, m.pa[row], m.pb[row]) @ Qd1)[1])
    if margins is not None:
        sc = model.scalars[0]
        arc_angle = -float(Q[S2])  # the lowest point's arc angle (the foot angle is the shank's)
        margins.update(hip_speed_after_pushoff_m_s=float(Qd1[IX]),
                       heel_contact_on_arc_rad=min(sc["toe_arc_angle_rad"] - arc_angle,
                                                   arc_angle - sc["heel_arc_angle_rad"]),
                       heel_normal_impulse_Ns=normal_impulse, trailing_foot_lift_speed_m_s=vy_trailing,
                       hip_speed_after_heel_strike_m_s=float(Qd2[IX]))
        if unilateral:
            margins["leading_foot_down_speed_m_s"] = down_speed
    if Qd1[IX] <= 0.0:
        raise StepFailure(Status.HIP_BACKWARDS, "hip moves backwards after push-off")
    if kind != 0:
        raise StepFailure(Status.CONTACT_OFF_ARC,
                          f"heel strike contact is the {'toe' if kind == 1 else 'heel'} end, not the arc")
    if unilateral:  # a collision only where the point approaches and its impulse pushes
        ok, why = collision_admissible(down_speed, normal_impulse)
        if not ok:
            raise StepFailure(Status.HEEL_IMPULSE_TENSILE, f"no admissible heel strike: {why} (leading point down at "
                                                           f"{down_speed:.3g} m/s, impulse {normal_impulse:.3g} N s)")
    if normal_impulse <= 0.0:
        raise StepFailure(Status.HEEL_IMPULSE_TENSILE,
                          f"leading-foot impulse would pull on the floor ({normal_impulse:.3g} N s)")
    if vy_trailing <= 0.0:
        raise StepFailure(Status.TRAILING_FOOT_STUCK,
                          f"trailing foot does not leave the floor (contact velocity {vy_trailing:.3g} m/s)")
    if Qd2[IX] <= 0.0:
        raise StepFailure(Status.HIP_BACKWARDS, "hip moves backwards after heel strike")
    return Transition(
        qd_before=Qd, qd_after_pushoff=Qd1, qd_after_heel_strike=Qd2, pushoff_J=float(dke.sum()),
        pushoff_swing_leg_J=float(dke[m.leg_of_body == 0].sum()),
        heel_strike_loss_J=float(ke_bodies1.sum() - ke_bodies2.sum()),
        heel_normal_impulse_Ns=normal_impulse, trailing_contact_vy_m_s=vy_trailing, pushoff_direction=u,
        pushoff_point=cp, lead_contact_x=float(xl), ke_bodies_before=ke_bodies0)
