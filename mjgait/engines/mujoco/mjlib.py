"""MuJoCo's C functions for the compiled loops, by symbol from the ``libmujoco`` that the ``mujoco`` package ships.

Loading the library here (once, at import) lets numba resolve the symbols when it compiles a
function that calls them; declaring them by symbol (not as ctypes pointers) keeps that compiled
code cacheable on disk. Pointers travel as integers (``MjModel._address``, ``ndarray.ctypes.data``).
"""

from __future__ import annotations

import glob
import os

import llvmlite.binding as llvm
import mujoco
from numba import types

__all__ = ["library_path", "mj_step", "mj_getState", "mj_kinematics", "mj_comPos", "mj_applyFT", "mj_jac",
           "mj_contactForce"]


def library_path() -> str:
    """The MuJoCo shared library of the ``mujoco`` package (the one its bindings use)."""
    here = os.path.dirname(mujoco.__file__)
    for pat in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        hits = sorted(glob.glob(os.path.join(here, pat)))
        if hits:
            return hits[0]
    raise ImportError(f"no MuJoCo shared library next to {mujoco.__file__}")


llvm.load_library_permanently(library_path())

_p, _v, _i = types.intp, types.void, types.int32
mj_step = types.ExternalFunction("mj_step", _v(_p, _p))
mj_getState = types.ExternalFunction("mj_getState", _v(_p, _p, _p, _i))
mj_kinematics = types.ExternalFunction("mj_kinematics", _v(_p, _p))
mj_comPos = types.ExternalFunction("mj_comPos", _v(_p, _p))
#: (m, d, force[3], torque[3], point[3], body, qfrc_target)
mj_applyFT = types.ExternalFunction("mj_applyFT", _v(_p, _p, _p, _p, _p, _i, _p))
#: (m, d, jacp, jacr (0: none), point[3], body)
mj_jac = types.ExternalFunction("mj_jac", _v(_p, _p, _p, _p, _p, _i))
#: (m, d, contact id, result[6])
mj_contactForce = types.ExternalFunction("mj_contactForce", _v(_p, _p, _i, _p))
