"""Walk studies (kind "walk", mjgait sweep NAME), the report's "Beyond the paper" section and the
engines' cross-check."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from mjgait.cli.sweep import main as sweep_main
from mjgait.studies.machinery.files import SWEEPS_DIR, StudyError, parse_study

WALK = """
[study]
name = "w"
kind = "walk"
[base]
pushoff_Ns = 40.0
[walk]
measure = "floor_step"
engines = ["analytic"]
crouch_deg = [0.0]
steps = 4
tol_mm = 4.0
max_mm = 60.0
"""


def _bad(tmp_path: Path, text: str, capsys: pytest.CaptureFixture[str]) -> str:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert sweep_main([str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert not (tmp_path / "o").exists()
    return lines[0]


@pytest.mark.parametrize("old,new,msg", [
    ('measure = "floor_step"', 'measure = "trips"', "'measure' must be one of"),
    ('engines = ["analytic"]', 'engines = ["analytic", "analytic"]', "'engines' must be a list of distinct"),
    ('measure = "floor_step"', 'measure = "trip"', "'max_mm' does not apply to measure 'trip'"),
    ("crouch_deg = [0.0]", "crouch_deg = [0.0, 70.0]", "'crouch_deg' value 70 lies outside"),
    ("steps = 4", "steps = 0", "'steps' must be an integer"),
    ("max_mm = 60.0", "max_mm = 3.0", "'max_mm' 3 must exceed 'tol_mm' 4"),
    ("steps = 4", "steps = 4\nsetps = 3", "unknown key 'setps'"),
    ("pushoff_Ns = 40.0", "pushoff_Ns = 40.0\n[axis]\nparam='crouch_deg'\nmin=0\nmax=1\nstep=1",
     "[axis] is not allowed with kind 'walk'"),
])
def test_bad_walk_tables_are_one_line(tmp_path, capsys, old, new, msg):
    assert old in WALK
    assert msg in _bad(tmp_path, WALK.replace(old, new), capsys)


def test_mujoco_only_measures_and_missing_durations(tmp_path, capsys):
    trip = WALK.replace('measure = "floor_step"', 'measure = "trip"').replace("tol_mm = 4.0\nmax_mm = 60.0\n", "")
    assert "needs the mujoco engine alone" in _bad(tmp_path, trip, capsys)
    dur = WALK.replace('measure = "floor_step"', 'measure = "pushoff_duration"').replace(
        'engines = ["analytic"]', 'engines = ["mujoco"]').replace("tol_mm = 4.0\nmax_mm = 60.0\n", "")
    assert "needs 'duration_ms'" in _bad(tmp_path, dur, capsys)


def test_shipped_walk_studies_parse_and_are_listed(capsys):
    from mjgait.cli import main

    names = {"trip_crouch", "stepdown_crouch", "gsn_crouch", "pushoff_duration"}
    for n in names:
        st = parse_study(__import__("tomllib").loads((SWEEPS_DIR / f"{n}.toml").read_text()), source=n)
        assert st.kind == "walk" and st.walk is not None and st.n_grid_points() > 0
    assert main(["studies"]) == 0
    listed = {ln.split()[0] for ln in capsys.readouterr().out.splitlines()[1:] if " walk " in ln}
    assert listed == names
    # the walk study names its engines: --engine is refused with one line
    assert sweep_main(["gsn_crouch", "--engine", "mujoco"]) == 2


def test_floor_step_study_bisects_to_its_tolerance(tmp_path):
    """The study's answer h is survived for `steps` steps and h + tol is not (the bisection's
    invariant), and the files are written."""
    from mjgait import WalkerParams, find_gait
    from mjgait.gait.walking import walk

    f = tmp_path / "w.toml"
    f.write_text(WALK)
    assert sweep_main([str(f), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]) == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert (tmp_path / "o" / "results.csv").read_text().startswith("engine,crouch_deg")
    assert Path(res["figure"]).is_file()
    (row,) = res["rows"]
    g = find_gait(WalkerParams(), engine="analytic")
    for key, sign in (("step_down_mm", 1.0), ("step_up_mm", -1.0)):
        h = row[key]
        assert 0.0 < h < 60.0, (key, h)
        assert not walk(WalkerParams(), steps=4, gait=g, floor_step_m=sign * h * 1e-3).fell
        assert walk(WalkerParams(), steps=4, gait=g, floor_step_m=sign * (h + 4.0) * 1e-3).fell
    # --resume reuses the finished run of the same study (nothing recomputed: same wall time)
    assert sweep_main([str(f), "--out", str(tmp_path / "o"), "--resume", "--no-progress"]) == 0
    assert json.loads((tmp_path / "o" / "results.json").read_text())["wall_s"] == res["wall_s"]


def test_beyond_section_tables():
    """The report section turns each study's rows into its table (synthetic results)."""
    import tomllib

    from mjgait.studies.report.beyond import beyond_section

    trip = parse_study(tomllib.loads((SWEEPS_DIR / "trip_crouch.toml").read_text()), source="t")
    rows = [{"crouch_deg": c, "pushoff_Ns": P, "steps_completed": 20 if c < 12 else 3, "n_contacts": int(c),
             "tripped": c >= 12} for c in trip.walk.crouch_deg for P in trip.walk.pushoff_Ns]
    from mjgait.studies.experiments.walks import summarize

    res = {"rows": rows, "summary": summarize(trip.walk, rows)}
    text = "\n".join(beyond_section({"trip_crouch": trip}, {"trip_crouch": res}, Path(".")))
    assert "## Beyond the paper" in text
    assert "| 24 | 12 |" in text and "| 8 | 20 / 8 | 20 / 8 | 20 / 8 |" in text


def test_crosscheck_limits_flag_a_disagreement():
    from mjgait.studies.experiments.crosscheck import agreement_tables, compare_rows

    base = {"crouch_deg": 0.0, "pushoff_Ns": 40.0, "hip_k_Nm_per_rad": 0.0, "status": "ok", "delta_kfs_deg": 38.0,
            "peak_knee_flexion_deg": 38.0, "foot_clearance_mm": 2.4, "speed_m_s": 0.857, "floquet_abs_1": 0.25,
            "floquet_abs_2": 0.2, "floquet_abs_3": 0.1}
    near = {**base, "delta_kfs_deg": 38.04, "speed_m_s": 0.857 * 1.0019}
    far = {**base, "delta_kfs_deg": 38.06}
    assert compare_rows([base], [near], "s")[0]["pass"]
    (bad,) = compare_rows([base], [far], "s")
    assert not bad["pass"] and bad["delta_kfs_deg.diff"] == pytest.approx(0.06)
    md, _ = agreement_tables([bad], [])
    assert "| s | `delta_kfs_deg` | 1 | +0.0600 deg |" in md and "**no**" in md
    # a point periodic in one engine only is not a common point
    assert compare_rows([base], [{**far, "status": "not_converged"}], "s") == []


def test_crosscheck_two_points_agree(tmp_path):
    """Crouch 0 and 2° in both engines: within every limit of the whole-region check."""
    from mjgait.studies.experiments.crosscheck import compare_rows, run_pair

    st = parse_study({"study": {"name": "cc", "kind": "sweep"}, "base": {"pushoff_Ns": 40.0},
                      "axis": {"param": "crouch_deg", "start": 0.0, "min": 0.0, "max": 2.0, "step": 2.0}})
    res = run_pair(st, tmp_path, workers=1)
    pts = compare_rows(res["analytic"][0], res["mujoco"][0], "cc")
    assert len(pts) == 2
    for p in pts:
        assert p["pass"], p
        assert not math.isnan(p["floquet_max.diff"])


def test_walk_study_is_not_a_sweep():
    with pytest.raises(StudyError, match="needs a \\[walk\\] table"):
        parse_study({"study": {"name": "x", "kind": "walk"}})


def test_duration_series_ends_after_consecutive_failures(monkeypatch):
    """The push-off duration series of one crouch stops searching after DURATION_MAX_FAILURES durations in a
    row without a periodic gait (a longer duration is a smaller force, doing less work): the longer ones are
    recorded as skipped without a solve. A stub solver stands in for MuJoCo: gaits up to 25 ms, none after."""
    from types import SimpleNamespace

    import mjgait.gait.continuation as cont
    import mjgait.gait.solve as solve
    from mjgait.studies.experiments import walks

    calls = []

    def fake_find_gait(p, engine, pushoff_duration_s=0.0, **kw):
        calls.append(pushoff_duration_s)
        return SimpleNamespace(periodic=pushoff_duration_s <= 0.025, fixed_point=[0.0, 0.0, 0.0], jacobian=None)

    def fake_solve_gait(p, v, engine, step_options=None, **kw):  # the retry from the impulsive gait
        return fake_find_gait(p, engine, **(step_options or {}))

    monkeypatch.setattr(cont, "find_gait", fake_find_gait)
    monkeypatch.setattr(solve, "solve_gait", fake_solve_gait)
    monkeypatch.setattr(walks, "_gait_row", lambda g: {"periodic": g.periodic, "stable": g.periodic})
    task = {"measure": "pushoff_duration", "engine": "mujoco", "base": {}, "crouch_deg": 0.0, "pushoff_Ns": 40.0,
            "duration_ms": [0.0, 10.0, 25.0, 50.0, 75.0, 100.0, 150.0]}
    rows = walks.run_walk_task(task)
    assert [r["duration_ms"] for r in rows] == task["duration_ms"]
    assert [r["periodic"] for r in rows] == [True, True, True, False, False, False, False]
    skipped = [r for r in rows if r.get("gait_status") == "skipped"]
    assert [r["duration_ms"] for r in skipped] == [100.0, 150.0]
    assert all("after 2 consecutive" in r["reason"] and "75 ms" in r["reason"] for r in skipped)
    assert max(calls) == pytest.approx(0.075)  # nothing solved past the two failures


def test_walk_studies_on_a_shared_pool_match_their_own_run(tmp_path):
    """The paper runs its walk studies' tasks on the pool its sweeps share (run_beyond with a backend):
    the rows, summaries and files are those of each study run on its own (run_walk_study), whatever
    order the tasks ran in (only the wall times differ); resume then reuses the finished runs."""
    import tomllib

    from mjgait.studies.experiments.walks import task_cost_order, walk_tasks
    from mjgait.studies.machinery.executors import make_backend
    from mjgait.studies.report.beyond import run_beyond

    gsn = parse_study(tomllib.loads(WALK.replace('measure = "floor_step"', 'measure = "gsn"').replace(
        "crouch_deg = [0.0]", "crouch_deg = [0.0, 10.0, 20.0]").split("steps =")[0]), source="gsn")
    step = parse_study(tomllib.loads(WALK.replace('name = "w"', 'name = "s"')), source="step")
    studies = {"w": gsn, "s": step}
    tasks = walk_tasks(gsn) + walk_tasks(step)
    order = sorted(tasks, key=task_cost_order)
    assert [t["measure"] for t in order] == ["floor_step", "gsn", "gsn", "gsn"]  # the costlier kind first
    assert [t["crouch_deg"] for t in order[1:]] == [20.0, 10.0, 0.0]  # near the edge first

    alone, _ = run_beyond(studies, tmp_path / "alone", workers=1)
    backend = make_backend(workers=2)
    try:
        shared, walls = run_beyond(studies, tmp_path / "shared", workers=2, backend=backend)
        again, walls_again = run_beyond(studies, tmp_path / "shared", workers=2, backend=backend, resume=True)
    finally:
        backend.close()
    for n in studies:
        def strip(res):
            return [{k: v for k, v in r.items() if k != "wall_s"} for r in res["rows"]]

        assert strip(shared[n]) == strip(alone[n]) and len(strip(alone[n])) == len(walk_tasks(studies[n]))
        assert shared[n]["summary"] == alone[n]["summary"]
        assert Path(shared[n]["figure"]).is_file() and (tmp_path / "shared" / n / "results.csv").is_file()
        assert again[n]["wall_s"] == shared[n]["wall_s"] and walls_again[n] == 0.0 < walls[n]
