"""The MuJoCo step's compiled loop (engines/mujoco/kernel.py) and the parallel Floquet maps (step_many).

The compiled loop replaced a per-step Python loop doing the same float tests; the step map
must not have changed. REFERENCE holds results of that former loop (commit c7a4812): each
was reproduced bit for bit by the compiled one. The tolerance 1e-10 is the map's own
smoothness (MujocoEngine.newton_tol); a changed guard, a missed snapshot or a test in the
wrong order moves an event by a fraction of a 1e-4 s step, which moves the section state by
more than 1e-7 (and event times by more than 1e-10 s).
"""

from __future__ import annotations

import multiprocessing

import mujoco
import numpy as np
import pytest

from mjgait.engines.mujoco import kernel as kn
from mjgait.engines.mujoco.controller import ControllerOptions
from mjgait.engines.mujoco.engine import MujocoEngine, default_threads
from mjgait.gait.solve import solve_gait
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

V_NOMINAL = [0.35808861, -1.45058503, -0.82325462]
PULSE = {"swing_hip_pulse_Nm": 3.0, "swing_hip_pulse_start_pct": 0.0, "swing_hip_pulse_end_pct": 30.0}

#: name: (params, start v, step options, status, n_steps, v_end, events, swing-floor contacts (t, impulse))
REFERENCE = {
    "nominal": (WalkerParams(), V_NOMINAL, {"record": True}, Status.OK, 9691,
                [0.35791926522331835, -1.450259960203939, -0.8236031546126554],
                [("knee_strike", 0.540117568319682), ("toe", 0.8748873255261347), ("heel_strike", 0.9689198672188165)],
                []),
    # the swing foot touches the floor twice (the second time it stays): the stance foot lifts
    "crouch22_swing_contact": (WalkerParams(crouch_deg=22.5), [0.09329102, -1.44676141, -0.87231901],
                               {"record": False, "swing_floor_contact": True}, Status.STANCE_FOOT_LIFT, 0, None,
                               [("knee_strike", 0.3497606677716757), ("toe", 0.5469482364464786)],
                               [(0.39386066777167084, 0.8756257765214971), (0.7316482364464583, 149.54235684673097)]),
    # one swing contact, then the toe, knee-strike and heel-strike events (the collision then fails)
    "crouch16_swing_contact": (WalkerParams(crouch_deg=16.0), [0.16760199, -1.43754682, -0.74390857],
                               {"record": True, "swing_floor_contact": True}, Status.HEEL_IMPULSE_TENSILE, 7265, None,
                               [("toe", 0.6700798627280224), ("knee_strike", 0.6738132905435623),
                                ("heel_strike", 0.7263982688543525)],
                               [(0.39389999999997294, 0.47930952351196743)]),
    # joint torques and a push-off with duration: the Python hooks around every step
    "torque_pushoff_duration": (WalkerParams(**PULSE), V_NOMINAL,
                                {"record": False, "pushoff_duration_s": 0.05, "swing_floor_contact": True},
                                Status.OK, 9620, [0.34343627142776034, -1.169942792982786, -0.3300326281398288],
                                [("knee_strike", 0.5379781471830134), ("toe", 0.8711733702890873),
                                 ("heel_strike", 0.9619702838805299)], []),
    "hip_backwards": (WalkerParams(crouch_deg=22.5), [0.09329102, -0.94676141, 2.12768099], {"record": False},
                      Status.HIP_BACKWARDS, 0, None, [("knee_strike", 0.000696692929874206)], []),
}


#: the cases whose stance foot lifts while on its toe: the former loop measured the arc's toe end there
#: (ControllerOptions.toe_lift_at_sphere = False), which now measures the toe sphere's lowest point
FORMER_TOE_LIFT = {"crouch22_swing_contact"}


@pytest.fixture(scope="module")
def engine() -> MujocoEngine:
    return MujocoEngine(threads=1)


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_step_map_is_that_of_the_former_python_loop(engine, name):
    p, v, opts, status, n_steps, v_end, events, contacts = REFERENCE[name]
    if name in FORMER_TOE_LIFT:  # a stance foot thrown while on its toe: the former loop's toe-end lift check
        engine = MujocoEngine(ControllerOptions(toe_lift_at_sphere=False), threads=1)
    r = engine.step(np.array(v), p, **opts)
    assert r.status == status, r.reason
    assert r.extra["n_steps"] == n_steps
    if v_end is None:
        assert r.v_end is None
    else:
        np.testing.assert_allclose(r.v_end, v_end, rtol=0, atol=1e-10)
    assert [e for e, _ in r.events] == [e for e, _ in events]
    np.testing.assert_allclose([t for _, t in r.events], [t for _, t in events], rtol=0, atol=1e-10)
    got = [(c["t_s"], c["impulse_Ns"]) for c in r.swing_floor_contacts]
    assert len(got) == len(contacts)
    np.testing.assert_allclose(np.reshape(got, (-1, 2)), np.reshape(contacts, (-1, 2)), rtol=1e-9, atol=1e-10)


def test_compiled_loop_equals_its_python_source(engine, monkeypatch):
    # The same loop run as plain Python (numba's py_func, MuJoCo through the bindings) gives
    # the same step bit for bit: the compiled float tests are Python's.
    p, v, opts, *_ = REFERENCE["crouch16_swing_contact"]
    compiled = engine.step(np.array(v), p, **opts)
    ctrl = engine.controller(p)
    m, d, buf = ctrl.model, ctrl.data, ctrl._snapbuf
    assert (m._address, d._address, buf.ctypes.data) != (0, 0, 0)

    def py_step(mp, dp):
        mujoco.mj_step(m, d)

    def py_get_state(mp, dp, ptr, sig):
        mujoco.mj_getState(m, d, buf, sig)

    monkeypatch.setattr(kn, "_mj_step", py_step)
    monkeypatch.setattr(kn, "_mj_getState", py_get_state)
    monkeypatch.setattr(kn, "advance", kn.advance.py_func)
    interpreted = engine.step(np.array(v), p, **opts)
    assert interpreted.status == compiled.status and interpreted.reason == compiled.reason
    assert interpreted.events == compiled.events
    assert interpreted.swing_floor_contacts == compiled.swing_floor_contacts
    np.testing.assert_array_equal(interpreted.q, compiled.q)
    assert interpreted.extra["n_steps"] == compiled.extra["n_steps"]


def _same(a, b) -> bool:
    return (a.status == b.status and a.events == b.events and a.energy_J == b.energy_J
            and ((a.v_end is None and b.v_end is None) or np.array_equal(a.v_end, b.v_end)))


def test_step_many_on_threads_equals_the_serial_maps():
    p = WalkerParams(crouch_deg=10.0)
    v = np.array([0.23747072, -1.43737361, -0.82961768])
    vs = [v + s * 1e-3 * np.eye(3)[j] for j in range(3) for s in (1.0, -1.0)] + [v + np.array([0.0, 0.6, 3.0])]
    serial = [MujocoEngine(threads=1).step(x, p, record=False) for x in vs]
    threaded = MujocoEngine(threads=3).step_many(vs, p)
    assert serial[-1].status != Status.OK  # a failing map among them
    assert len(threaded) == len(vs) and all(_same(a, b) for a, b in zip(serial, threaded, strict=True))


def test_parallel_floquet_multipliers_equal_the_serial_ones():
    p = WalkerParams()
    v = np.array(V_NOMINAL)
    a = solve_gait(p, v, engine=MujocoEngine(threads=1), record=False)
    b = solve_gait(p, v, engine=MujocoEngine(threads=2), record=False)
    assert a.stable and b.stable
    np.testing.assert_array_equal(a.fixed_point, b.fixed_point)
    np.testing.assert_array_equal(a.jacobian, b.jacobian)
    np.testing.assert_array_equal(a.floquet, b.floquet)


def test_worker_processes_map_serially():
    # a sweep's worker process (a forked pool) already has its core busy: no threads there
    assert default_threads() >= 1
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        assert pool.apply(default_threads) == 1


def test_mujoco_timers_are_off_during_a_step_only(engine):
    # the bindings' timer callback (a clock read per timer, 17 % of the step) is off while a step
    # runs and put back afterwards, also when steps run on several threads at once
    before = kn._TIME_CALLBACK.value
    seen = []
    with kn.timers_off():
        seen.append(kn._TIME_CALLBACK.value)
        with kn.timers_off():
            seen.append(kn._TIME_CALLBACK.value)
        seen.append(kn._TIME_CALLBACK.value)
    assert seen == [None, None, None] and kn._TIME_CALLBACK.value == before
    MujocoEngine(threads=2).step_many([np.array(V_NOMINAL)] * 2, WalkerParams())
    assert kn._TIME_CALLBACK.value == before
    ctrl = engine.controller(WalkerParams())
    assert engine.step(np.array(V_NOMINAL), WalkerParams(), record=False).ok
    assert ctrl.data.timer[int(mujoco.mjtTimer.mjTIMER_STEP)].duration == 0.0


def test_a_child_forked_during_a_step_gets_the_timers_back():
    before = kn._TIME_CALLBACK.value
    ctx = multiprocessing.get_context("fork")
    with kn.timers_off(), ctx.Pool(1) as pool:  # as if another thread were in a step at the fork
        assert pool.apply(_timer_callback) == before
    assert kn._TIME_CALLBACK.value == before


def _timer_callback():
    with kn.timers_off():
        pass
    return kn._TIME_CALLBACK.value
