"""The benchmark's MuJoCo-gait ratio and the cross-check timing (wired only under --paper)."""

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
