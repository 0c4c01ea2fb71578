"""The explorer's patient panel, boundary curves and MuJoCo cross-check through the JSON API.

One server (a background thread, a free loopback port, one worker process) serves the module.
The patient used throughout is the docs' child (1.30 m, 28 kg, 25 deg crouch) with one lever
(the hip spring), which keeps each fit to seconds.
"""

from __future__ import annotations

import json
import math
import urllib.error
import urllib.request

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the explorer's server needs starlette (pip install 'mjgait[explore]')")
pytest.importorskip("uvicorn", reason="the explorer's server needs uvicorn (pip install 'mjgait[explore]')")

from mjgait import WalkerParams  # noqa: E402
from mjgait.explore.latency import get_json  # noqa: E402

#: the workers warm up (analytic code, MuJoCo's model and one MuJoCo gait); minutes where code compiles
READY_S = 300.0
CHILD = "crouch=25&speed=0.6&step_length=0.45&height=1.3&mass=28"


@pytest.fixture(scope="module")
def served():
    from mjgait.explore.server import ExplorerState, start_in_thread

    state = ExplorerState(workers=1)
    server, th, url = start_in_thread(state=state)
    assert state.pool.wait_ready(READY_S)
    yield url, state
    server.should_exit = True
    th.join(timeout=15)
    state.close()


def _post(url: str, data: bytes, timeout_s: float = 300.0) -> tuple[int, dict]:
    req = urllib.request.Request(url, data=data, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


@pytest.mark.parametrize("qs, words", [
    ("crouch=25&speed=3.5&step_length=0.45&height=1.3&mass=28", "Froude"),  # no walk reaches it
    ("crouch=25&speed=0.6", "step_length is required"),
    ("crouch=25&speed=0.6&step_length=0.45&height=1.3&mass=900", "mass_kg"),
    ("crouch=25&speed=0.6&step_length=0.45&height=1.3", "go together"),
    (f"{CHILD}&engine=opensim", "engine"),
    (f"{CHILD}&target=clearance_mm=abc", "not a number"),
    (f"{CHILD}&levers=hip,magic", "magic"),
    (f"{CHILD}&pushoff=3", "unknown parameter"),
    ("crouch=abc&speed=0.6&step_length=0.45", "must be a number"),
])
def test_patient_bad_input_is_one_line_400_before_any_job(served, qs, words):
    url, state = served
    before = state.pool.stats()["cached"]
    status, body = get_json(f"{url}/api/patient?{qs}")
    assert status == 400 and set(body) == {"error"}, body
    assert words in body["error"] and "\n" not in body["error"]
    assert state.pool.stats()["cached"] == before and state.pool.stats()["queued"] == 0  # nothing was simulated


@pytest.mark.parametrize("name, data, words", [
    ("knee.csv", b"pct,knee_deg\n0,5\n50,10\n120,3\n", "0-100"),  # % cycle outside 0-100
    ("ik.mot", b"Coordinates\ninDegrees=yes\nendheader\ntime\thip_flexion_r\n0\t1\n1\t2\n", "no knee column"),
    ("knee.txt", b"0,5\n100,5\n", "must end in"),
    ("knee.csv", b"", "empty"),
])
def test_a_bad_knee_curve_upload_is_one_line_400(served, name, data, words):
    url, _ = served
    for path in (f"/api/knee-curve?name={name}", f"/api/patient?{CHILD}&levers=hip&knee_name={name}"):
        status, body = _post(url + path, data)
        assert status == 400 and set(body) == {"error"}, (path, body)
        assert words in body["error"] and "\n" not in body["error"], body
        assert "/tmp" not in body["error"]  # the upload's own name, not where the server kept it


@pytest.mark.slow  # two fits and two lever doses: ~15 s idle, ~50 s on two busy cores
def test_patient_fit_and_lever_equal_the_library_and_a_curve_upload_compares(served):
    from mjgait.patient import LEVERS, Patient, fit, interventions

    url, _ = served
    status, body = get_json(f"{url}/api/patient?{CHILD}&levers=hip", timeout_s=600)
    assert status == 200, body
    direct = fit(Patient(25.0, 0.6, 0.45, 1.3, 28.0))
    lever = next(lv for lv in LEVERS if lv.name == "hip flexion spring")
    iv = interventions(direct, levers=(lever,)).to_dicts()
    # the same computation in the worker process: deterministic code, so equal far inside the fit's own
    # tolerance (1e-6 relative on speed and step length); 1e-9 relative catches any other path
    assert body["fit"]["reached"] and direct.reached
    assert body["fit"]["pushoff_Ns"] == pytest.approx(direct.pushoff_Ns, rel=1e-9)
    assert body["fit"]["hip_k_Nm_per_rad"] == pytest.approx(direct.hip_k_Nm_per_rad, rel=1e-9)
    assert [r["lever"] for r in body["interventions"]] == [r["lever"] for r in iv] == ["hip flexion spring"]
    assert body["interventions"][0]["dose"] == pytest.approx(iv[0]["dose"], rel=1e-9)
    assert body["interventions"][0]["reached"] == iv[0]["reached"]
    # what the page draws: the fitted gait (stick figure) at the patient's body, the knee curves
    g = body["gait"]
    assert g["periodic"] and len(g["trajectory"]["hip"]) == len(g["trajectory"]["t_s"])
    assert g["params"]["pushoff_Ns"] == body["fit"]["pushoff_Ns"] and g["speed_m_s"] == pytest.approx(0.6, rel=1e-5)
    assert body["patient"]["height_m"] == pytest.approx(1.3)
    assert len(body["model_curve"]["knee_deg"]) == len(body["reference_curve"]["knee_deg"]) == 101
    assert body["knee_curve"] is None and body["failure"] is None
    # the model's own curve uploaded as CSV: the same fit (cached job), compared with itself. repr() of each
    # value round-trips exactly, so only the resampling's arithmetic is left: far below 1e-3 deg
    mc = body["model_curve"]
    csv_text = "pct,knee_deg\n" + "".join(f"{p!r},{k!r}\n" for p, k in zip(mc["pct"], mc["knee_deg"], strict=True))
    status, up = _post(f"{url}/api/patient?{CHILD}&levers=hip&knee_name=child.csv", csv_text.encode())
    assert status == 200, up
    assert up["cached"] and up["fit"] == body["fit"]
    assert up["knee_curve"]["rms_swing_deg"] < 1e-3 and abs(up["knee_curve"]["peak_diff_deg"]) < 1e-3
    assert up["knee_curve"]["source"] == "child.csv"
    # a curve 5 deg above the model's over the whole cycle: RMS over swing and peak difference 5 deg (to the
    # same 1e-3 deg), timing difference 0
    shifted = "pct,knee_deg\n" + "".join(f"{p!r},{k + 5.0!r}\n" for p, k in zip(mc["pct"], mc["knee_deg"], strict=True))
    status, up = _post(f"{url}/api/patient?{CHILD}&levers=hip&knee_name=shifted.csv", shifted.encode())
    assert status == 200, up
    assert up["knee_curve"]["rms_swing_deg"] == pytest.approx(5.0, abs=1e-3)
    assert up["knee_curve"]["peak_diff_deg"] == pytest.approx(5.0, abs=1e-3)
    assert abs(up["knee_curve"]["peak_timing_diff_pct"]) < 1e-6
    status, curve = _post(f"{url}/api/knee-curve?name=shifted.csv", shifted.encode())
    assert status == 200 and np.allclose(np.subtract(curve["knee_deg"], mc["knee_deg"]), 5.0, atol=1e-9)


def _stable_top(grid: dict, crouch: list[float]) -> list[float | None]:
    return [max((c for c, x in zip(crouch, row, strict=True) if x is not None), default=None)
            for row in grid["delta_kfs_deg"]]


def test_maps_serve_their_boundary_curves(served):
    """The boundary curves beside each map: one located edge per row, inside the grid step where the grid
    puts the edge (the grid is the check), and the shipped row at 40 N s is what boundary() locates today."""
    from mjgait.explore.maps import boundary

    url, _ = served
    status, maps = get_json(f"{url}/api/maps")
    assert status == 200
    step = maps["crouch_deg"][1] - maps["crouch_deg"][0]
    for which in ("pushoff", "hip_k"):
        grid = maps[which]
        rows = grid["boundary"]
        assert [r["row_value"] for r in rows] == grid["values"]
        folds = 0
        for r, top in zip(rows, _stable_top(grid, maps["crouch_deg"]), strict=True):
            assert set(r) >= {"edge_value", "kind", "constraint", "multiplier", "tol"}
            if r["kind"] != "fold":
                continue  # a border ends the smooth branch; the grid's continuation may carry on past it
            assert abs(r["multiplier"] - 1.0) < 1e-2  # a fold: the critical multiplier at +1
            if top is None:
                continue  # the grid's row found no gait to start from (a coarse grid's continuation can fail)
            folds += 1
            # the grid's last stable crouch lies below the located fold, the next grid point beyond it
            assert top <= r["edge_value"] < top + step, (which, r, top)
        assert folds >= len(rows) - 2
    row = next(r for r in maps["pushoff"]["boundary"] if r["row_value"] == 40.0)
    (now,) = boundary("pushoff_Ns", np.array([40.0]))
    # located to the edge finder's tolerance (1e-6 in the parameter); 1e-5 deg leaves room for the start point
    assert now["kind"] == row["kind"] and now["edge_value"] == pytest.approx(row["edge_value"], abs=1e-5)


def test_mujoco_cross_check_is_seeded_from_the_gait_on_screen(served):
    """The cross-check's MuJoCo gait starts from the analytic gait the page shows: the same gait as the
    CLI's MuJoCo run (which solves that analytic gait itself), to MuJoCo's Newton tolerance."""
    from mjgait.gait.continuation import find_gait

    url, _ = served
    status, shown = get_json(f"{url}/api/gait?crouch=14")
    assert status == 200 and shown["periodic"]
    status, body = get_json(f"{url}/api/compare?crouch=14", timeout_s=300)
    assert status == 200 and body["mujoco"]["periodic"], body
    cli = find_gait(WalkerParams(crouch_deg=14.0), engine="mujoco")
    # both solves converge to residual 1e-9 (MuJoCo's newton_tol) from guesses 1e-11 apart: fixed points agree
    # to the Newton tolerance times the map's conditioning; 1e-7 is that with a margin
    assert np.allclose(list(body["mujoco"]["fixed_point"].values()), cli.fixed_point, atol=1e-7)
    assert body["mujoco"]["delta_kfs_deg"] == pytest.approx(cli.measures["delta_kfs_deg"], abs=1e-6)
    assert math.isfinite(body["difference"]["delta_kfs_deg"])


def test_the_seed_is_the_periodic_analytic_gait_or_nothing():
    """The cross-check's seed: the analytic fixed point and Jacobian exactly (as tuples, a job's cache key),
    and no seed from a gait that is not periodic (its last Newton iterate is no fixed point)."""
    from mjgait.explore.service import analytic_seed
    from mjgait.gait.continuation import find_gait

    g = find_gait(WalkerParams(crouch_deg=10.0))
    fp, jac = analytic_seed(g)
    assert np.array_equal(fp, g.fixed_point) and np.array_equal(jac, g.jacobian)
    hash((fp, jac))
    bad = find_gait(WalkerParams(crouch_deg=45.0))  # far past the crouch edge (28.2 deg at 40 N s)
    assert not bad.periodic and analytic_seed(bad) is None


@pytest.mark.slow  # its own server and two workers, one MuJoCo cross-check: ~15 s idle, a minute loaded
@pytest.mark.parametrize("with_bare", [False, True])
def test_bench_explore_start_reports_both_keys(with_bare):
    """Both keys; with a bare-loop timer also the cross-check over the bare loop timed just before it
    (a timer that says 25 ms: one point, so the ratio is that cross-check's time over 25 ms)."""
    from mjgait.explore.latency import bench_explore_start

    out = bench_explore_start(points=(12.0,), bare_ms=(lambda: 25.0) if with_bare else None)
    keys = {"explore_first_gait_ms", "explore_crosscheck_ms"}
    assert set(out) == (keys | {"explore_crosscheck_maps"} if with_bare else keys)
    # positive and finite; an answer that took no time at all would mean it was not measured
    assert all(0.0 < v < 600e3 for v in out.values()), out
    if with_bare:
        assert out["explore_crosscheck_maps"] == pytest.approx(out["explore_crosscheck_ms"] / 25.0, rel=1e-12)
