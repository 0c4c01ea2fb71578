"""Test-wide settings."""

import os

# MuJoCo picks its OpenGL backend at import: render off-screen through EGL (Mesa's
# software renderer on a machine without a GPU) unless the caller chose otherwise.
os.environ.setdefault("MUJOCO_GL", "egl")


from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mjgait.walker.geometry import segment_points  # noqa: E402
from mjgait.walker.params import WalkerParams  # noqa: E402
from mjgait.walker.results import Status, StepResult  # noqa: E402


def make_synthetic_gait(crouch_deg: float = 0.0, *, engine: str = "analytic", n: int = 200,
                   step_time_s: float = 0.97, dkfs_deg: float = 38.0) -> SimpleNamespace:
    """A PeriodicGait-like object with a smooth plausible step (not a solution of the dynamics).

    Stance shank goes from +0.36 to -0.36 rad while its foot rolls on the arc
    (arc centre directly above the contact, contact at x = 0 at the start); the
    swing thigh goes from -0.36 - ... to +0.36 + c with a knee flexion bump of
    ``dkfs_deg`` peaking at one third of swing.
    """
    p = WalkerParams(crouch_deg=crouch_deg)
    c = p.crouch_rad
    t = np.linspace(0.0, step_time_s, n)
    u = t / step_time_s
    s0 = 0.36
    shank_st = s0 - 2 * s0 * u
    thigh_st = shank_st + c
    thigh_sw = -(s0 + c) + 2 * (s0 + c) * (0.5 - 0.5 * np.cos(np.pi * u))
    bump = np.sin(np.pi * np.clip(u / 0.75, 0, 1)) ** 2 * np.exp(-((u - 0.33) / 0.3) ** 2)
    bump /= bump.max()
    knee_sw = c + np.radians(dkfs_deg) * bump
    shank_sw = thigh_sw - knee_sw
    q = np.stack([np.zeros(n), np.zeros(n), thigh_st, shank_st, thigh_sw, shank_sw], axis=1)
    pts = segment_points(q, p)
    # rolling without slip: centre x = R * (s0 - shank), centre y = R
    q[:, 0] = p.foot_radius_m * (s0 - shank_st) - pts["centre_st"][:, 0]
    q[:, 1] = p.foot_radius_m - pts["centre_st"][:, 1]
    qd = np.gradient(q, t, axis=0)
    step_length = float(q[-1, 0] - q[0, 0])
    step = StepResult(engine=engine, params=p, status=Status.OK, reason="", v_start=np.zeros(3),
                      v_end=np.zeros(3), t=t, q=q, qd=qd, step_time_s=step_time_s,
                      step_length_m=step_length, t_knee_strike_s=0.75 * step_time_s)
    knee = np.degrees(knee_sw)
    i = int(np.argmax(knee))
    measures = {
        "speed_m_s": step_length / step_time_s,
        "step_frequency_steps_s": 1.0 / step_time_s,
        "step_length_m": step_length,
        "peak_knee_flexion_deg": float(knee[i]),
        "delta_kfs_deg": float(knee[i] - crouch_deg),
        "peak_knee_flexion_pct": 50.0 + 50.0 * float(u[i]),
        "knee_strike_pct": 87.5,
        "foot_clearance_mm": 2.0,
        "energy_J": {"pushoff": 10.0},
    }
    return SimpleNamespace(step=step, measures=measures, params=p, engine=engine)


@pytest.fixture(scope="session")
def synthetic_gait():
    """The factory :func:`make_synthetic_gait` (call it with the crouch angle and options)."""
    return make_synthetic_gait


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
