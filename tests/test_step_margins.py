"""The step's named margins (StepResult.margins, mjgait.engines.automaton): every guard and admissibility
check as a signed number, positive = admissible, the same keys in both engines where both make the check."""

from __future__ import annotations

import numpy as np
import pytest

from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
from mjgait.engines.automaton import MARGIN_KEYS, STATUS_MARGINS
from mjgait.engines.mujoco.controller import ControllerOptions
from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.engines.registry import get_engine
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status, StepResult

#: the analytic nominal fixed point (crouch 0, 40 N s): a successful step of both engines
V_NOMINAL = np.array([0.3580886108256632, -1.4505850268387266, -0.8232546211125824])


def _keys(engine: str, floor_contact: bool = False) -> set[str]:
    keys = {k for k, (engines, _) in MARGIN_KEYS.items() if engine in engines}
    return keys if floor_contact else keys - {"swing_clearance_at_window_m"}


def test_a_step_without_margins_has_an_empty_dict():
    assert StepResult("analytic", WalkerParams(), "ok", "", np.zeros(3)).margins == {}


@pytest.mark.parametrize("engine, options", [("analytic", {}), ("mujoco", {}),
                                             ("mujoco", {"swing_floor_contact": True})])
def test_every_margin_is_positive_at_the_nominal_gait(engine, options):
    r = get_engine(engine).step(V_NOMINAL, WalkerParams(), record=False, **options)
    assert r.ok
    assert set(r.margins) == _keys(engine, bool(options))
    bad = {k: x for k, x in r.margins.items() if not x > 0.0}
    assert not bad, bad
    assert all(type(x) is float for x in r.margins.values())


def test_shared_margins_agree_across_engines_at_the_nominal_gait():
    """The same check in both engines gives the same number: measured within 0.2 % (the trailing foot's
    lift speed; the two models differ by MuJoCo's soft contact and time grid); 1 % allowed."""
    ra = get_engine("analytic").step(V_NOMINAL, WalkerParams(), record=False)
    rm = get_engine("mujoco").step(V_NOMINAL, WalkerParams(), record=False)
    shared = set(ra.margins) & set(rm.margins)
    assert shared == _keys("analytic") & _keys("mujoco") and len(shared) >= 10
    for k in shared:
        assert rm.margins[k] == pytest.approx(ra.margins[k], rel=0.01), k


#: (engine, params, start v, step options, the failure status): known failing steps
FAILING = {
    "analytic_hip_backwards": ("analytic", WalkerParams(crouch_deg=22.5), [0.09329102, -0.94676141, 2.12768099], {},
                               Status.HIP_BACKWARDS),
    "analytic_fall": ("analytic", WalkerParams(), [0.35, -3.5, -0.8], {}, Status.FALL),
    "mujoco_hip_backwards": ("mujoco", WalkerParams(crouch_deg=22.5), [0.09329102, -0.94676141, 2.12768099], {},
                             Status.HIP_BACKWARDS),
    "mujoco_stance_lift": ("mujoco", WalkerParams(crouch_deg=22.5), [0.09329102, -1.44676141, -0.87231901],
                           {"swing_floor_contact": True}, Status.STANCE_FOOT_LIFT),
    "mujoco_heel_impulse": ("mujoco", WalkerParams(crouch_deg=16.0), [0.16760199, -1.43754682, -0.74390857],
                            {"swing_floor_contact": True}, Status.HEEL_IMPULSE_TENSILE),
}


@pytest.mark.parametrize("case", list(FAILING))
def test_the_failing_check_has_a_margin_at_most_zero(case):
    """The margin of the failure status is <= 0, or 0 to round-off where the failure is an event located
    on its surface (1e-9 in the margin's unit)."""
    engine, p, v, opts, status = FAILING[case]
    r = get_engine(engine).step(np.array(v), p, record=False, **opts)
    assert r.status == status
    named = {k: r.margins[k] for k in STATUS_MARGINS[status] if k in r.margins}
    assert named and min(named.values()) <= 1e-9, named


def test_a_start_with_a_pulling_stance_foot_shows_in_its_margin():
    """The stance-lift guard watches for the normal force crossing 0; a start state whose force is already
    negative (here -524 N) never crosses it, so the step fails otherwise (a fall); its margin says so."""
    r = get_engine("analytic").step(np.array([0.35, -3.5, -0.8]), WalkerParams(), record=False)
    assert r.status == Status.FALL
    assert r.margins["stance_normal_force_N"] < -100.0


@pytest.mark.parametrize("make", [lambda: AnalyticEngine(StepOptions(t_max_s=0.3)),
                                  lambda: MujocoEngine(ControllerOptions(t_max_s=0.3), threads=1)])
def test_time_limit_margin(make):
    """A step cut short by its time limit: time_to_limit_s is 0, or just below it (MuJoCo checks the time
    every check_every = 16 steps of 1e-4 s: at most 1.6e-3 s late)."""
    r = make().step(V_NOMINAL, WalkerParams(), record=False)
    assert r.status == Status.NO_HEEL_STRIKE
    assert -1.6e-3 <= r.margins["time_to_limit_s"] <= 0.0


def test_heel_impulse_margin_crossing_zero_is_the_status_border():
    """From one state (the 15.2 N s fixed point), raising the push-off shrinks the heel-strike impulse: the
    margin's root in the push-off, found by secants to 1e-10 N s of impulse, is where the status flips
    (ok 1e-6 N s below it, heel_impulse_tensile 1e-6 N s above: the margin changes by ~0.94 N s per N s)."""
    eng = get_engine("analytic")
    v = np.array([0.12520356652169878, -0.6759490705204931, -0.6094114073184247])

    def margin(P: float) -> float:
        r = eng.step(v, WalkerParams(pushoff_Ns=P), record=False)
        return r.margins["heel_normal_impulse_Ns"]

    a, b = 15.2, 16.0
    ma, mb = margin(a), margin(b)
    assert ma > 0.0 > mb
    for _ in range(20):
        c = b - mb * (b - a) / (mb - ma)
        mc = margin(c)
        a, ma, b, mb = b, mb, c, mc
        if abs(mc) < 1e-10:
            break
    assert abs(mb) < 1e-10
    assert eng.step(v, WalkerParams(pushoff_Ns=b - 1e-6), record=False).status == Status.OK
    assert eng.step(v, WalkerParams(pushoff_Ns=b + 1e-6), record=False).status == Status.HEEL_IMPULSE_TENSILE
