"""A degenerate limit: the double-support transition of Kuo's simplest walking model.

With the leg masses vanishing and the foot radius going to zero, the walker becomes
a point mass M on massless rigid legs with point feet. For that model the
step-to-step transition is known in closed form (Kuo 2002, "Energetics of actively
powered locomotion using the simplest walking model"): with the legs at +-alpha from
the vertical, a pre-transition speed v- perpendicular to the trailing leg, and a
push-off impulse P along the trailing leg, the speed after the heel collision is

    v+ = v- cos(2 alpha) + (P / M) sin(2 alpha),

perpendicular to the leading leg; push-off adds P^2 / (2 M). The walker's impulse
maps (eqs. 28 and 31) must reproduce it. Tolerance 1e-6 relative: the residual leg
masses (1e-7 kg against 70 kg) and the 1e-9 m foot perturb it at the 1e-9 level
(a 1e-6 m foot already moves it by 1e-6, the foot's lever arm over the leg length).
"""

import math

import numpy as np
import pytest

from mjgait.engines.analytic.dynamics import CONTACT_ARC
from mjgait.engines.analytic.engine import double_support
from mjgait.walker.params import WalkerParams

TINY_KG = 1e-7  # leg segment masses
TINY_M = 1e-9  # foot radius and arc offsets


@pytest.mark.parametrize("alpha,v_minus,P", [(0.25, 1.2, 20.0), (0.35, 0.8, 45.0), (0.15, 1.5, 5.0)])
def test_point_mass_transition_matches_kuo(alpha, v_minus, P):
    M = 70.0
    p = WalkerParams(
        upper_body_mass_kg=M, pushoff_Ns=P,
        thigh_mass_kg=TINY_KG, thigh_inertia_kgm2=0.0, shank_mass_kg=TINY_KG, shank_inertia_kgm2=0.0,
        foot_mass_kg=TINY_KG, foot_inertia_kgm2=0.0, foot_length_m=0.0, foot_com_down_m=0.0,
        foot_com_forward_m=0.0, foot_radius_m=TINY_M, foot_centre_forward_m=0.0, foot_centre_up_m=TINY_M,
        toe_forward_m=0.5 * TINY_M, heel_back_m=0.5 * TINY_M,
    )
    L = p.thigh_length_m + p.shank_length_m
    Q = np.array([0.0, L * math.cos(alpha) + TINY_M, -alpha, -alpha, alpha, alpha])
    # hip moving perpendicular to the trailing leg (forward and down); the trailing
    # leg turns about its foot, which is at rest; the leading leg turns with it
    omega = -v_minus / L
    Qd = np.array([v_minus * math.cos(alpha), -v_minus * math.sin(alpha), omega, omega, omega, omega])
    tr = double_support(Q, Qd, p, CONTACT_ARC)
    v_plus = v_minus * math.cos(2 * alpha) + P / M * math.sin(2 * alpha)
    expected = v_plus * np.array([math.cos(alpha), math.sin(alpha)])  # perpendicular to the leading leg
    np.testing.assert_allclose(tr.qd_after_heel_strike[:2], expected, rtol=1e-6, atol=1e-12)
    assert tr.pushoff_J == pytest.approx(P**2 / (2 * M), rel=1e-6)
    v1 = np.hypot(v_minus, P / M)
    assert tr.heel_strike_loss_J == pytest.approx(0.5 * M * (v1**2 - v_plus**2), rel=1e-6)
