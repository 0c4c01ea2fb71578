"""The cross-check compares the engines' edges by kind and located value (bisected edges by the bracket rule).

Synthetic edge dicts shaped like results.json's ``edges``: a located edge carries ``kind`` and ``value``
(= ``edge``), a bisected one only ``edge``. The located values are docs/edges.md's (analytic, MuJoCo)."""

import pytest

from mjgait.studies.experiments.crosscheck import EDGE_LIMITS, LOCATED_LIMITS, agreement_tables, compare_edges


def located(branch, param, kind, value, constraint=""):
    return {"branch": branch, "param": param, "last_stable": value - 0.5, "first_failed": value + 0.5, "edge": value,
            "kind": kind, "value": value, "multiplier": 1.0, "constraint": constraint, "meaning": "", "tol": 5e-9}


def bisected(branch, param, value):
    return {"branch": branch, "param": param, "last_stable": value - 0.5, "first_failed": value + 0.5, "edge": value,
            "edge_tol": 0.1, "reason": "not_converged"}


def no_edge(branch, param):
    return {"branch": branch, "param": param, "last_stable": 10.0, "first_failed": None, "edge": None,
            "reason": "stable up to the end of the range"}


def one(ea, em):
    (rec,) = compare_edges([ea] if ea else [], [em] if em else [], "s")
    return rec


@pytest.mark.parametrize("param, kind, a, m", [
    ("crouch_deg", "fold", 28.20644, 28.19754),                 # -0.0089 deg against 0.05
    ("pushoff_Ns", "period_doubling", 103.39826, 103.39770),    # -0.0006 N s against 0.25
    ("hip_k_Nm_per_rad", "fold", 4.57031, 4.57725),             # +0.0069 N m/rad against 0.02
])
def test_same_kind_within_the_limit_passes(param, kind, a, m):
    rec = one(located(f"{param}+", param, kind, a), located(f"{param}+", param, kind, m))
    assert rec["pass"] and rec["basis"] == "located" and rec["why"] == ""
    assert rec["kind.analytic"] == rec["kind.mujoco"] == kind
    assert rec["diff"] == pytest.approx(m - a, abs=1e-12) and rec["limit"] == LOCATED_LIMITS[param]


def test_borders_of_different_checks_compare_by_kind_and_value():
    """The lower push-off edge: the analytic heel impulse turns tensile, MuJoCo's heel reaches its friction cone
    (docs/edges.md); both are borders, located, 0.0943 N s apart against 0.25, each with its own constraint."""
    rec = one(located("pushoff_Ns-", "pushoff_Ns", "border", 15.12692, "heel_normal_impulse_Ns"),
              located("pushoff_Ns-", "pushoff_Ns", "border", 15.22126, "heel_friction_cone_margin_rad"))
    assert rec["pass"] and rec["basis"] == "located" and rec["limit"] == LOCATED_LIMITS["pushoff_Ns"]
    assert rec["constraint.analytic"] == "heel_normal_impulse_Ns"
    assert rec["constraint.mujoco"] == "heel_friction_cone_margin_rad"
    md, _ = agreement_tables([], [{"study": "pushoff", "branch": "pushoff_Ns-", **rec}])
    assert ("| border (heel_normal_impulse_Ns) | border (heel_friction_cone_margin_rad) | 15.12692 | 15.22126 | "
            "+0.09434 |") in md


def test_a_different_kind_fails_even_at_the_same_value():
    rec = one(located("pushoff_Ns+", "pushoff_Ns", "period_doubling", 103.39826),
              located("pushoff_Ns+", "pushoff_Ns", "fold", 103.39826))
    assert not rec["pass"] and "kinds differ" in rec["why"] and rec["diff"] == 0.0


@pytest.mark.parametrize("param", sorted(LOCATED_LIMITS))
def test_a_located_value_beyond_the_limit_fails(param):
    lim = LOCATED_LIMITS[param]
    a = 10.0
    inside = one(located("b", param, "fold", a), located("b", param, "fold", a + 0.9 * lim))
    outside = one(located("b", param, "fold", a), located("b", param, "fold", a - 1.1 * lim))
    assert inside["pass"] and not outside["pass"] and "differ by" in outside["why"]
    # tighter than the bisection rule: 1.1 x the located limit is inside the bracket limit
    assert 1.1 * lim < EDGE_LIMITS[param]


def test_a_bisected_edge_falls_back_to_the_bracket_rule():
    # an edge that one engine's continuation does not locate (as MuJoCo's lower push-off edge was, its corrector
    # stopping at 15.18 N s, before its friction-cone margin named the border): bisected there
    rec = one(located("pushoff_Ns-", "pushoff_Ns", "border", 15.12692, "heel_impulse_tensile"),
              bisected("pushoff_Ns-", "pushoff_Ns", 15.18))
    assert rec["pass"] and rec["basis"] == "bisected" and rec["kind.mujoco"] == "bisected"
    assert rec["limit"] == EDGE_LIMITS["pushoff_Ns"] and rec["diff"] == pytest.approx(15.18 - 15.12692)
    # 0.5 N s is beyond the located limit (0.25) but within the bracket's (1): a pass when bisected
    assert one(bisected("b", "pushoff_Ns", 40.0), located("b", "pushoff_Ns", "fold", 40.5))["pass"]
    far = one(bisected("b", "pushoff_Ns", 40.0), bisected("b", "pushoff_Ns", 41.5))
    assert not far["pass"] and far["basis"] == "bisected" and "bisected values differ" in far["why"]


def test_an_edge_in_one_engine_only_fails_and_none_in_both_passes():
    assert one(no_edge("b", "crouch_deg"), no_edge("b", "crouch_deg"))["pass"]
    rec = one(located("b", "crouch_deg", "fold", 28.2), no_edge("b", "crouch_deg"))
    assert not rec["pass"] and "no edge in the MuJoCo engine" in rec["why"]
    rec = one(None, located("b", "crouch_deg", "fold", 28.2))  # a branch only MuJoCo reports is compared too
    assert not rec["pass"] and "analytic" in rec["why"]


def test_the_table_shows_kinds_values_difference_limit_and_pass():
    edges = (compare_edges([located("crouch_deg+", "crouch_deg", "fold", 28.20644)],
                           [located("crouch_deg+", "crouch_deg", "fold", 28.19754)], "crouch")
             + compare_edges([located("pushoff_Ns-", "pushoff_Ns", "border", 15.12692, "heel_impulse_tensile")],
                             [bisected("pushoff_Ns-", "pushoff_Ns", 15.18)], "pushoff"))
    md, text = agreement_tables([], edges)
    assert "| kind (analytic) | kind (MuJoCo) |" in md
    assert "| crouch | crouch_deg+ | fold | fold | 28.20644 | 28.19754 | -0.0089 | 0.05 deg | yes |" in md
    assert "| border (heel_impulse_tensile) | bisected | 15.12692 | 15.18 | +0.05308 | 1 N s | yes |" in md
    assert "fold vs fold (located)" in text and "border vs bisected (bisected)" in text
