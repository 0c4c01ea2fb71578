"""Walks (mjgait.gait.walk, mjgait walk): N steps from the periodic gait, with floor contact,
floor steps and a push-off with duration (issue 13)."""

import json

import mujoco
import numpy as np
import pytest

from mjgait import WalkerParams, find_gait
from mjgait.gait.walk import walk, walk_json
from mjgait.walker.results import Status

#: cross-engine tolerances of the whole-region check (issue 13)
TOL = {"delta_kfs_deg": 0.05, "peak_knee_flexion_deg": 0.05, "foot_clearance_mm": 0.05}
SPEED_REL = 2e-3


@pytest.fixture(scope="module")
def gaits():
    p = WalkerParams()
    return {"analytic": find_gait(p, engine="analytic"), "mujoco": find_gait(p, engine="mujoco")}


@pytest.mark.parametrize("engine,steps,tol", [("analytic", 6, 1e-9), ("mujoco", 3, 1e-7)])
def test_unperturbed_walk_reproduces_the_periodic_gait(gaits, engine, steps, tol):
    w = walk(WalkerParams(), engine=engine, steps=steps, gait=gaits[engine])
    assert w.steps_completed == steps and not w.fell and w.status == Status.OK
    assert w.section_deviation() < tol
    assert w.delta_kfs_deviation_deg() < 1e-5
    obj = walk_json(w)
    assert obj["steps_completed"] == steps and obj["fell"] is False and obj["swing_floor_contacts"] == []
    assert set(obj["steps"][0]) >= {"speed_m_s", "delta_kfs_deg", "foot_clearance_mm", "energy_J"}
    json.dumps(obj)


@pytest.mark.parametrize("engine", ["analytic", "mujoco"])
def test_floor_step_zero_is_no_step(gaits, engine):
    a = walk(WalkerParams(), engine=engine, steps=2, gait=gaits[engine])
    b = walk(WalkerParams(), engine=engine, steps=2, gait=gaits[engine], floor_step_m=0.0)
    for ra, rb in zip(a.steps, b.steps, strict=True):
        np.testing.assert_array_equal(ra.v_end, rb.v_end)


def test_floor_contact_changes_nothing_for_the_upright_gait(gaits):
    g = gaits["mujoco"]
    assert g.measures["foot_clearance_mm"] > 1.0  # +2.4 mm: no swing contact expected
    a = walk(WalkerParams(), engine="mujoco", steps=2, gait=g)
    b = walk(WalkerParams(), engine="mujoco", steps=2, gait=g, floor_contact=True)
    assert b.steps_completed == 2 and b.contacts == []
    for ra, rb in zip(a.steps, b.steps, strict=True):
        np.testing.assert_array_equal(ra.v_end, rb.v_end)


def test_crouched_gait_with_negative_clearance_trips_or_touches():
    p = WalkerParams(crouch_deg=22.5)
    g = find_gait(p, engine="mujoco")
    assert g.measures["foot_clearance_mm"] < 0.0
    w = walk(p, engine="mujoco", steps=3, gait=g, floor_contact=True)
    assert w.contacts, "a swing foot below the floor must touch it"
    assert w.fell or w.contacts
    c = w.contacts[0]
    assert c["impulse_Ns"] > 0.0 and 50.0 < c["pct_cycle"] < 100.0


def test_step_down_survived_and_engines_agree(gaits):
    p = WalkerParams()
    h = 0.004
    wa = walk(p, engine="analytic", steps=20, gait=gaits["analytic"], floor_step_m=h)
    wm = walk(p, engine="mujoco", steps=4, gait=gaits["mujoco"], floor_step_m=h)
    assert wa.steps_completed == 20 and wm.steps_completed == 4
    # the step down changes the gait: the first step after it is faster
    assert wa.measures[1]["speed_m_s"] > gaits["analytic"].measures["speed_m_s"] * 1.02
    for i in (0, 1):  # the step onto the lower floor and the first one from it
        ma, mm = wa.measures[i], wm.measures[i]
        for k, tol in TOL.items():
            assert abs(ma[k] - mm[k]) < tol, (i, k, ma[k], mm[k])
        assert abs(ma["speed_m_s"] / mm["speed_m_s"] - 1.0) < SPEED_REL
    # and the analytic walk returns to the periodic gait
    assert float(np.max(np.abs(wa.steps[-1].v_end - gaits["analytic"].fixed_point))) < 1e-3


def test_analytic_refuses_mujoco_only_options():
    with pytest.raises(ValueError, match="mujoco"):
        walk(WalkerParams(), engine="analytic", floor_contact=True)
    with pytest.raises(ValueError, match="mujoco"):
        walk(WalkerParams(), engine="analytic", pushoff_duration_s=0.05)


def test_pushoff_duration_zero_is_the_impulse(gaits):
    from mjgait.engines.registry import resolve_engine

    eng = resolve_engine("mujoco")
    v = gaits["mujoco"].fixed_point
    a = eng.step(v, WalkerParams(), record=False)
    b = eng.step(v, WalkerParams(), record=False, pushoff_duration_s=0.0, start_pushoff_s=0.0)
    np.testing.assert_array_equal(a.v_end, b.v_end)
    assert a.energy_J == b.energy_J


@pytest.mark.parametrize("T", [0.05, 0.01234])
def test_pushoff_with_duration_transfers_the_impulse(gaits, T):
    """Momentum: the walker's linear momentum changes by the push-off impulse plus the
    floor's impulse on the feet plus gravity's, over the push-off; the force's time
    integral is P exactly (the last MuJoCo step shortened to the remainder). The balance
    holds to the semi-implicit Euler scheme's first order (the momentum is read with
    the Jacobian of the step's end, the forces act with the one of its start): 1e-4 P."""
    from mjgait.engines.mujoco.perturb import pushoff_with_duration
    from mjgait.engines.registry import resolve_engine

    p = WalkerParams()
    eng = resolve_engine("mujoco")
    qpos, qvel, _ = eng.full_state(gaits["mujoco"].fixed_point, p)
    ctrl = eng.controller(p)
    m, d = ctrl.model, ctrl.data
    mass = float(m.body_mass.sum())

    def momentum():
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        return mass * d.subtree_linvel[0].copy()

    ctrl.reset_to(qpos, qvel, "right")
    p0 = momentum()
    po = pushoff_with_duration(ctrl, "right", p.pushoff_Ns, T, None, None, 0)
    p1 = momentum()
    assert d.time == pytest.approx(T, abs=1e-12)
    np.testing.assert_allclose(np.linalg.norm(po["applied_impulse"]), p.pushoff_Ns, rtol=1e-12)
    gravity = mass * m.opt.gravity * T
    expected = po["applied_impulse"] + po["floor_impulse"] + gravity
    np.testing.assert_allclose(p1 - p0, expected, atol=1e-4 * p.pushoff_Ns)
    # without the push-off the balance would miss by the whole impulse
    assert np.linalg.norm(p1 - p0 - (po["floor_impulse"] + gravity)) > 0.9 * p.pushoff_Ns


def test_walk_cli(tmp_path):
    from mjgait.cli import main

    out = tmp_path / "w.json"
    assert main(["walk", "--engine", "analytic", "--steps", "3", "--floor-step-mm", "3", "--json", str(out)]) == 0
    obj = json.loads(out.read_text())
    assert obj["steps_completed"] == 3 and obj["fell"] is False and len(obj["steps"]) == 3
    assert obj["options"]["floor_step_mm"] == pytest.approx(3.0)
    assert main(["walk", "--engine", "analytic", "--floor-contact"]) == 2
    assert main(["walk", "--steps", "0"]) == 2
