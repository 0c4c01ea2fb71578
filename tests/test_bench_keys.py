"""The benchmark's MuJoCo-gait ratio and the cross-check timing (wired only under --paper)."""

import statistics

import pytest

import mjgait.cli.bench as bench


def test_mujoco_cycle_maps_is_the_gait_in_bare_step_maps():
    assert bench.bench_mujoco_cycle_maps({"mujoco_cycle_s": 0.3, "mujoco_bare_step_ms": 60.0}) == {
        "mujoco_cycle_maps": pytest.approx(5.0, rel=1e-12)}
    assert bench.bench_mujoco_cycle_maps({"mujoco_cycle_s": 0.3}) == {}  # no bare loop: no ratio
    assert bench.bench_mujoco_cycle_maps({}) == {}


@pytest.mark.parametrize("paper", [False, True])
def test_crosscheck_is_timed_only_with_paper(monkeypatch, paper):
    calls = []
    stub = {"bench_analytic": {}, "bench_edge_locate": {}, "bench_render": {}, "bench_first_run": {},
            "bench_paper": {}, "bench_mujoco": {"mujoco_cycle_s": 0.25, "mujoco_bare_step_ms": 50.0},
            "bench_crosscheck": {"crosscheck_s": 1.0}, "bench_demo_fresh": {}, "bench_mujoco_dt_residual": {}}
    for name, out in stub.items():
        monkeypatch.setattr(bench, name, lambda *a, _n=name, _o=out, **k: calls.append(_n) or dict(_o))
    import mjgait.explore as explore

    monkeypatch.setattr(explore, "bench_explore", lambda **k: {}, raising=False)
    monkeypatch.setattr(explore, "bench_explore_start", lambda **k: {}, raising=False)
    res = bench.run_benchmarks(paper=paper, quick=True)
    assert ("bench_crosscheck" in calls) is paper
    assert res["mujoco_cycle_maps"] == pytest.approx(5.0, rel=1e-12)
    assert ("crosscheck_s" in res) is paper



def test_mujoco_ratios_pair_each_sample_with_its_own_bare_loop():
    """Each gait's time over the bare loop timed just before it: with the machine slowing down from one
    sample to the next (1, 2, 3 times slower), every pair still says 4 bare maps, where the median gait over
    the bare loop of the first sample says 8. Without a bare timer there are no ratios."""
    clock = {"t": 0.0, "slow": 1.0}

    def bare():  # 25 ms of bare loop at the machine's present speed
        clock["t"] += 0.025 * clock["slow"]
        return 25.0 * clock["slow"]

    def gait():  # four bare maps' worth of work, after which the machine slows down
        clock["t"] += 4 * 0.025 * clock["slow"]
        clock["slow"] += 1.0
        return "gait"

    times, ratios, last = bench.timed_beside(bare, gait, 3, clock=lambda: clock["t"])
    assert ratios == pytest.approx([4.0, 4.0, 4.0], rel=1e-12) and last == "gait"
    assert 1e3 * statistics.median(times) / 25.0 == pytest.approx(8.0, rel=1e-12)
    times, ratios, _ = bench.timed_beside(None, gait, 2, clock=lambda: clock["t"])
    assert ratios == [] and len(times) == 2
    assert bench.bench_mujoco_cycle_maps({"mujoco_cycle_maps": 4.0, "mujoco_cycle_s": 0.3,
                                          "mujoco_bare_step_ms": 60.0}) == {}  # paired: no fallback
