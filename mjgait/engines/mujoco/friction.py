"""Whether a MuJoCo contact sticks or slides, as a signed angle: the heel collision's friction-cone margin.

MuJoCo's constraint solver puts each elliptic-cone contact of a step in one of three zones of its dual cone,
from the constraint's residual acceleration ``jar = J qacc - aref`` at the solution, mapped to ``U_0 = mu jar_0``,
``U_j = friction_j jar_j`` (``mu`` the contact's regularised friction, :attr:`mujoco.MjContact.mu`): separating
(no force), sticking (``mu U_0 + |U_t| <= 0``: every component of the contact force is the quadratic one, the
contact point's velocity is arrested) and sliding (between them: the force lies on the friction cone). The
walker's heel strike is a sticking (no-slip) plastic impact, as in the analytic model; with a finite friction
coefficient the sticking impulse leaves the cone before its normal part can turn tensile (the tangential impulse
grows without bound relative to the normal one as the push-off falls towards the analytic border), and past that
push-off MuJoCo's heel slides instead: the step map has a kink there and the step is no longer the model's.

:func:`stick_margin_rad` is the sticking zone's test as an angle: the cone's half-angle ``atan(mu)`` minus the
angle of ``(-U_0, |U_t|)`` from the normal, positive inside the sticking zone, 0 on its edge, negative when the
contact slides or separates. With the walker's contacts (isotropic friction, ``impratio`` 1) ``U`` is parallel
to the sticking force ``-efc_D jar``, so the margin is the friction cone's half-angle minus the angle by which
the contact force the stick needs leans from the normal. :func:`contact_stick_margin_rad` reads it for one
geom's contacts after an ``mj_step`` (the arrays of that step's solve); it reads and changes nothing else.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = ["stick_margin_rad", "contact_stick_margin_rad"]


_ELLIPTIC = int(mujoco.mjtConstraint.mjCNSTR_CONTACT_ELLIPTIC)


def stick_margin_rad(jar: np.ndarray, mu: float, friction: np.ndarray) -> float:
    """The sticking-zone margin (rad) of one elliptic contact from its ``dim`` residual accelerations ``jar``
    (normal first), its regularised friction ``mu`` and its ``dim - 1`` friction coefficients."""
    u0 = mu * float(jar[0])
    ut = math.sqrt(float(np.dot(friction * jar[1:], friction * jar[1:])))
    return math.atan(mu) - math.atan2(ut, -u0)


def contact_stick_margin_rad(m: mujoco.MjModel, d: mujoco.MjData, geom: int) -> float | None:
    """The smallest :func:`stick_margin_rad` of the elliptic contacts of ``geom`` in the last ``mj_step``
    (None when it had none in the solver). Uses the step's ``efc_*`` arrays and ``qacc``: read it before the
    next ``mj_forward``."""
    n = d.ncon
    if n == 0:
        return None
    con = d.contact
    adr, dims, geoms = con.efc_address.tolist(), con.dim.tolist(), con.geom.tolist()
    best, jar, efc_type = None, None, None
    for c in range(n):
        a, dim = adr[c], dims[c]
        if a < 0 or dim < 2 or geom not in geoms[c]:
            continue
        if efc_type is None:
            efc_type = d.efc_type
        if efc_type[a] != _ELLIPTIC:
            continue
        if jar is None:
            jar = np.empty(d.nefc)
            mujoco.mj_mulJacVec(m, d, jar, d.qacc)
            jar -= d.efc_aref
        g = stick_margin_rad(jar[a:a + dim], float(con.mu[c]), con.friction[c, :dim - 1])
        best = g if best is None or g < best else best
    return best
