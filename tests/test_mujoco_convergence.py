"""MuJoCo converges to the exact model as the timestep shrinks (engines/mujoco/convergence.py).

Before the contact settings of models/walker.xml were changed (impratio 100, no contact stiffness in the
heel-strike collision, the 0.1 mm toe sphere), ΔKFS at 15.5 N s was off by -0.091/-0.062/-0.056° at dt
1e-4/5e-5/2.5e-5 s: about -0.05° stayed as dt -> 0. Now the difference is first order in dt
(docs/model.md, "MuJoCo's soft constraints")."""

import math

import pytest

from mjgait.engines.mujoco.convergence import dt_convergence, extrapolated_residual
from mjgait.walker.params import WalkerParams


def test_extrapolation_is_first_order_richardson():
    rows = [{"dt_s": 2e-4, "x": 3.0 + 2e-4 * 50}, {"dt_s": 1e-4, "x": 3.0 + 1e-4 * 50}, {"dt_s": 4e-4, "x": 99.0}]
    assert extrapolated_residual(rows, "x") == pytest.approx(3.0, abs=1e-12)  # uses the two smallest
    with pytest.raises(ValueError):
        extrapolated_residual(rows[:1], "x")


@pytest.mark.slow
def test_low_pushoff_residual_vanishes_as_dt_goes_to_zero():
    # 15.5 N s: the fixed point amplifies a one-step error 6.3 times (1/(1 - 0.84)), the hardest point.
    # Measured: ΔKFS -0.0422° (dt 5e-5) and -0.0228° (2.5e-5), extrapolated -0.003°; the former model
    # gave -0.0623° and -0.0561°, extrapolated -0.050°. 0.01° lies between the two, 3 times the new
    # value and a fifth of the old one.
    rows = dt_convergence(WalkerParams(pushoff_Ns=15.5), (5e-5, 2.5e-5))
    assert all(r["status"] == "ok" for r in rows)
    a, b = rows
    # first order: halving dt halves the difference (within 30 %, the second-order rest); the former
    # model's ratio was 0.90
    assert 0.35 < b["delta_kfs_diff_deg"] / a["delta_kfs_diff_deg"] < 0.65
    assert abs(extrapolated_residual(rows)) < 0.01
    assert b["step_error"] < a["step_error"] and not math.isnan(b["fixed_point_diff"])
