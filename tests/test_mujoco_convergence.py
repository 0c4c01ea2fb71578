"""MuJoCo converges to the exact model as the timestep shrinks (engines/mujoco/convergence.py).

With the default contact settings ΔKFS at 15.5 N s is off by -0.091/-0.062/-0.056° at dt
1e-4/5e-5/2.5e-5 s: about -0.05° stays as dt -> 0. With contacts="convergent" (impratio 100, no contact
stiffness in the heel-strike collision, a 0.1 mm toe sphere) the difference is first order in dt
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
    # Measured: ΔKFS -0.0422° (dt 5e-5) and -0.0228° (2.5e-5), extrapolated -0.003°; the default contact
    # settings give -0.0623° and -0.0561°, extrapolated -0.050°. 0.01° lies between the two, 3 times the new
    # value and a fifth of the old one.
    rows = dt_convergence(WalkerParams(pushoff_Ns=15.5), (5e-5, 2.5e-5), contacts="convergent")
    assert all(r["status"] == "ok" for r in rows)
    a, b = rows
    # first order: halving dt halves the difference (within 30 %, the second-order rest); the default
    # settings' ratio is 0.90
    assert 0.35 < b["delta_kfs_diff_deg"] / a["delta_kfs_diff_deg"] < 0.65
    assert abs(extrapolated_residual(rows)) < 0.01
    assert b["step_error"] < a["step_error"] and not math.isnan(b["fixed_point_diff"])


def test_unknown_contact_settings_fail_at_once():
    from mjgait.engines.mujoco.engine import MujocoEngine

    with pytest.raises(ValueError, match="unknown contact settings 'stiff'"):
        MujocoEngine(contacts="stiff")


def test_convergent_model_keeps_the_toe_on_the_arc():
    # the 0.1 mm toe sphere is tangent to the arc's circle from inside at the toe point, as the default
    # 1 mm one is (1e-12 m, float round-off), and only impratio and the toe change
    import mujoco
    import numpy as np

    from mjgait.engines.mujoco.model import build_model

    p = WalkerParams()
    d, c = build_model(p), build_model(p, contacts="convergent")
    g = mujoco.mj_name2id(c, mujoco.mjtObj.mjOBJ_GEOM, "right_toe")
    assert (d.opt.impratio, c.opt.impratio) == (1.0, 100.0)
    assert (d.geom_size[g, 0], c.geom_size[g, 0]) == (1e-3, 1e-4)
    centre = np.array([p.foot_centre_forward_m, 0.0, p.foot_centre_up_m])
    toe = np.array([p.toe_foot_frame[0], 0.0, p.toe_foot_frame[1]])
    r = c.geom_size[g, 0]
    assert np.linalg.norm(c.geom_pos[g] - centre) == pytest.approx(p.foot_radius_m - r, abs=1e-12)
    assert np.linalg.norm(toe - c.geom_pos[g]) == pytest.approx(r, abs=1e-12)
