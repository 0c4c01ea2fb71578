"""Test-wide settings."""

import os

# MuJoCo picks its OpenGL backend at import: render off-screen through EGL (Mesa's
# software renderer on a machine without a GPU) unless the caller chose otherwise.
os.environ.setdefault("MUJOCO_GL", "egl")


import numpy as np  # noqa: E402
import pytest  # noqa: E402


class _ExactMujocoImpulses:
    """Reference impulse responses of a MuJoCo walker, for the controller tests.

    ``velocity_change(M, D, rhs)`` solves ``[[M, D'], [D, 0]] [x; lam] = [rhs; 0]``: with
    ``rhs = J' rho`` it is the exact velocity change of an impulse ``rho`` with the
    constraints ``D`` held; with ``rhs = M qvel-`` the velocity after a plastic impact.
    """

    @staticmethod
    def mass_matrix(wm, data) -> np.ndarray:
        import mujoco

        M = np.zeros((wm.model.nv, wm.model.nv))
        mujoco.mj_fullM(wm.model, data, M)
        return M

    @staticmethod
    def point_jacobian(wm, data, body: int, point: np.ndarray) -> np.ndarray:
        """Translational Jacobian (2, nv) in (x, z) of a world point fixed to ``body``."""
        import mujoco

        jp = np.zeros((3, wm.model.nv))
        mujoco.mj_jac(wm.model, data, jp, None, np.asarray(point, dtype=float), body)
        return jp[[0, 2]]

    @staticmethod
    def lock_jacobian(wm, legs=("right", "left")) -> np.ndarray:
        """Rows (4, nv): one unit row per knee and ankle dof of ``legs``."""
        rows = []
        for joint in ("knee_v", "ankle_v"):
            for leg in legs:
                r = np.zeros(wm.model.nv)
                r[getattr(wm.ids[leg], joint)] = 1.0
                rows.append(r)
        return np.array(rows)

    @staticmethod
    def velocity_change(M: np.ndarray, D: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nv, nc = M.shape[0], D.shape[0]
        A = np.zeros((nv + nc, nv + nc))
        A[:nv, :nv] = M
        A[:nv, nv:] = D.T
        A[nv:, :nv] = D
        sol = np.linalg.solve(A, np.concatenate([rhs, np.zeros(nc)]))
        return sol[:nv], sol[nv:]


@pytest.fixture(scope="session")
def mj_exact() -> _ExactMujocoImpulses:
    """Exact (linear-algebra) impulse references for MuJoCo walker states."""
    return _ExactMujocoImpulses()
