"""Where stable walking ends, on the walker itself (analytic engine): each edge of the crouch and push-off
sweeps located by continuation and classified, checked against the gaits on either side of it.

Tolerances: an edge is located to a bracket of 1e-8 along the branch; the critical multiplier of a fold or a
flip is then within 1e-3 of +1 or -1 (the Jacobian is formed by central differences with eps 1e-6 on a map
whose noise is ~1e-12, so the multipliers carry ~1e-6 of noise, far inside 1e-3). The gaits on either side are
solved 1e-3 (deg or N s) away from the located value: 1e5 times the location tolerance, and close enough that
the nearest multiplier has moved by only ~1e-2 (a fold's multiplier moves as the square root of the distance).
"""

from __future__ import annotations

import numpy as np
import pytest

from mjgait.engines.registry import get_engine
from mjgait.gait.continuation import find_gait
from mjgait.gait.edges import find_edges
from mjgait.gait.limp import period_two
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import Status

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def crouch_fold():
    # from 26 deg upwards; the range's lower end at 26 deg stops the unstable branch on its way back down
    return find_edges(WalkerParams(crouch_deg=26.0), "crouch_deg", direction=1, p_range=(26.0, 40.0))


def test_crouch_edge_is_a_fold(crouch_fold) -> None:
    st = crouch_fold.stable_edge
    assert st is not None and st.kind == "fold"
    assert abs(st.edge.multiplier - 1.0) < 1e-3
    assert st.edge.tol < 1e-6
    after = [pt for pt in crouch_fold.branch.points if pt.s > st.edge.s]
    assert after and not any(pt.stable for pt in after)  # the branch past the fold is the unstable gait
    assert all(pt.p < st.value for pt in after)  # ... and it turns back: p is extremal at a fold
    below = find_gait(WalkerParams(crouch_deg=st.value - 1e-3))
    assert below.stable
    # the unstable partner just below the fold: same parameters, another fixed point, a multiplier above 1
    partner = crouch_fold.branch.points[-1]
    assert np.max(np.abs(partner.multipliers)) > 1.0
    d = crouch_fold.to_dict()
    assert d["stable_edge"]["kind"] == "fold" and "vanish" in d["stable_edge"]["meaning"]


@pytest.fixture(scope="module")
def pushoff_flip():
    return find_edges(WalkerParams(pushoff_Ns=100.0), "pushoff_Ns", direction=1, p_range=(100.0, 108.0))


def test_pushoff_upper_edge_is_a_period_doubling_with_a_stable_limp(pushoff_flip) -> None:
    st = pushoff_flip.stable_edge
    assert st is not None and st.kind == "period_doubling"
    assert abs(st.edge.multiplier + 1.0) < 1e-3
    assert find_gait(WalkerParams(pushoff_Ns=st.value - 1e-3)).stable
    assert not find_gait(WalkerParams(pushoff_Ns=st.value + 1e-3)).stable
    limp = period_two(WalkerParams(pushoff_Ns=100.0), st, p_range=(100.0, 108.0), samples=4, max_points=30)
    assert limp.found and limp.side == 1  # supercritical: the two-step gait exists past the flip
    rng = limp.stable_range
    assert rng is not None and rng[0] < st.value + 0.1  # stable right from the flip on
    row = limp.rows[-1]
    a, b = row["steps"]
    assert a["step_length_m"] != pytest.approx(b["step_length_m"], abs=1e-4)  # two different steps: a limp


def test_pushoff_lower_edge_is_the_heel_strike_impulse_border() -> None:
    es = find_edges(WalkerParams(pushoff_Ns=17.0), "pushoff_Ns", direction=-1, p_range=(10.0, 17.0))
    st = es.stable_edge
    assert st is not None and st.kind == "border"
    from mjgait.engines import automaton

    # named by the failure status, or by the margin of that status's check where the engine reports margins
    tensile = Status.HEEL_IMPULSE_TENSILE
    names = (tensile, *getattr(automaton, "STATUS_MARGINS", {}).get(tensile, ()))
    assert st.edge.constraint in names and "pull on the floor" in st.to_dict()["meaning"]
    assert find_gait(WalkerParams(pushoff_Ns=st.value + 1e-3)).stable  # the admissible side
    # at the located fixed point the heel-strike impulse is marginal: compressive there, and tensile once the
    # push-off grows by 1e-5 N s at the same state (the impulse changes by ~0.94 N s per N s of push-off)
    eng, v = get_engine("analytic"), st.edge.v
    inside = eng.step(v, WalkerParams(pushoff_Ns=st.value), record=False)
    outside = eng.step(v, WalkerParams(pushoff_Ns=st.value + 1e-5), record=False)
    assert inside.status == Status.OK and outside.status == Status.HEEL_IMPULSE_TENSILE
    margin = (getattr(inside, "margins", None) or {}).get(st.edge.constraint)
    if margin is not None:  # the named margin is zero at the located edge to 1e-6
        assert abs(margin) < 1e-6


@pytest.mark.parametrize("kwargs, match", [
    ({"field_name": "name_nosuch"}, "not a number field"),
    ({"field_name": "crouch_deg", "p_range": (5.0, 5.0)}, "lo < hi"),
    ({"field_name": "crouch_deg", "p_range": (10.0, 20.0)}, "outside the range"),
    ({"field_name": "crouch_deg", "direction": 0}, "direction"),
])
def test_bad_input_is_one_clear_error(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match) as exc:
        find_edges(WalkerParams(), guess=np.zeros(3), **kwargs)
    assert "\n" not in str(exc.value)


def test_zero_step_is_refused() -> None:
    with pytest.raises(ValueError, match="ds"):
        find_edges(WalkerParams(), "crouch_deg", guess=np.zeros(3), ds=0.0, ds_max=0.5)


def test_branch_can_end_a_few_points_past_its_first_edge() -> None:
    es = find_edges(WalkerParams(crouch_deg=27.0), "crouch_deg", direction=1, max_events=1, tail_points=2)
    assert es.branch.end == "max_events" and es.stable_edge.kind == "fold"
    past = [pt for pt in es.branch.points if pt.s > es.stable_edge.edge.s]
    assert len(past) == 3 and not any(pt.stable for pt in past)  # the point past the fold and two more


def test_sweep_names_its_edge_and_skips_past_a_fold(tmp_path) -> None:
    """A crouch sweep: the edge in results.json is the located fold, the values past it are skipped
    without a solve (no failing Newton), and a resumed run gives the same CSV byte for byte."""
    import json

    from mjgait.studies.machinery.files import parse_study
    from mjgait.studies.machinery.runner import run_study

    spec = {"study": {"name": "c", "kind": "sweep"},
            "axis": {"param": "crouch_deg", "start": 26.0, "min": 26.0, "max": 31.0, "step": 1.0, "edge_tol": 0.1}}
    oc = run_study(parse_study(spec), out_dir=tmp_path / "a", workers=1, progress=False)
    edge = next(e for e in oc.edges if e["branch"] == "crouch_deg+")
    assert edge["kind"] == "fold" and abs(edge["multiplier"] - 1.0) < 1e-3
    assert edge["last_stable"] < edge["value"] < edge["first_failed"]
    rows = {r["params"]["crouch_deg"]: r for r in oc.records}
    # the first value past the fold: the fast start from 28 deg gave no stable gait, so the edge was located
    # first (the record carries it) and the value skipped, with no failing Newton solve
    first = rows[edge["first_failed"]]
    assert first["status"] == "skipped" and "beyond the fold" in first["reason"]
    assert first["located"]["kind"] == "fold" and first["located"]["value"] == edge["value"]
    past = [r for c, r in rows.items() if c > edge["first_failed"]]
    assert past and all(r["status"] == "skipped" and "beyond the fold" in r["reason"] for r in past)
    saved = json.loads(oc.json_path.read_text())["edges"]
    assert any(e.get("kind") == "fold" for e in saved)
    again = run_study(parse_study(spec), out_dir=tmp_path / "a", workers=1, progress=False, resume=True)
    assert again.n_solved == 0 and again.csv_path.read_bytes() == oc.csv_path.read_bytes()


def test_report_section_lists_each_located_edge() -> None:
    from types import SimpleNamespace

    from mjgait.studies.report.edges import edges_section

    sweep = SimpleNamespace(kind="sweep", base={}, targets=None)
    grid = SimpleNamespace(kind="grid", base={}, targets=None, axis=SimpleNamespace(param="crouch_deg"))
    fold = {"branch": "crouch_deg+", "param": "crouch_deg", "edge": 28.2, "value": 28.2, "kind": "fold",
            "multiplier": 1.0, "constraint": "", "meaning": "both vanish"}
    results = {"crouch": {"edges": [fold, {"branch": "crouch_deg-", "param": "crouch_deg", "edge": None}]},
               "g": {"edges": [dict(fold, branch="crouch_deg@pushoff_Ns=40+"),
                               {"branch": "crouch_deg@pushoff_Ns=12+", "param": "crouch_deg", "edge": 3.0}]}}
    text = "\n".join(edges_section(["crouch", "g"], {"crouch": sweep, "g": grid}, results, limp=False))
    assert "| crouch | crouch_deg+ | LP (fold) | `crouch_deg` = 28.20000 |" in text
    assert "crouch_deg-" not in text  # a branch without an edge has no row
    assert "g: the stable region's edge in `crouch_deg` at 2 row values: 1 bisected, 1 fold" in text


def test_explorer_edge_is_located_and_named() -> None:
    from mjgait.explore.service import crouch_edge

    e = crouch_edge(40.0, 0.0)
    assert e["kind"] == "fold" and abs(e["multiplier"] - 1.0) < 1e-3 and "vanish" in e["meaning"]
    direct = find_edges(WalkerParams(crouch_deg=26.0), "crouch_deg", direction=1, p_range=(26.0, 40.0),
                        max_events=1, tail_points=2).stable_edge
    assert abs(e["edge_deg"] - direct.value) < 1e-6  # the same fold, reached from another start


def test_a_mode_sequence_border_does_not_end_a_sweep_branch() -> None:
    from mjgait.studies.machinery.points import ends_branch as _ends_branch

    assert _ends_branch({"kind": "fold", "constraint": ""})
    assert _ends_branch({"kind": "border", "constraint": "heel_normal_impulse_Ns"})
    assert not _ends_branch({"kind": "border", "constraint": "knee_strike_lead_s"})  # knee strike after heel strike
    assert not _ends_branch({"kind": "period_doubling", "constraint": ""}) and not _ends_branch(None)
