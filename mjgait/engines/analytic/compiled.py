"""The walker as the compiled dynamics take it: :class:`CompiledModel`, one per walker and thread.

The offsets ``_F_*`` of its flat array are compiled into the njit functions of
:mod:`mjgait.engines.analytic.dynamics` as constants, so this module is one of the compiled sources
whose stamp keys numba's cache (:mod:`mjgait.infra.jit`: every module that mentions njit).
"""

from __future__ import annotations

import threading
from typing import NamedTuple

import numpy as np

from mjgait.walker.geometry import ANKLE_ROW, CENTRE_ROW, N_POINT_PER_LEG, TOE_ROW
from mjgait.walker.sole import SoleGeometry
from mjgait.walker.torques import torque_table

__all__ = ["CompiledModel", "compiled_model", "WORK_SIZE"]

#: size of the scratch array of the compiled right-hand side (see _mass_force_into, rhs_into)
WORK_SIZE = 160

# CompiledModel.flat: the numbers the right-hand side reads, at these offsets (see _flat)
_F_A = 0  # body_a (7, 6), row-major
_F_B = 42  # body_b (7, 6)
_F_M = 84  # body_m (7,)
_F_I = 91  # body_I (7,)
_F_ANG = 98  # body_ang (7,), as floats
_F_G = 105  # g_scale (7,)
_F_SC = 112  # gravity, gravity along the floor, hip stiffness, foot arc radius
_F_CENTRE = 116  # pa, pb of the stance arc's centre (6 + 6)
_F_TOE = 128  # pa, pb of the stance toe (6 + 6)
_F_ANKLE_SW = 140  # pa, pb of the swing ankle (6 + 6): the event functions' swing sole
_F_SOLE = 152  # the sole's numbers in SoleGeometry's order (9), then the crouch angle (rad)
_F_SIZE = 162

SWING_ANKLE_ROW = ANKLE_ROW + N_POINT_PER_LEG  # the swing leg's rows follow the stance leg's


class CompiledModel(NamedTuple):
    """The walker as the compiled functions take it (arrays of :class:`mjgait.walker.geometry.ModelArrays`).

    ``g_scale`` (7,) multiplies gravity per body (1 everywhere for the walker; the
    discussion experiments switch gravity off on the swing leg). ``work`` is the
    right-hand side's scratch array: the compiled functions are not re-entrant on one
    ``work``, so do not share a CompiledModel between threads (:func:`compiled_model`
    gives each thread its own).

    Joint torques (:mod:`mjgait.walker.torques`): ``torque`` (3, 9) their table, ``torque_on`` whether
    any term is non-zero (if not, the compiled code skips them: a zero torque changes nothing),
    ``clock`` (2,) the time of the evaluation (set by ``phase_rhs`` from the state's time entry)
    and the start of the integration segment (set by ``integrate_phase``); the joint powers of
    the last right-hand side are left in ``work[140:143]``.

    ``flat`` (162,): copies of the numbers that the right-hand side and the event functions read (the
    bodies' chain coefficients, masses, inertias and angle columns, ``g_scale``, gravity, the hip
    stiffness, the arc radius, the stance contact points' rows, the swing ankle's row, the sole's
    geometry and the crouch angle), in one array. numba counts references to the arrays a compiled
    function is given, with an atomic increment on entry and a decrement on leaving, for every array
    of this tuple; the right-hand side runs ~650 times a step and the event functions ~100 times, so
    they take this one array instead of the tuple's thirteen (the same numbers: results bit for bit
    the same; an analytic step map about 40 % faster).
    """

    body_a: np.ndarray
    body_b: np.ndarray
    body_m: np.ndarray
    body_I: np.ndarray
    body_ang: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    scalars: np.ndarray
    g_scale: np.ndarray
    work: np.ndarray
    torque: np.ndarray
    torque_on: bool
    clock: np.ndarray
    flat: np.ndarray


def compiled_model(m, g_scale: np.ndarray | None = None) -> CompiledModel:
    """The :class:`CompiledModel` of the ModelArrays ``m`` for the calling thread.

    Built once per (``m``, ``g_scale``, thread) and kept on ``m`` (ModelArrays are cached per
    WalkerParams): the torque table and the arrays are the same for every step of one walker, and
    the scratch arrays (``work``, ``clock``) are only ever used by one thread at a time, inside one
    compiled call, so a thread may reuse its own.
    """
    g = None if g_scale is None else np.ascontiguousarray(g_scale, dtype=float)
    cache = m.__dict__.setdefault("_compiled", {})
    key = (threading.get_ident(), None if g is None else g.tobytes())  # None: gravity on every body
    cm = cache.get(key)
    if cm is None:
        if g is None:
            g = np.ones(7)
        if len(cache) > 64:  # threads come and go (a thread pool, a server): keep the cache small
            cache.clear()
        tab = torque_table(m.params)
        cm = cache[key] = CompiledModel(m.body_a, m.body_b, m.body_m, m.body_I, m.body_ang, m.pa, m.pb,
                                        m.scalars, g, np.empty(WORK_SIZE), tab,
                                        bool(np.any(tab[:, [0, 3, 6, 8]] != 0.0)), np.zeros(2), _flat(m, g))
    return cm


def _flat(m, g_scale: np.ndarray) -> np.ndarray:
    """:attr:`CompiledModel.flat` of the ModelArrays ``m`` with gravity scaled by ``g_scale`` (the offsets
    ``_F_*``)."""
    sc = m.scalars[0]
    flat = np.concatenate([
        np.ravel(m.body_a), np.ravel(m.body_b), m.body_m, m.body_I, m.body_ang.astype(float), g_scale,
        [sc["gravity_m_s2"], sc["gravity_forward_m_s2"], sc["hip_k_Nm_per_rad"], sc["radius_m"]],
        m.pa[CENTRE_ROW], m.pb[CENTRE_ROW], m.pa[TOE_ROW], m.pb[TOE_ROW],
        m.pa[SWING_ANKLE_ROW], m.pb[SWING_ANKLE_ROW], [sc[name] for name in SoleGeometry._fields],
        [sc["crouch_rad"]]]).astype(float)
    if flat.shape != (_F_SIZE,) or m.body_m.shape != (7,):
        raise ValueError(f"walker arrays of unexpected size for the compiled right-hand side: {flat.shape}")
    return flat
