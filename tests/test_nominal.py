"""The nominal gait (crouch 0, push-off 40 N s, no spring) against the paper's published figures.

The published nominal values are acceptance targets for the calibration of the
model (they are not inputs: no parameter is fitted from them in code). The
tolerances are those of the foundation issue: 3 % on speed, step frequency and
step length, 2 deg on dKFS, 5 points of the cycle on the knee strike, 1.5 mm
on clearance, 10 % on push-off energy, 15 % on the collision losses.
"""

import math

import pytest

from mjgait.gait.continuation import find_gait
from mjgait.walker.params import WalkerParams


@pytest.fixture(scope="module")
def m():
    g = find_gait(WalkerParams(), engine="analytic")
    assert g.periodic and g.stable
    return g.measures


@pytest.mark.parametrize("key,target,rel", [
    ("speed_m_s", 0.85, 0.03), ("step_frequency_steps_s", 1.03, 0.03), ("step_length_m", 0.83, 0.03),
])
def test_spatiotemporal(m, key, target, rel):
    assert math.isclose(m[key], target, rel_tol=rel), m[key]


def test_knee(m):
    assert abs(m["delta_kfs_deg"] - 38.0) <= 2.0
    assert abs(m["knee_strike_pct"] - 75.0) <= 5.0
    # PKFS early in swing: about one third of the swing phase (50-100 %)
    assert 55.0 < m["peak_knee_flexion_pct"] < 75.0


def test_clearance(m):
    assert abs(m["foot_clearance_mm"] - 2.2) <= 1.5


@pytest.mark.parametrize("key,target,rel", [
    ("pushoff", 10.2, 0.10), ("knee_strike_loss", 2.5, 0.15), ("heel_strike_loss", 7.7, 0.15),
])
def test_energies(m, key, target, rel):
    assert math.isclose(m["energy_J"][key], target, rel_tol=rel), m["energy_J"][key]
