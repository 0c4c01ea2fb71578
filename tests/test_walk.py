"""Walks (mjgait.gait.walking, mjgait walk): N steps from the periodic gait, with floor contact,
floor steps and a push-off with duration."""

import json

import numpy as np
import pytest

from mjgait import WalkerParams, find_gait
from mjgait.gait.walking import walk, walk_json
from mjgait.walker.results import Status

#: cross-engine tolerances of the whole-region check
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
    b = eng.step(v, WalkerParams(), record=False, pushoff_duration_s=0.0)
    np.testing.assert_array_equal(a.v_end, b.v_end)
    assert a.energy_J == b.energy_J
    assert "pushoff_phase" not in b.extra


def _duration_step(gaits, T, momentum=False):
    from mjgait.engines.registry import resolve_engine

    p = WalkerParams()
    eng = resolve_engine("mujoco")
    qpos, qvel, _ = eng.full_state(gaits["mujoco"].fixed_point, p)
    ctrl = eng.controller(p)
    out = ctrl.run_step(qpos, qvel, "right", p.pushoff_Ns, record=False, pushoff_duration_s=T, momentum=momentum)
    assert out.status == "ok", out.reason
    return ctrl, out, out.extra["pushoff_phase"]


@pytest.mark.parametrize("T", [0.05, 0.01234, 0.1])
def test_pushoff_with_duration_transfers_the_impulse(gaits, T):
    """The late-stance force's time integral plus the rest applied at heel strike is P
    exactly; the window ends at the predicted heel strike (the impulsive step's). Momentum:
    from the first forced step to heel strike the walker's linear momentum changes by the
    force's impulse plus the floor's on the feet plus gravity's. It holds to the
    semi-implicit Euler scheme's first order (the momentum is read with the Jacobian of a
    step's end, the forces act with the one of its start): 1e-4 P."""
    ctrl, out, ph = _duration_step(gaits, T, momentum=True)
    P = WalkerParams().pushoff_Ns
    assert ph["delivered_Ns"] + ph["remaining_Ns"] == pytest.approx(P, rel=1e-12)
    assert np.linalg.norm(ph["applied_impulse"]) <= ph["delivered_Ns"] * (1 + 1e-12)
    assert ph["t_start_s"] == pytest.approx(ph["t_predicted_heel_strike_s"] - T, abs=1e-12)
    m = ctrl.model
    mass = float(m.body_mass.sum())
    gravity = mass * m.opt.gravity * (out.t_heel_strike - ph["t_first_s"])
    dp = ph["momentum_end"] - ph["momentum_first"]
    np.testing.assert_allclose(dp, ph["applied_impulse"] + ph["floor_impulse"] + gravity, atol=1e-4 * P)
    # without the force the balance would miss by its whole impulse
    assert np.linalg.norm(dp - (ph["floor_impulse"] + gravity)) > 0.9 * ph["delivered_Ns"]


def test_early_heel_strike_gets_the_rest_impulsively(gaits):
    # at 100 ms (400 N, below the stance foot's load) the floor absorbs the force and heel
    # strike comes 25 us before the prediction: the undelivered 0.01 N s is applied at heel strike
    _, out, ph = _duration_step(gaits, 0.1)
    assert out.t_heel_strike < ph["t_predicted_heel_strike_s"]
    assert ph["remaining_Ns"] > 1e-3
    # the force at a rolling contact point does almost no work (measured 6 mJ of the impulse's 10 J)
    assert ph["work_J"] < 0.01 * out.energy_J["pushoff"] + 0.01


def test_short_pushoff_and_the_soft_stance_contact(gaits):
    """At 40 N s the force (>= 800 N for T <= 50 ms) exceeds the stance foot's load and lifts
    it: at T = 10 ms the floor passes 0.018 N s (< 0.1 % of P, limit 0.1 %). As T -> 0+ the
    soft contact still holds during the first forced step and passes a friction-limited
    impulse (tangential = 10 x normal) that grows as 1/T (0.034 N s at 1 ms, 0.34 at 0.1 ms):
    in MuJoCo T -> 0+ is therefore not T = 0 (measured ratio 9.96 for 0.1/1 ms; 8-12 allowed)."""
    P = WalkerParams().pushoff_Ns
    fl = {T: _duration_step(gaits, T)[2]["floor_impulse"] for T in (1e-4, 1e-3, 1e-2)}
    assert np.linalg.norm(fl[1e-2]) < 1e-3 * P
    assert 8.0 < np.linalg.norm(fl[1e-4]) / np.linalg.norm(fl[1e-3]) < 12.0


def test_walk_cli(tmp_path):
    from mjgait.cli import main

    out = tmp_path / "w.json"
    assert main(["walk", "--engine", "analytic", "--steps", "3", "--floor-step-mm", "3", "--json", str(out)]) == 0
    obj = json.loads(out.read_text())
    assert obj["steps_completed"] == 3 and obj["fell"] is False and len(obj["steps"]) == 3
    assert obj["options"]["floor_step_mm"] == pytest.approx(3.0)
    assert main(["walk", "--engine", "analytic", "--floor-contact"]) == 2
    assert main(["walk", "--steps", "0"]) == 2


def test_late_stance_pushoff_gait_at_crouch_22_5():
    """The pushoff_duration study's finding: at crouch 22.5°, 40 N s over the last 10 ms of
    stance gives a stable periodic gait (measured: largest |Floquet| 0.62, ΔKFS 1.803° against
    4.04° with the impulse, speed 0.7886 m/s). The MuJoCo map is deterministic, so the fixed
    point repeats to the Newton tolerance; 0.01° and 0.1 % leave room for solver paths."""
    from mjgait.gait.continuation import find_gait

    p = WalkerParams(crouch_deg=22.5)
    g = find_gait(p, engine="mujoco", pushoff_duration_s=0.01)
    assert g.periodic and g.stable, g.reason
    assert g.measures["delta_kfs_deg"] == pytest.approx(1.803, abs=0.01)
    assert g.measures["speed_m_s"] == pytest.approx(0.7886, rel=1e-3)


def test_walk_benchmark_runs_the_walk_with_floor_contact(gaits):
    from mjgait.cli.bench import bench_mujoco_walk

    out = bench_mujoco_walk(WalkerParams(), gaits["analytic"], steps=2, repeats=1)
    assert set(out) == {"mujoco_walk_2_s", "mujoco_walk_2_steps_completed"}
    assert out["mujoco_walk_2_steps_completed"] == 2 and out["mujoco_walk_2_s"] > 0.0
