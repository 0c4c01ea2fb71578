"""The mechanisms behind the speed-ups give the same numbers as the plain paths.

* threaded Floquet maps (``AnalyticEngine.step_many``) equal serial maps bit for bit;
* a recorded analytic step (samples from the integrator's continuous extension) ends in the
  same state as an unrecorded one, bit for bit, and its samples agree with a tighter integration;
* the refined window minimum of the foot clearance;
* the compile cache's stamp changes with any compiled source and only with those.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import shutil

import numpy as np
import pytest

from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
from mjgait.engines.base import map_threads, parallel_threads
from mjgait.gait.continuation import find_gait
from mjgait.gait.measures import window_minimum
from mjgait.infra.jit import PACKAGE_DIR, source_stamp
from mjgait.walker.params import WalkerParams

ENGINE = AnalyticEngine()


@pytest.fixture(scope="module")
def nominal():
    g = find_gait(WalkerParams())
    assert g.periodic, g.reason
    return g


def _states(v: np.ndarray) -> list[np.ndarray]:
    return [v + d for d in (1e-6 * np.eye(3)).tolist() + (-1e-6 * np.eye(3)).tolist()]


def test_threaded_maps_equal_serial_maps(nominal, monkeypatch) -> None:
    monkeypatch.setenv("MJGAIT_THREADS", "2")
    assert parallel_threads() == 2
    p = nominal.params.replace(knee_const_Nm=0.3)  # the torque path (longer state) too
    for params in (nominal.params, p):
        vs = _states(nominal.fixed_point)
        par = ENGINE.step_many(vs, params)
        ser = [ENGINE.step(v, params, record=False) for v in vs]
        for a, b in zip(par, ser, strict=True):
            assert a.ok and b.ok
            assert np.array_equal(a.v_end, b.v_end)  # bit for bit: each thread has its own scratch
            assert a.energy_J == b.energy_J


def _child_threads(q) -> None:
    q.put((parallel_threads(), parallel_threads(interactive=True)))


def test_worker_processes_map_serially(monkeypatch) -> None:
    monkeypatch.delenv("MJGAIT_THREADS", raising=False)
    q = multiprocessing.get_context("fork").Queue()
    pr = multiprocessing.get_context("fork").Process(target=_child_threads, args=(q,))
    pr.start()
    pr.join(30)
    pool_worker, interactive = q.get(timeout=5)
    assert pool_worker == 1  # a sweep's worker: both cores are busy with processes already
    # the explorer's worker answers one request at a time: the cores of a main process
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    assert interactive == max(1, min(2, cores))
    monkeypatch.setenv("MJGAIT_THREADS", "1")
    assert parallel_threads() == 1
    assert map_threads(lambda x: x * x, [1, 2, 3]) == [1, 4, 9]


@pytest.mark.parametrize("extra", [{}, {"crouch_deg": 22.5}, {"knee_pulse_Nm": 2.0}])
def test_recording_leaves_the_map_unchanged(nominal, extra) -> None:
    p = nominal.params.replace(**extra)
    v = nominal.fixed_point if "crouch_deg" not in extra else find_gait(p).fixed_point
    a = ENGINE.step(v, p, record=False)
    b = ENGINE.step(v, p, record=True)
    assert a.ok and b.ok, (a.reason, b.reason)
    assert np.array_equal(a.v_end, b.v_end) and a.step_time_s == b.step_time_s
    assert b.t.size > 100 and np.all(np.diff(b.t) >= 0.0)


def test_recorded_samples_match_a_tighter_integration(nominal) -> None:
    """Samples on the grid k * record_dt_s from rtol 1e-10 against rtol 1e-13: the continuous
    extension is 7th order, so the samples carry the integration's accuracy: measured 8e-11 (rad, m),
    1e-9 allowed."""
    v = nominal.fixed_point
    a = ENGINE.step(v, nominal.params)
    b = AnalyticEngine(StepOptions(rtol=1e-13, atol=1e-15)).step(v, nominal.params)
    common, ia, ib = np.intersect1d(a.t, b.t, return_indices=True)
    # event rows (times that differ by ~1e-12 between the runs) are not shared; grid rows are
    inside = (common > 0.01) & (common < a.step_time_s - 0.01)
    assert inside.sum() > 300
    err = np.max(np.abs(a.q[ia[inside]] - b.q[ib[inside]]))
    assert err < 1e-9, err


def test_window_minimum_between_samples() -> None:
    x = np.linspace(0.0, 10.0, 41)  # spacing 0.25
    y = (x - 3.1) ** 2 + 0.5 + 0.01 * (x - 3.1) ** 3
    # the parabola through the 3 samples nearest the minimum: error O(h^3) from the cubic term
    assert abs(window_minimum(x, y, 0.0, 10.0) - 0.5) < 1e-3
    assert float(np.min(y)) - 0.5 > 1e-3  # the plain sampled minimum is off by more
    # at the window's edge: the smallest sample in the window itself
    assert window_minimum(x, y, 4.0, 10.0) == pytest.approx(float(y[x >= 4.0][0]))
    assert math.isnan(window_minimum(x, y, 11.0, 12.0))


def test_compile_stamp_follows_compiled_sources(tmp_path) -> None:
    pkg = tmp_path / "mjgait"
    shutil.copytree(PACKAGE_DIR, pkg, ignore=shutil.ignore_patterns("__pycache__", "data"))
    s0 = source_stamp(pkg)
    with open(pkg / "cli.py", "a") as f:  # no compiled code: the cache stays valid
        f.write("\n# an edit\n")
    assert source_stamp(pkg) == s0
    with open(pkg / "engines" / "analytic" / "dynamics.py", "a") as f:  # inlined into integrate.py's code
        f.write("\n# an edit\n")
    assert source_stamp(pkg) != s0
