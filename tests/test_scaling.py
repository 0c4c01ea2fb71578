"""Body size: WalkerParams.scaled and the Froude-normalised measures.

Pure geometric scaling (lengths x s_L, masses x s_M, inertias x s_M s_L^2) at fixed gravity with
the push-off scaled as M sqrt(gL) is a dynamic similarity (time x sqrt(s_L)): every angle,
% timing and Froude number of the periodic gait is unchanged. Tolerances: analytic 1e-6 deg and
1e-6 % (Newton solves the fixed point to 1e-11; PKFS and knee strike are event states, exact),
1e-8 relative on the Froude numbers; MuJoCo 0.05 deg, 0.05 % and 0.2 % (its timestep, 1e-4 s, is
not scaled, so its first-order error, ~0.004 deg and ~0.03 % at these gaits, differs between the
two bodies) - the cross-engine limits.
"""

import math

import pytest

from mjgait.gait.continuation import find_gait
from mjgait.walker.params import LEG_PER_HEIGHT, ParamError, WalkerParams

CHILD = dict(height_m=1.28, mass_kg=26.0)  # an 8-year-old


def test_scaled_body():
    p = WalkerParams(crouch_deg=10.0)
    c = p.scaled(**CHILD)
    assert p.height_m == pytest.approx(p.leg_length_m / LEG_PER_HEIGHT)
    assert c.height_m == pytest.approx(1.28) and c.total_mass_kg == pytest.approx(26.0)
    sl, sm = 1.28 / p.height_m, 26.0 / p.total_mass_kg
    assert c.thigh_inertia_kgm2 == pytest.approx(p.thigh_inertia_kgm2 * sm * sl**2)
    assert c.pushoff_Ns == pytest.approx(p.pushoff_Ns * sm * math.sqrt(sl))
    assert c.crouch_deg == 10.0 and c.gravity_m_s2 == p.gravity_m_s2
    assert p.scaled(**CHILD, dynamic=False).pushoff_Ns == p.pushoff_Ns
    with pytest.raises(ParamError):
        p.scaled(height_m=0.0, mass_kg=26.0)


ANGLES = ("delta_kfs_deg", "peak_knee_flexion_deg")
PCTS = ("peak_knee_flexion_pct", "knee_strike_pct")
FROUDE = ("speed_froude", "step_length_per_leg")


@pytest.mark.parametrize("engine,tol_deg,tol_pct,rel", [("analytic", 1e-6, 1e-6, 1e-8),
                                                       pytest.param("mujoco", 0.05, 0.05, 2e-3,
                                                                    marks=pytest.mark.slow)])
def test_dynamic_similarity(engine, tol_deg, tol_pct, rel):
    p = WalkerParams(crouch_deg=10.0, knee_pulse_Nm=0.5, knee_pulse_end_pct=30.0)
    a = find_gait(p, engine=engine)
    b = find_gait(p.scaled(**CHILD), engine=engine)
    assert a.periodic and b.periodic, (a.reason, b.reason)
    for k in ANGLES:
        assert b.measures[k] == pytest.approx(a.measures[k], abs=tol_deg), k
    for k in PCTS:
        assert b.measures[k] == pytest.approx(a.measures[k], abs=tol_pct), k
    for k in FROUDE:
        assert b.measures[k] == pytest.approx(a.measures[k], rel=rel), k
    # and dimensional ones do change (the test is not vacuous)
    assert b.measures["speed_m_s"] < 0.9 * a.measures["speed_m_s"]
