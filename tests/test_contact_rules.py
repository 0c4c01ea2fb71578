"""The unilateral constraints' rules (mjgait.engines.contact_rules) and the swing knee's stop rule
(``WalkerParams.knee_stop``) in both engines.

The walker: the paper's at 28 deg crouch and 40 N s, whose swing knee stays locked from toe-off
(its free flexion acceleration there is < 0), with a knee pulse over 0-30 % of the reference swing
time drawn at random (seeded). A flexion pulse makes the stop's reaction fall through 0 (it would
have to pull), an extension pulse presses the knee into the stop.

Tolerances: a pushing stop changes nothing, so the unilateral step is the locked one bit for bit
(the release guard is watched but never crosses; it does not change the integrator's steps). The
MuJoCo release is read from the equality's force after each step (dt 1e-4 s), and that force is the
one at the start of the step: the release comes up to 2 steps after the analytic, exact one, and the
step's end state within 2e-3 (rad, rad/s) of the analytic one (the engines' fixed points agree to
about 1e-4 in the interior; the release's step-time offset adds about 1e-3 here).
"""

from __future__ import annotations

import numpy as np
import pytest

from mjgait.cli.run import main as run_main
from mjgait.engines import contact_rules as cr
from mjgait.engines.registry import engine_capabilities, get_engine
from mjgait.gait.continuation import find_gait
from mjgait.walker.params import ParamError, WalkerParams

CROUCH, PUSHOFF = 28.0, 40.0
SEED = 20261217


@pytest.fixture(scope="module")
def locked_gait():
    g = find_gait(WalkerParams(crouch_deg=CROUCH, pushoff_Ns=PUSHOFF), engine="analytic")
    assert g.periodic and g.fixed_point is not None
    return g


def _params(amp: float, rule: str) -> WalkerParams:
    return WalkerParams(crouch_deg=CROUCH, pushoff_Ns=PUSHOFF, knee_pulse_Nm=amp, knee_pulse_start_pct=0.0,
                        knee_pulse_end_pct=30.0, knee_stop=rule)


def _events(res) -> list[str]:
    return [e for e, _ in res.events]


def _release_time(res) -> float:
    return next(t for e, t in res.events if e == "knee_release")


def test_the_rules_alone():
    rng = np.random.default_rng(SEED)
    for x in rng.uniform(-10.0, 10.0, 50):
        assert cr.knee_stop_holds(x) == (x >= 0.0)
        assert cr.knee_stop_releases(cr.UNILATERAL, x) == (x < 0.0)
        assert not cr.knee_stop_releases(cr.LOCK, x)  # the paper's lock never releases
    assert cr.knee_stop_holds(0.0)  # a zero reaction still holds: the stop lets go once it would pull
    assert cr.KNEE_STOP_RULES == WalkerParams.__dataclass_fields__["knee_stop"].metadata["choices"]
    assert WalkerParams().knee_stop == cr.LOCK


def test_a_collision_where_approach_and_impulse_disagree():
    ok, _ = cr.collision_admissible(0.3, 12.0)
    assert ok
    ok, why = cr.collision_admissible(0.3, -0.5)  # approaching, but a sticking impact would pull
    assert not ok and "no admissible impulse" in why
    ok, why = cr.collision_admissible(-0.01, 5.0)  # moving up: no collision is the admissible state
    assert not ok and "no collision" in why


def test_analytic_pulling_stop_releases_pushing_stop_holds(locked_gait):
    eng, v = get_engine("analytic"), locked_gait.fixed_point
    rng = np.random.default_rng(SEED)
    base = eng.step(v, _params(0.0, "lock"))
    assert _events(base)[0] == "knee_strike" and "knee_release" not in _events(base)  # locked from toe-off
    for amp in rng.uniform(0.5, 10.0, 3):  # flexion pulses: the reaction would pull
        lock, uni = eng.step(v, _params(amp, "lock")), eng.step(v, _params(amp, "unilateral"))
        assert "knee_release" not in _events(lock)
        assert uni.status == "ok" and "knee_release" in _events(uni), amp
        t_rel = _release_time(uni)
        assert 0.0 < t_rel < 0.3 * 0.97  # inside the pulse
        assert _events(uni).count("knee_strike") == 2  # locked from toe-off, released, struck again
        assert np.max(np.abs(uni.v_end - lock.v_end)) > 1e-2  # the knee flexed: another step
    for amp in rng.uniform(-10.0, -0.5, 3):  # extension pulses: the stop pushes and holds
        lock, uni = eng.step(v, _params(amp, "lock")), eng.step(v, _params(amp, "unilateral"))
        assert "knee_release" not in _events(uni)
        assert np.array_equal(uni.v_end, lock.v_end)


def test_the_release_is_where_the_reaction_changes_sign(locked_gait):
    """The analytic release instant: just before it the locked knee's reaction pushes, just after it
    would pull (the multiplier of the knee lock, in the lock rule's trajectory, which is the same up to there)."""
    from mjgait.engines.analytic.dynamics import CONTACT_ARC, compiled_model
    from mjgait.engines.analytic.integrate import phase_rhs
    from mjgait.walker.geometry import S1, model_arrays, point_pos

    eng, v = get_engine("analytic"), locked_gait.fixed_point
    p = _params(3.0, "unilateral")
    t_rel = _release_time(eng.step(v, p))
    rec = eng.step(v, _params(3.0, "lock"), record=True)
    m = model_arrays(p)
    model = compiled_model(m)
    K0 = float(point_pos(rec.q[0], *m.point("centre", 0))[0] + p.foot_radius_m * rec.q[0][S1])
    model.clock[1] = 0.0  # the pulse's window (0-30 %) holds every time looked at
    signs = []
    for k in range(len(rec.t)):
        if rec.t[k] > 2.0 * t_rel:
            break
        y = np.concatenate([rec.q[k], rec.qd[k], [rec.t[k], 0.0, 0.0, 0.0]])
        signs.append((rec.t[k], phase_rhs(y, model, CONTACT_ARC, True, K0)[1][2]))
    before = [lam for t, lam in signs if t < t_rel - 1e-4]
    after = [lam for t, lam in signs if t > t_rel + 1e-4]
    assert before and after
    assert all(lam > 0.0 for lam in before) and all(lam < 0.0 for lam in after)


def test_mujoco_release_agrees_with_the_analytic_one(locked_gait):
    v = locked_gait.fixed_point
    ana, mj = get_engine("analytic"), get_engine("mujoco")
    rng = np.random.default_rng(SEED + 1)
    amp = float(rng.uniform(1.0, 6.0))
    ra, rm = ana.step(v, _params(amp, "unilateral")), mj.step(v, _params(amp, "unilateral"))
    assert rm.status == "ok" and "knee_release" in _events(rm)
    dt = 1e-4
    assert 0.0 <= _release_time(rm) - _release_time(ra) <= 2.0 * dt + 1e-9
    assert np.max(np.abs(rm.v_end - ra.v_end)) < 2e-3
    push = float(rng.uniform(-6.0, -1.0))  # pushing: MuJoCo holds too
    assert "knee_release" not in _events(mj.step(v, _params(push, "unilateral")))


def test_bad_rule_is_one_line(capsys):
    with pytest.raises(ParamError, match="unknown knee_stop 'hinge'"):
        WalkerParams(knee_stop="hinge")
    with pytest.raises(ParamError, match="not available in"):
        cr.check_knee_stop("unilateral", frozenset({"lock"}), "a test engine")
    for name in ("analytic", "mujoco"):
        assert engine_capabilities(name).knee_stop_rules == frozenset(cr.KNEE_STOP_RULES)
    rc = run_main(["--knee-stop", "hinge"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and "knee_stop" in err[0]


def test_study_files_take_the_rule_and_swing_studies_refuse_it(tmp_path, capsys):
    from mjgait.cli.sweep import main as sweep_main
    from mjgait.studies.machinery.files import SWEEPS_DIR, load_study

    st = load_study(SWEEPS_DIR / "knee_torque_needed_unilateral.toml")
    assert st.base["knee_stop"] == "unilateral"
    swing = (SWEEPS_DIR / "swing_fixed_hip.toml").read_text()
    for bad, what in (('knee_stop = "unilateral"', "swing study"), ("knee_stop = 3", "must be one of")):
        text = swing.replace("[base]", f"[base]\n{bad}") if "[base]" in swing else swing + f"\n[base]\n{bad}\n"
        f = tmp_path / "bad.toml"
        f.write_text(text)
        rc = sweep_main([str(f), "--out", str(tmp_path / "o"), "--no-progress"])
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert rc == 2 and len(err) == 1 and what in err[0], err


@pytest.mark.slow  # the continuation to 88 N s and 15 deg, then three MuJoCo steps
def test_mujoco_stance_foot_on_its_toe_holds_while_the_sphere_carries_it():
    """88 N s, 15 deg crouch: the stance foot pivots about 0.46 rad past its toe before heel strike, where
    the analytic normal force is still hundreds of N. The arc's toe end is then r (1 - cos phi) = 0.10 mm
    above the floor (r = 1 mm), over the 0.1 mm lift tolerance; the toe sphere itself stays on the floor
    (its penetration is < 1e-6 m), so the lift check on the sphere passes and the one on the toe end fails."""
    from mjgait.engines.mujoco.controller import ControllerOptions
    from mjgait.engines.mujoco.engine import MujocoEngine

    p = WalkerParams(crouch_deg=15.0, pushoff_Ns=88.0)
    g = find_gait(p, engine="analytic")
    ra = get_engine("analytic").step(g.fixed_point, p)
    assert ra.status == "ok" and ra.margins["stance_normal_force_N"] > 100.0
    assert ra.margins["stance_foot_past_toe_rad"] > 0.45
    rm = get_engine("mujoco").step(g.fixed_point, p)
    assert rm.status == "ok", rm.reason
    assert rm.margins["stance_foot_lift_margin_m"] > 0.9e-4  # the sphere within 0.01 mm of the floor
    former = MujocoEngine(ControllerOptions(toe_lift_at_sphere=False), threads=1).step(g.fixed_point, p)
    assert former.status == "stance_foot_lift"


def test_heel_strike_of_a_rising_point_by_each_rule():
    """0 deg crouch, 26.5 mm down: in the walk's second step the leading point rises (about 1 mm/s) after the
    push-off while the sticking collision's normal impulse pushes (about +33 N s). The default rule admits that
    heel strike (the impulse alone); the unilateral rule refuses it, as MuJoCo always does."""
    from mjgait.gait.walking import walk

    with pytest.raises(ParamError, match="unknown heel_strike"):
        WalkerParams(heel_strike="sticky")
    p = WalkerParams(crouch_deg=0.0, pushoff_Ns=PUSHOFF)
    g = find_gait(p, engine="analytic")
    old = walk(p, engine="analytic", steps=3, gait=g, floor_step_m=0.0265)
    assert not old.fell and old.steps[1].margins["heel_normal_impulse_Ns"] > 0.0
    new = walk(p.replace(heel_strike="unilateral"), engine="analytic", steps=3, gait=g, floor_step_m=0.0265)
    assert new.steps_completed == 1 and new.status == "heel_impulse_tensile", new.reason
    assert "does not approach" in new.reason


def test_a_study_with_a_rule_resumes_from_its_journal():
    """A point record of a study with knee_stop in [base] passes the journal's check (a resume keeps it);
    an unknown rule's name does not."""
    import json

    from mjgait.studies.machinery.journal import record_problem

    rec = json.loads('{"key": "grid|crouch_deg=0.0", "status": "ok", "reason": ""}')
    good = {"meta": {"role": "grid", "branch": "b"}, "params": {"crouch_deg": 0.0, "knee_stop": "unilateral"}}
    bad = {"meta": {"role": "grid", "branch": "b"}, "params": {"crouch_deg": 0.0, "knee_stop": "hinge"}}
    assert "params" not in (record_problem({**rec, **good}) or "")
    assert "params" in (record_problem({**rec, **bad}) or "")
