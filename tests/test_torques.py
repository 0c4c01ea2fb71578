"""Joint torques and the toe-off knee velocity (mjgait.walker.torques, WalkerParams.knee_omega0_rad_s).

Tolerances and why:
* zero torques: bit for bit (the compiled code skips them, the state keeps its 12 entries);
* torque work against an independent quadrature of torque x joint rate over the trajectory
  resampled at 0.2 ms: trapezoid error <= T h^2 max|P''| / 12 ~ 1e-5 J for powers of ~25 W varying
  on ~0.1 s, so 1e-4 J;
* one step's energy balance: the integrator's rtol 1e-10 on energies of ~1e3 J -> 1e-6 J;
* cross-engine: speed 0.2 %, dKFS 0.05 deg, clearance 0.05 mm (MuJoCo's first-order error at
  1e-4 s measured ~0.03 %, ~0.003 deg, ~0.003 mm on these gaits), torque work 1 % (measured 0.02 %).
"""

import math

import numpy as np
import pytest

from mjgait.engines.analytic.dynamics import body_kinetic_energies, compiled_model, potential_energy
from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.gait.continuation import find_gait
from mjgait.walker.geometry import model_arrays
from mjgait.walker.params import ParamError, WalkerParams
from mjgait.walker.section import knee_unlock, section_to_full
from mjgait.walker.torques import WORK_KEYS, joint_torque, joint_torques, torque_breakpoints, torque_table

V_NOM = np.array([0.35808861, -1.45058503, -0.82325462])  # near the nominal fixed point
#: one gait per shape and joint (small enough for the walker to stay on its branch)
SHAPES = {
    "knee_pulse": dict(knee_pulse_Nm=1.0, knee_pulse_start_pct=0.0, knee_pulse_end_pct=30.0),
    "swing_hip_const": dict(swing_hip_const_Nm=2.0, swing_hip_const_start_pct=5.0, swing_hip_const_end_pct=35.0),
    "stance_hip_spring_damper": dict(stance_hip_k_Nm_per_rad=2.0, stance_hip_b_Nms_per_rad=0.5,
                                     knee_k_Nm_per_rad=1.0, knee_neutral_deg=20.0),
}


def _zero_windows():
    # zero amplitudes with windows and neutral angles set: still no torque
    return WalkerParams(knee_pulse_start_pct=10.0, knee_pulse_end_pct=30.0, swing_hip_const_end_pct=40.0,
                        stance_hip_neutral_deg=5.0)


def test_params_validate_windows_and_view():
    with pytest.raises(ParamError, match="knee_pulse_end_pct"):
        WalkerParams(knee_pulse_start_pct=30.0, knee_pulse_end_pct=10.0)
    with pytest.raises(ParamError, match="knee_omega0_rad_s"):
        WalkerParams(knee_omega0_rad_s=-1.0)
    p = WalkerParams(**SHAPES["knee_pulse"])
    jt = joint_torques(p)
    assert jt.knee.pulse_Nm == 1.0 and not jt.zero and joint_torques(_zero_windows()).zero
    assert WalkerParams(**jt.fields()) == p
    assert torque_breakpoints(torque_table(p)) == [pytest.approx(0.3 * p.torque_ref_swing_s)]


def test_joint_torque_shapes():
    p = WalkerParams(knee_const_Nm=2.0, knee_const_start_pct=10.0, knee_const_end_pct=20.0,
                     knee_pulse_Nm=3.0, knee_pulse_start_pct=0.0, knee_pulse_end_pct=50.0,
                     knee_k_Nm_per_rad=4.0, knee_neutral_deg=10.0, knee_b_Nms_per_rad=0.5, torque_ref_swing_s=1.0)
    tab = torque_table(p)
    ang, rate = math.radians(30.0), 2.0
    spring = -4.0 * math.radians(20.0) - 0.5 * 2.0
    assert joint_torque(tab, 0, 0.25, 0.25, ang, rate) == pytest.approx(3.0 + spring)  # pulse peak
    assert joint_torque(tab, 0, 0.15, 0.15, ang, rate) == pytest.approx(2.0 + 3.0 * math.sin(0.3 * math.pi) + spring)
    assert joint_torque(tab, 0, 0.6, 0.6, ang, rate) == pytest.approx(spring)
    assert joint_torque(tab, 1, 0.25, 0.25, ang, rate) == 0.0


@pytest.mark.parametrize("engine", [AnalyticEngine(), MujocoEngine()], ids=["analytic", "mujoco"])
def test_zero_torque_changes_nothing(engine):
    a = engine.step(V_NOM, WalkerParams())
    b = engine.step(V_NOM, _zero_windows())
    assert a.ok and b.ok
    assert np.array_equal(a.v_end, b.v_end) and np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)
    assert a.step_time_s == b.step_time_s
    for k in WORK_KEYS + ("knee_unlock",):
        assert a.energy_J[k] == 0.0 == b.energy_J[k]


def test_zero_torque_skipped_in_compiled_model():
    assert not compiled_model(model_arrays(_zero_windows())).torque_on
    assert compiled_model(model_arrays(WalkerParams(**SHAPES["knee_pulse"]))).torque_on


def _joint_kin(q, qd):
    ang = np.stack([q[:, 4] - q[:, 5], q[:, 4] - q[:, 2], q[:, 2]], axis=1)
    rate = np.stack([qd[:, 4] - qd[:, 5], qd[:, 4] - qd[:, 2], qd[:, 2]], axis=1)
    return ang, rate


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_work_is_the_integral_of_torque_times_rate(shape):
    p = WalkerParams(**SHAPES[shape])
    r = AnalyticEngine(StepOptions(record_dt_s=2e-4)).step(V_NOM, p)
    assert r.ok, r.reason
    tab = torque_table(p)
    ang, rate = _joint_kin(r.q, r.qd)
    t = r.t
    tm = 0.5 * (t[1:] + t[:-1])  # each interval's window state from its midpoint (edges are rows)
    for j, key in enumerate(WORK_KEYS):
        P = np.array([[joint_torque(tab, j, t[i + s], tm[i], ang[i + s, j], rate[i + s, j]) * rate[i + s, j]
                       for s in (0, 1)] for i in range(t.size - 1)])
        w = float(np.sum(0.5 * (P[:, 0] + P[:, 1]) * np.diff(t)))
        assert r.energy_J[key] == pytest.approx(w, abs=1e-4), key
    assert any(abs(r.energy_J[k]) > 0.1 for k in WORK_KEYS)  # the check is not vacuous


@pytest.mark.parametrize("shape", sorted(SHAPES) + ["knee_omega0"])
def test_step_energy_balance_closes(shape):
    """E(before push-off) - E(start) = torque works + knee unlock - knee-strike loss, on one step."""
    kw = SHAPES.get(shape, {"knee_omega0_rad_s": 1.5})
    p = WalkerParams(**kw)
    r = AnalyticEngine().step(V_NOM, p, record=False)
    assert r.ok, r.reason
    model = compiled_model(model_arrays(p))
    Q, Qd, _ = section_to_full(V_NOM, p)
    e0 = body_kinetic_energies(Q, Qd, model).sum() + potential_energy(Q, model)
    e = r.energy_J
    gain = sum(e[k] for k in WORK_KEYS) + e["knee_unlock"] - e["knee_strike_loss"]
    assert r.extra["energy_total_end_J"] - e0 == pytest.approx(gain, abs=1e-6)


def test_knee_unlock_sets_the_knee_velocity():
    p = WalkerParams(knee_omega0_rad_s=2.0)
    Q, Qd, _ = section_to_full(V_NOM, p)
    qd, de = knee_unlock(Q, Qd, p)
    assert qd[4] - qd[5] == pytest.approx(2.0, abs=1e-12)
    assert qd[2] - qd[3] == pytest.approx(0.0, abs=1e-12)  # stance knee stays locked
    model = compiled_model(model_arrays(p))
    ke = body_kinetic_energies(Q, qd, model).sum() - body_kinetic_energies(Q, Qd, model).sum()
    assert de == pytest.approx(ke, rel=1e-10) and de > 0.0
    assert knee_unlock(Q, Qd, WalkerParams())[0] is Qd


@pytest.mark.parametrize("shape", sorted(SHAPES) + ["knee_omega0"])
def test_periodic_energy_balance_with_torques(shape):
    g = find_gait(WalkerParams(**SHAPES.get(shape, {"knee_omega0_rad_s": 1.5})))
    assert g.periodic, g.reason
    e = g.measures["energy_J"]
    gain = e["pushoff"] + e["knee_unlock"] + sum(e[k] for k in WORK_KEYS)
    assert gain == pytest.approx(e["heel_strike_loss"] + e["knee_strike_loss"], abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("shape", sorted(SHAPES) + ["knee_omega0"])
def test_engines_agree_with_torques(shape):
    p = WalkerParams(**SHAPES.get(shape, {"knee_omega0_rad_s": 1.5}))
    an = find_gait(p, engine="analytic")
    mj = find_gait(p, engine="mujoco")
    assert an.periodic and mj.periodic, (an.reason, mj.reason)
    a, m = an.measures, mj.measures
    assert m["speed_m_s"] == pytest.approx(a["speed_m_s"], rel=2e-3)
    assert m["delta_kfs_deg"] == pytest.approx(a["delta_kfs_deg"], abs=0.05)
    assert m["foot_clearance_mm"] == pytest.approx(a["foot_clearance_mm"], abs=0.05)
    for k in WORK_KEYS + ("knee_unlock",):
        if abs(a["energy_J"][k]) > 0.01:
            assert m["energy_J"][k] == pytest.approx(a["energy_J"][k], rel=1e-2), k


@pytest.mark.parametrize("engine", [AnalyticEngine(), MujocoEngine()], ids=["analytic", "mujoco"])
def test_swing_hip_spring_is_the_hip_spring(engine):
    """The swing-hip torque's spring term is the hip spring (which constant_speed lets go negative):
    the same step within the integrators' accuracy (different code paths: 1e-9 analytic; MuJoCo's
    tendon spring is implicit-free too, but evaluated at another point of its time step: 1e-6)."""
    a = engine.step(V_NOM, WalkerParams(hip_k_Nm_per_rad=2.0), record=False)
    b = engine.step(V_NOM, WalkerParams(swing_hip_k_Nm_per_rad=2.0), record=False)
    assert a.ok and b.ok
    tol = 1e-9 if engine.name == "analytic" else 1e-6
    assert np.max(np.abs(a.v_end - b.v_end)) <= tol
    assert WalkerParams(swing_hip_k_Nm_per_rad=-3.0).swing_hip_k_Nm_per_rad == -3.0


def test_whatif_report_lines():
    from mjgait.studies.report.whatif import whatif_lines

    rows = [{"crouch_deg": 0.0, "status": "ok", "role": "grid", "swing_hip_k_Nm_per_rad": 0.0},
            {"crouch_deg": 12.0, "status": "ok", "role": "grid", "swing_hip_k_Nm_per_rad": -0.1},
            {"crouch_deg": 14.0, "status": "not_converged", "role": "grid", "swing_hip_k_Nm_per_rad": -9.0}]
    text = "\n".join(whatif_lines({"crouch_constant_speed": rows}))
    assert "| 0-12 | 12-12 |" in text
    assert whatif_lines({}) == []
