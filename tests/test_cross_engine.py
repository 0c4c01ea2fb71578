"""MuJoCo against the analytic reference at periodic gaits, with the foundation issue's limits.

Limits (why they are what they are): 1 % on speed, step length and frequency, 1 deg
on dKFS and peak knee flexion, 1 mm on clearance, 5 % on each energy, 1 deg RMS on
the thigh, shank and knee angles over the cycle, and both gaits stable. MuJoCo's
remaining error is first order in its time step (semi-implicit Euler at 1e-4 s);
measured at these points it is ~0.03 % on speed, ~0.004 deg on dKFS, ~0.004 mm on
clearance, <= 0.4 % on the energies and ~0.01 deg RMS on the angles, so the limits
leave room while still catching a wrong lock, contact or impulse (each of which
moves these by degrees or tens of percent).
"""

import numpy as np
import pytest
from engine_limits import assert_measures_agree

from mjgait.gait.continuation import find_gait
from mjgait.gait.measures import cycle_angles
from mjgait.walker.params import WalkerParams


@pytest.mark.slow
@pytest.mark.parametrize("kw", [{"crouch_deg": 10.0}, {"crouch_deg": 22.5}, {"hip_k_Nm_per_rad": 3.0}],
                         ids=["crouch10", "crouch22.5", "hip_k3"])
def test_mujoco_gait_agrees_with_analytic(kw):
    p = WalkerParams(**kw)
    an = find_gait(p, engine="analytic")
    mj = find_gait(p, engine="mujoco")
    assert an.periodic and an.stable, an.reason
    assert mj.periodic and mj.stable, mj.reason
    assert_measures_agree(an.measures, mj.measures, knee_keys=("delta_kfs_deg", "peak_knee_flexion_deg"),
                          energy_rel=5e-2)
    ca, cm = cycle_angles(an.step), cycle_angles(mj.step)
    for k in ("thigh_deg", "shank_deg", "knee_deg"):
        assert float(np.sqrt(np.mean((ca[k] - cm[k]) ** 2))) <= 1.0, k
