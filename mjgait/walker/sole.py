"""The foot's sole and the heel-strike guard: one definition for both engines, the measures and the plots.

The foot is rigid with the shank (the ankle is locked at 0), so the foot angle is
the shank angle ``phi`` (from the vertical, + when the distal end is ahead). Seen
in the foot frame (forward, up, relative to the ankle) the sole is a circular arc
of radius ``R`` about the centre ``(C_x, C_y)``; a point of the arc is named by its
*arc angle* ``a`` (measured at the centre from straight down, + forward)::

    (forward, up) = (C_x + R sin a, C_y - R cos a)

The arc runs from the heel end (``a_heel < 0``) to the toe end (``a_toe > 0``).
With the foot at angle ``phi`` the circle's lowest point has arc angle ``-phi``:
it is the sole's lowest point while it lies on the arc, otherwise the nearer end
(the toe when ``-phi > a_toe``, the heel when ``-phi < a_heel``) is.

:func:`sole_lowest_world` is compiled with numba so that the analytic engine's
event functions call it from compiled code; the MuJoCo controller and the
readouts call the same function from Python with plain floats.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mjgait.infra.jit import njit
from mjgait.walker.params import WalkerParams

__all__ = ["SoleGeometry", "sole_geometry", "sole_lowest_world", "heel_strike_allowed",
           "SOLE_ON_ARC", "SOLE_TOE", "SOLE_HEEL"]

#: kinds of the lowest sole point returned by :func:`sole_lowest_world`
SOLE_ON_ARC, SOLE_TOE, SOLE_HEEL = 0, 1, 2


class SoleGeometry(NamedTuple):
    """The sole's numbers in the foot frame (m, rad), in the order :func:`sole_lowest_world` takes them."""

    radius_m: float
    centre_forward_m: float
    centre_up_m: float
    toe_arc_angle_rad: float
    heel_arc_angle_rad: float
    toe_forward_m: float
    toe_up_m: float
    heel_forward_m: float
    heel_up_m: float


def sole_geometry(p: WalkerParams) -> SoleGeometry:
    """The :class:`SoleGeometry` of ``p`` (the toe and heel ends as points of the arc)."""
    toe, heel = p.toe_foot_frame, p.heel_foot_frame
    return SoleGeometry(p.foot_radius_m, p.foot_centre_forward_m, p.foot_centre_up_m, p.toe_arc_angle_rad,
                        p.heel_arc_angle_rad, toe[0], toe[1], heel[0], heel[1])


@njit(cache=True)
def sole_lowest_world(ax, ay, phi, R, cx, cy, a_toe, a_heel, toe_f, toe_u, heel_f, heel_u):
    """The sole's lowest point in the world, for an ankle at ``(ax, ay)`` and foot angle ``phi``.

    Arguments after ``phi`` are the fields of :class:`SoleGeometry`, in order. Returns
    ``(x, y, kind)``: kind :data:`SOLE_ON_ARC` (the point under the arc centre),
    :data:`SOLE_TOE` or :data:`SOLE_HEEL` (that end of the arc).
    """
    c = math.cos(phi)
    s = math.sin(phi)
    al = -phi
    if al > a_toe:
        return ax + toe_f * c - toe_u * s, ay + toe_f * s + toe_u * c, SOLE_TOE
    if al < a_heel:
        return ax + heel_f * c - heel_u * s, ay + heel_f * s + heel_u * c, SOLE_HEEL
    return ax + cx * c - cy * s, ay + cx * s + cy * c - R, SOLE_ON_ARC


def sole_points_foot_frame(p: WalkerParams, n: int = 25) -> np.ndarray:
    """``n`` points (n, 2) along the sole from heel to toe, (forward, up) relative to the ankle (m)."""
    a = np.linspace(p.heel_arc_angle_rad, p.toe_arc_angle_rad, n)
    return np.stack([p.foot_centre_forward_m + p.foot_radius_m * np.sin(a),
                     p.foot_centre_up_m - p.foot_radius_m * np.cos(a)], axis=-1)


def heel_strike_allowed(swing_sole_x: float, hip_x: float, stance_sole_x: float, margin_m: float) -> bool:
    """Whether a downward crossing of the floor by the swing sole counts as heel strike.

    In crouched gaits the swing foot dips through the floor around 70 % of the
    cycle, with the foot almost under the hip; taking that crossing as heel strike
    would end the step far too early. Heel strike therefore needs the swing sole's
    lowest point ``margin_m`` ahead of the hip and ahead of the stance foot's lowest
    point. An earlier crossing is scuffing, which the model allows (the foot passes
    through the floor). A crossing with the swing knee still free that passes the
    guard is a real heel strike with a bent knee: the impact then locks the knee.
    """
    return swing_sole_x > hip_x + margin_m and swing_sole_x > stance_sole_x
