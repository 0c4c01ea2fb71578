"""The cross-check's runs at once on one pool, the MuJoCo points seeded from the analytic gaits
(mjgait.studies.experiments.paired), and the runner's seeds."""

import json

import pytest

from mjgait.studies.machinery.files import parse_study


def _sweep(name, param, hi):
    return parse_study({"study": {"name": name, "kind": "sweep"}, "base": {"pushoff_Ns": 40.0},
                        "axis": {"param": param, "start": 0.0, "min": 0.0, "max": hi, "step": hi}})


def test_a_seeded_point_takes_its_record_without_a_solve(tmp_path):
    """run_study's seeds: the point whose key is there gets that record (a marker value no solve gives),
    the other point is solved."""
    from mjgait.studies.machinery.runner import run_study

    st = _sweep("seeded", "crouch_deg", 2.0)
    plain = run_study(st, engine="analytic", out_dir=tmp_path / "plain", workers=1, progress=False)
    by_key = {r["key"]: r for r in plain.records}
    key = next(k for k in by_key if "crouch_deg=2.0" in k)
    fake = {k: v for k, v in by_key[key].items() if k not in ("key", "meta", "params")}
    fake["speed_m_s"] = 123.0
    oc = run_study(st, engine="analytic", out_dir=tmp_path / "seeded", workers=1, progress=False,
                   seeds={key: fake})
    got = {r["key"]: r for r in oc.records}
    assert got[key]["speed_m_s"] == 123.0
    other = next(k for k in got if k != key)
    assert got[other]["speed_m_s"] == by_key[other]["speed_m_s"]
    lines = [json.loads(x) for x in (tmp_path / "seeded" / "points.jsonl").read_text().splitlines()]
    assert any(x.get("key") == key and x.get("speed_m_s") == 123.0 for x in lines)  # journaled as solved


@pytest.mark.slow
def test_runs_at_once_give_the_results_of_runs_one_after_another(tmp_path):
    """Two two-point sweeps, every run at once on one pool of 2 workers with the MuJoCo points seeded from the
    analytic gaits (run_pairs), and one after another from their neighbours (run_pair, 1 worker): the analytic
    rows bit for bit (the same solves), the MuJoCo statuses and edges the same and the fixed points within
    1e-9 (both searches end at residual <= 1e-9 on a map contracting by ~0.3; measured ~3e-11)."""
    from mjgait.studies.experiments.crosscheck import run_pair
    from mjgait.studies.experiments.paired import run_pairs

    sts = [_sweep("cc0", "crouch_deg", 2.0), _sweep("cc1", "hip_k_Nm_per_rad", 0.5)]
    at_once = run_pairs(sts, tmp_path / "at_once", workers=2)
    serial = [run_pair(st, tmp_path / "serial", workers=1) for st in sts]
    assert len(at_once) == 2
    fp = ("fixed_point.shank_st_rad", "fixed_point.shank_st_rad_s", "fixed_point.thigh_sw_rad_s")
    for a, b in zip(at_once, serial, strict=True):
        (ra, ea), (rb, eb) = a["analytic"], b["analytic"]
        assert [{k: v for k, v in x.items() if "time" not in k} for x in ra] == \
            [{k: v for k, v in y.items() if "time" not in k} for y in rb]
        assert ea == eb
        (ra, ea), (rb, eb) = a["mujoco"], b["mujoco"]
        assert [r["status"] for r in ra] == [r["status"] for r in rb] == ["ok", "ok"]
        for x, y in zip(ra, rb, strict=True):
            assert max(abs(float(x[k]) - float(y[k])) for k in fp) < 1e-9, (x, y)
        assert [(e.get("kind"), e.get("edge")) for e in ea] == [(e.get("kind"), e.get("edge")) for e in eb]


def test_seeded_point_is_the_fast_path_gait():
    """The MuJoCo point from the analytic gait at the same parameters: a stable gait's record with its Jacobian,
    the fixed point within 1e-9 of find_gait's (both end at residual <= 1e-9); None from a start that does not
    contract (a fixed point 0.3 rad off)."""
    import numpy as np

    from mjgait.gait.continuation import find_gait
    from mjgait.studies.experiments.paired import seeded_point
    from mjgait.walker.params import WalkerParams

    p = WalkerParams(crouch_deg=2.0)
    ga = find_gait(p, engine="analytic")
    task = {"engine": "mujoco", "params": {"crouch_deg": 2.0}, "fixed_point": ga.fixed_point.tolist(),
            "jacobian": ga.jacobian.tolist()}
    rec = seeded_point(task)
    assert rec is not None and rec["status"] == "ok" and len(rec["jacobian"]) == 3
    gm = find_gait(p, engine="mujoco")
    np.testing.assert_allclose(rec["fixed_point"], gm.fixed_point, atol=1e-9)
    assert seeded_point({**task, "fixed_point": (ga.fixed_point + [0.3, 0.0, 0.0]).tolist()}) is None
