"""The event functions of a single-support phase, compiled: which gait events end it, and where.

Each event is a scalar function of the state with a direction (+1: it happens when the function
rises through 0, -1: when it falls through 0), in the shape of ``solve_ivp`` events. They read the
walker from its flat array (:attr:`mjgait.engines.analytic.compiled.CompiledModel.flat`) and write
into a buffer the caller owns: the integrator evaluates them on every step and many times while it
locates an event, so they allocate nothing and take no tuple of arrays.
"""

from __future__ import annotations

import math

import numpy as np

from mjgait.engines.analytic.compiled import _F_ANKLE_SW, _F_SOLE
from mjgait.engines.analytic.dynamics import CONTACT_ARC, CONTACT_TOE
from mjgait.infra.jit import njit
from mjgait.walker.geometry import IX, IY, S1, S2, T2
from mjgait.walker.sole import sole_lowest_world

__all__ = ["EV_NAMES", "EV_DIRECTION", "N_EV", "EV_STANCE_LIFT", "EV_KNEE_RELEASE", "REARM_HEIGHT_M",
           "events_into"]

#: event names, by index; directions: +1 rising, -1 falling
EV_NAMES = ("toe", "knee_strike", "heel_crossing", "heel_rearm", "stance_lift", "fall",
            "hip_backwards", "knee_peak", "knee_release")
EV_DIRECTION = np.array([1, -1, -1, 1, -1, -1, -1, -1, -1], dtype=np.int64)
N_EV = len(EV_NAMES)
EV_STANCE_LIFT = EV_NAMES.index("stance_lift")
#: the locked swing knee's stop reaction falls through 0 (mjgait.engines.contact_rules: a unilateral stop)
EV_KNEE_RELEASE = EV_NAMES.index("knee_release")
#: height the swing foot must regain after a skipped floor crossing before heel strike is watched again
REARM_HEIGHT_M = 1e-9


@njit(cache=True, _nrt=False)
def _swing_sole_height(y, fl):
    """Height (m) of the swing sole's lowest point at the state ``y`` (its first 6 entries): the swing
    ankle's position (as :func:`mjgait.walker.geometry.point_pos` sums it), then
    :func:`mjgait.walker.sole.sole_lowest_world` at the swing foot's angle."""
    x = y[0]
    h = y[1]
    for k in range(2, 6):
        ak = fl[_F_ANKLE_SW + k]
        bk = fl[_F_ANKLE_SW + 6 + k]
        if ak != 0.0 or bk != 0.0:
            s = math.sin(y[k])
            c = math.cos(y[k])
            x += ak * s + bk * c
            h += -ak * c + bk * s
    o = _F_SOLE
    return sole_lowest_world(x, h, y[S2], fl[o], fl[o + 1], fl[o + 2], fl[o + 3], fl[o + 4], fl[o + 5],
                             fl[o + 6], fl[o + 7], fl[o + 8])[1]


@njit(cache=True, _nrt=False)
def events_into(g, y, lam, fl, contact, y_fall, y_floor):
    """The event functions (N_EV,) at the state ``y`` into ``g``, given the constraint multipliers ``lam``
    (3,) at ``y`` (the stance contact's 2 and the locked swing knee's reaction); see EV_NAMES.
    ``y_floor``: the height (m) of the floor under the swing foot (heel strike is its sole reaching it);
    ``y_fall``: the hip height (m) below which the walker has fallen."""
    g[0] = -y[S1] - fl[_F_SOLE + 3]  # the stance foot rolls past its toe
    g[1] = y[T2] - y[S2] - fl[_F_SOLE + 9]  # the swing knee reaches the crouch angle
    h = _swing_sole_height(y, fl) - y_floor
    g[2] = h
    # re-arm a little above the floor, so that the restart right after a skipped
    # crossing (h ~ 0, of either sign after round-off) is always on the negative side
    g[3] = h - REARM_HEIGHT_M
    g[4] = -lam[1] if contact == CONTACT_ARC or contact == CONTACT_TOE else 1.0  # no stance contact: none to lift
    g[5] = y[IY] - y_fall
    g[6] = y[6 + IX]
    g[7] = y[6 + T2] - y[6 + S2]
    g[8] = lam[2]


@njit(cache=True)
def is_before(g, g0):
    """Whether an event value g lies on the side of g0 (the step's start): the event is still ahead."""
    return (g > 0.0) == (g0 > 0.0) and g != 0.0


@njit(cache=True, nogil=True)
def lower(g_min, g):
    """g_min = min(g_min, g), element by element (the event functions' smallest values, for the margins)."""
    for e in range(g.shape[0]):
        if g[e] < g_min[e]:
            g_min[e] = g[e]
