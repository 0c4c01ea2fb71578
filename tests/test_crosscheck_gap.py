"""The low push-off disagreement of the cross-check (renders/crosscheck.md) is the
fixed point's amplification of a one-step error that barely depends on the push-off."""

import numpy as np
import pytest

from mjgait.engines.registry import resolve_engine
from mjgait.gait.continuation import find_gait
from mjgait.walker.params import WalkerParams


@pytest.fixture(scope="module")
def errors():
    out = {}
    for P in (15.5, 40.0):
        p = WalkerParams(pushoff_Ns=P)
        ga = find_gait(p, engine="analytic")
        gm = find_gait(p, engine="mujoco")
        d = resolve_engine("mujoco").step(ga.fixed_point, p, record=False).v_end - ga.fixed_point
        out[P] = (ga, d, gm.fixed_point - ga.fixed_point)
    return out


def test_one_step_error_is_about_the_same_at_low_and_high_pushoff(errors):
    # measured 6.4e-4 (15.5 N s) and 5.1e-4 (40 N s): within a factor 1.5 of each other
    n15, n40 = (np.linalg.norm(errors[P][1]) for P in (15.5, 40.0))
    assert 1 / 1.5 < n15 / n40 < 1.5


@pytest.mark.parametrize("P", [15.5, 40.0])
def test_fixed_point_shift_is_the_amplified_one_step_error(errors, P):
    # first order: shift = (I - J)^-1 d; measured within 1.5 % (15.5 N s) and 0.1 % (40 N s),
    # the rest second order in d; 5 % leaves a margin and still fails on another cause
    ga, d, shift = errors[P]
    pred = np.linalg.solve(np.eye(3) - ga.jacobian, d)
    assert np.linalg.norm(shift - pred) < 0.05 * np.linalg.norm(shift)


def test_amplification_grows_with_the_largest_floquet_multiplier(errors):
    # 1/(1 - 0.84) = 6.3 at 15.5 N s against 1/(1 - 0.26) = 1.35 at 40 N s: the shift is
    # 11.7 times larger (measured) while the one-step error is only 1.26 times larger
    s15, s40 = (np.linalg.norm(errors[P][2]) for P in (15.5, 40.0))
    assert s15 > 5 * s40
