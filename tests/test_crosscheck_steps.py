"""The cross-check's one-step error at the analytic fixed point (studies/experiments/crosscheck_steps.py):
the fields it adds beside the fixed-point differences and the verdict it gives, on rows made up here and a
stand-in step map with a known error (no engine runs), and once on the real MuJoCo map."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mjgait.studies.experiments.crosscheck import compare_rows
from mjgait.studies.experiments.crosscheck_steps import STEP_LIMIT, add_step_errors, point_params, step_error_table
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import SECTION_NAMES

V_A = np.array([0.3, -1.4, -0.8])


def _row(crouch: float, dkfs: float, lam: float, v: np.ndarray) -> dict:
    r = {"crouch_deg": crouch, "pushoff_Ns": 40.0, "hip_k_Nm_per_rad": 0.0, "status": "ok",
         "delta_kfs_deg": dkfs, "peak_knee_flexion_deg": dkfs + crouch, "foot_clearance_mm": 1.0,
         "speed_m_s": 0.8, "floquet_abs": [lam, 0.1, 0.05]}
    r.update({f"fixed_point.{n}": float(x) for n, x in zip(SECTION_NAMES, v, strict=True)})
    return r


class StandIn:
    """A step map S(v) = v + d, with d chosen per crouch: the one-step error at any fixed point is d."""

    def __init__(self, errors: dict[float, np.ndarray]) -> None:
        self.errors = errors
        self.calls: list[tuple[np.ndarray, WalkerParams]] = []

    def step(self, v, params, record=True):
        self.calls.append((np.array(v), params))
        return SimpleNamespace(v_end=np.asarray(v) + self.errors[params.crouch_deg])


@pytest.fixture
def points():
    small = np.array([1e-5, -2e-4, 1e-4])
    big = np.array([0.0, 3 * STEP_LIMIT, 0.0])
    # crouch 0: interior (λ 0.3, agrees); crouch 5: λ 0.9, ΔKFS 0.1° off but a small step error;
    # crouch 10: the step map itself is off
    rows_a = [_row(0.0, 30.0, 0.3, V_A), _row(5.0, 30.0, 0.9, V_A), _row(10.0, 30.0, 0.3, V_A)]
    shift = np.array([0.0, 2e-3, 0.0])
    rows_m = [_row(0.0, 30.01, 0.3, V_A + 1e-4), _row(5.0, 30.1, 0.9, V_A + shift), _row(10.0, 30.01, 0.3, V_A)]
    pts = compare_rows(rows_a, rows_m, "crouch")
    eng = StandIn({0.0: small, 5.0: small, 10.0: big})
    add_step_errors(pts, rows_a, rows_m, SimpleNamespace(base={"hip_k_Nm_per_rad": 0.0}), engine=eng)
    return {p["crouch_deg"]: p for p in pts}, eng


def test_step_error_is_the_map_at_the_analytic_fixed_point(points):
    pts, eng = points
    assert len(eng.calls) == 3
    for v, params in eng.calls:
        np.testing.assert_array_equal(v, V_A)  # started at the analytic fixed point, not MuJoCo's
        assert params.pushoff_Ns == 40.0
    p = pts[0.0]
    assert p["step_error"] == pytest.approx(2e-4, rel=1e-9)  # the largest |component|
    assert p[f"step_error.{SECTION_NAMES[1]}"] == pytest.approx(-2e-4, rel=1e-9)
    assert p["fixed_point_diff"] == pytest.approx(1e-4, rel=1e-9)


def test_amplification_and_verdicts(points):
    pts, _ = points
    assert pts[0.0]["verdict"] == "within" and pts[0.0]["step_pass"]
    a = pts[5.0]
    assert a["amplification"] == pytest.approx(10.0, rel=1e-12)  # 1 / (1 - 0.9)
    assert a["predicted_fixed_point_diff"] == pytest.approx(10.0 * 2e-4, rel=1e-9)
    assert not a["pass"] and a["step_pass"] and a["verdict"] == "amplified"
    b = pts[10.0]
    assert b["pass"] and not b["step_pass"] and b["verdict"] == "step error"


def test_table_names_the_worst_step_error_and_the_amplified_points(points):
    pts, _ = points
    md = step_error_table(list(pts.values()))
    assert f"| crouch | 3 | {3 * STEP_LIMIT:.3g} |" in md  # the worst step error (crouch 10) and its count
    assert "amplified" in md and "0.9000" in md  # the amplified point, with its λ


def test_no_fixed_point_gives_nan_and_fails_the_step_limit():
    ra = _row(0.0, 30.0, 0.3, V_A)
    ra[f"fixed_point.{SECTION_NAMES[0]}"] = math.nan
    pts = compare_rows([ra], [_row(0.0, 30.0, 0.3, V_A)], "crouch")
    add_step_errors(pts, [ra], [_row(0.0, 30.0, 0.3, V_A)], SimpleNamespace(base={}), engine=StandIn({}))
    assert math.isnan(pts[0]["step_error"]) and not pts[0]["step_pass"]


def test_real_mujoco_step_error_is_inside_the_limit_at_the_nominal_gait():
    # the nominal gait (crouch 0, 40 N s, k 0) is interior: its one-step error sets the scale of STEP_LIMIT
    # (about 3.5e-4 at dt 1e-4), so it must be within it
    from mjgait.gait.continuation import find_gait

    study = SimpleNamespace(base={})
    rec = {"crouch_deg": 0.0, "pushoff_Ns": 40.0, "hip_k_Nm_per_rad": 0.0}
    ga = find_gait(point_params(study, rec), engine="analytic")
    row = _row(0.0, ga.measures["delta_kfs_deg"], float(np.max(np.abs(ga.floquet))), ga.fixed_point)
    pts = compare_rows([row], [row], "crouch")
    add_step_errors(pts, [row], [row], study)
    assert 1e-6 < pts[0]["step_error"] < STEP_LIMIT / 2


def test_run_crosscheck_reports_the_step_errors(tmp_path, monkeypatch):
    # the wiring of run_crosscheck: every compared point gets its step error, agreement.md the table
    import mjgait.engines.mujoco.engine as me
    import mjgait.studies.experiments.crosscheck as cc
    import mjgait.studies.machinery.catalog as cat

    rows_a = [_row(0.0, 30.0, 0.3, V_A), _row(5.0, 30.0, 0.9, V_A)]
    rows_m = [_row(0.0, 30.01, 0.3, V_A), _row(5.0, 30.1, 0.9, V_A)]
    study = SimpleNamespace(name="crouch", kind="sweep", base={}, pushoff_direction="hip")
    monkeypatch.setattr(cat, "find_study", lambda name: study)
    import mjgait.studies.experiments.paired as paired

    monkeypatch.setattr(paired, "run_pairs",
                        lambda sts, out, **kw: [{"analytic": (rows_a, []), "mujoco": (rows_m, [])} for _ in sts])
    monkeypatch.setattr(me, "MujocoEngine", lambda: StandIn({0.0: np.full(3, 1e-4), 5.0: np.full(3, 1e-4)}))
    res = cc.run_crosscheck(tmp_path, studies=["crouch"])
    assert [p["verdict"] for p in res["points"]] == ["within", "amplified"]
    md = (tmp_path / "agreement.md").read_text()
    assert "one-step error" in md and "amplified" in md
    assert "step_error" in (tmp_path / "points.csv").read_text().splitlines()[0]


@pytest.mark.parametrize(("step_pass", "code"), [(True, 0), (False, 1)])
def test_crosscheck_exit_status_counts_the_step_error(monkeypatch, step_pass, code):
    import argparse

    from mjgait.cli import crosscheck as cli

    res = {"points": [{"pass": True, "step_pass": step_pass}], "edges": [], "markdown": ""}
    monkeypatch.setattr(cli, "run_crosscheck", lambda *a, **k: res)
    a = argparse.Namespace(out="x", only=None, grids=False, workers=1, no_progress=True)
    assert cli._crosscheck(a) == code
