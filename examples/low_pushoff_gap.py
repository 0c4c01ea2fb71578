"""Why the engines' fixed points drift apart at low push-off (renders/crosscheck.md).

For each push-off: the analytic fixed point v* and its Jacobian J; the MuJoCo step's
one-step error d = S_mujoco(v*) - v* at three MuJoCo time steps; the fixed-point shift
that d predicts to first order, (I - J)^-1 d, against the MuJoCo fixed point's actual
shift; and the gaps in ΔKFS and speed.

    PYTHONPATH=. python examples/low_pushoff_gap.py [P ...]   (default 15.5 24 40 N s)
"""

from __future__ import annotations

import sys

import numpy as np

from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.gait.continuation import find_gait
from mjgait.walker.params import WalkerParams


def main(pushoffs: list[float]) -> None:
    for P in pushoffs:
        p = WalkerParams(pushoff_Ns=P)
        ga = find_gait(p, engine="analytic")
        v, J = ga.fixed_point, ga.jacobian
        lam = max(ga.floquet_abs)
        print(f"P = {P:g} N s: analytic largest |Floquet| {lam:.3f}, 1/(1 - it) = {1 / (1 - lam):.2f}")
        for dt in (1e-4, 5e-5, 2.5e-5):
            eng = MujocoEngine(timestep_s=dt)
            d = eng.step(v, p, record=False).v_end - v
            pred = np.linalg.solve(np.eye(3) - J, d)
            gm = find_gait(p, engine=eng)
            dv = gm.fixed_point - v
            dk = gm.measures["delta_kfs_deg"] - ga.measures["delta_kfs_deg"]
            ds = gm.measures["speed_m_s"] / ga.measures["speed_m_s"] - 1.0
            print(f"  dt {dt:.1e} s: |d| {np.linalg.norm(d):.2e}, |(I-J)^-1 d| {np.linalg.norm(pred):.2e}, "
                  f"|actual shift| {np.linalg.norm(dv):.2e}; ΔKFS {dk:+.4f} deg, speed {ds:+.3%}")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [15.5, 24.0, 40.0])
