"""Each engine's step is the same small hybrid automaton (mjgait.engines.automaton); the swing experiments
run the analytic engine's automaton until the knee strike instead of a copy of its phase loop."""

from __future__ import annotations

import numpy as np
import pytest

from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
from mjgait.engines.analytic.step import AnalyticStep
from mjgait.engines.automaton import EVENT_NAMES, HybridStep
from mjgait.engines.mujoco.step import MujocoStep
from mjgait.engines.registry import engine_capabilities, get_engine
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status, StepResult

V_NOMINAL = np.array([0.3580886108256632, -1.4505850268387266, -0.8232546211125824])


class _Spy(AnalyticStep):
    """The analytic step, noting its mode after begin and after each reset."""

    def begin(self) -> None:
        super().begin()
        self.modes = [self.mode.name]

    def reset_toe(self) -> None:
        super().reset_toe()
        self.modes.append(self.mode.name)

    def reset_knee_strike(self) -> None:
        super().reset_knee_strike()
        self.modes.append(self.mode.name)


def test_both_engines_step_through_the_same_automaton():
    assert issubclass(AnalyticStep, HybridStep) and issubclass(MujocoStep, HybridStep)
    p = WalkerParams()
    res = StepResult("analytic", p, Status.OK, "", V_NOMINAL)
    spy = _Spy(get_engine("analytic").options, V_NOMINAL, p, res, record=False, pushoff_angle_rad=None, floor_m=0.0,
               start=None)
    spy.run()
    assert res.ok
    # at the nominal gait the knee strikes before the foot reaches its toe
    assert spy.modes == ["rolling/free", "rolling/locked", "toe_pivot/locked"]
    rm = get_engine("mujoco").step(V_NOMINAL, p, record=False)
    for r in (res, rm):
        assert {e for e, _ in r.events} <= set(EVENT_NAMES)
        assert [e for e, _ in r.events if e != "knee_peak"] == ["knee_strike", "toe", "heel_strike"]


#: the swing experiments' results before they ran on the engine (their own copy of the phase loop and,
#: with the hip fixed, SciPy's solve_ivp): (peak knee flexion deg, its time s, end time s, ended by)
SWING_BEFORE = {
    (0.0, False, "gait"): (5.9860717340113325, 0.4960000000000004, 0.7073497280721466, "knee_strike"),
    (0.0, True, "fixed"): (23.592792578328954, 0.317, 0.509, "knee_strike"),
    (0.0, True, "gait"): (38.3818306384064, 0.34800000000000025, 0.540165270683421, "knee_strike"),
    (22.5, False, "gait"): (63.75029260445892, 0.6897959131558546, 0.9437794105606135, "time_limit"),
    (22.5, True, "fixed"): (22.5, 0.0, 0.0, "knee_locked"),
    (22.5, True, "gait"): (26.544531363428852, 0.2450000000000002, 0.34984101416578683, "knee_strike"),
}


@pytest.fixture(scope="module")
def gaits():
    from mjgait.gait.continuation import find_gait

    return {c: find_gait(WalkerParams(crouch_deg=c)) for c in (0.0, 22.5)}


@pytest.mark.parametrize("key", list(SWING_BEFORE))
def test_swing_experiments_are_unchanged(gaits, key):
    """The same numbers as before, to rounding: the toe event's drift projection, which the engine makes and
    the former loop did not, moves the peak by 1.4e-14 deg at 22.5 deg without swing gravity (1e-12 deg
    allowed). The times were bit for bit on the machine that recorded them; numba compiles for the host CPU
    (fused multiply-adds, vector width), and on another CPU they moved by up to 5e-16 s, so 1e-13 s is
    allowed: 200 times that, and far below the recording step of 1 ms or any change of the event logic."""
    from mjgait.studies.experiments.swing import swing_from_gait

    c, gravity, hip = key
    run = swing_from_gait(gaits[c], gravity=gravity, hip=hip, initial_velocity="zero" if hip == "fixed" else "cyclic")
    peak, t_peak, t_end, ended = SWING_BEFORE[key]
    assert run.status == "ok" and run.ended_by == ended
    assert run.peak_knee_flexion_deg == pytest.approx(peak, abs=1e-12)
    assert run.t_peak_s == pytest.approx(t_peak, abs=1e-13)
    assert run.t_end_s == pytest.approx(t_end, abs=1e-13)


def test_held_hip_moves_the_swing_leg_only(gaits):
    g = gaits[0.0]
    from mjgait.walker.section import section_to_full

    Q0, Qd0, _ = section_to_full(g.fixed_point, g.params)
    eng = AnalyticEngine(StepOptions(t_max_s=0.6, record_dt_s=1e-3, max_step_s=1e-3))
    r = eng.step(g.fixed_point, g.params, start=(Q0, Qd0), hip_held=True, until="knee_strike")
    assert r.ok and r.v_end is None and r.extra["ended_by"] == "knee_strike"
    assert np.all(r.q[:, :4] == Q0[:4]) and np.all(r.qd[:, :4] == 0.0)  # exactly: the held rows are zero
    assert np.ptp(r.q[:, 4]) > 0.3  # the swing thigh swings (rad)
    # every 1 ms sample is there, also where an integration step ends on it (max step = spacing)
    grid = r.t[1:-1]
    np.testing.assert_allclose(np.diff(grid), 1e-3, rtol=0, atol=1e-12)


def test_until_and_held_options_are_checked():
    eng = get_engine("analytic")
    with pytest.raises(ValueError, match="until"):
        eng.step(V_NOMINAL, WalkerParams(), until="toe")
    with pytest.raises(ValueError, match="hip_held needs until"):
        eng.step(V_NOMINAL, WalkerParams(), hip_held=True)
    caps = engine_capabilities("mujoco")
    assert not any(caps.supports(o) for o in ("gravity_scale", "hip_held", "until"))
