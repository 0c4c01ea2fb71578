"""Continuation, edge location and branch switching on synthetic maps whose bifurcations are known exactly.

Tolerances: every edge is located with ``locate_tol = 1e-8`` (the width of the final bracket along the branch,
which bounds the error in p), so each located p is checked to 1e-8 against the exact value. The maps are
polynomials of degree <= 4, so central differences (relative step 1e-6) are exact up to the O(eps^2 * S''') and
rounding terms, about 1e-10 in the Jacobian: far below 1e-8 in p. Multipliers at an edge are checked to 1e-6:
the Jacobian's 1e-10 error plus the offset of the located point from the exact edge (<= 1e-8 times the
multiplier's slope in p, which is at most 5 here). Fixed points are corrected to a residual of 1e-10 (the
default ``tol``), so states are compared to 1e-8 (the corrector residual over the smallest |1 - multiplier|
plus the location error).
"""

import json
import math

import numpy as np
import pytest

from mjgait.gait.arclength import MapProblem, StepEval, continue_branch
from mjgait.gait.branch_switch import switch_period_doubling

P_TOL = 1e-8  # located p vs the exact edge: the bracket width requested (see the module docstring)
LAM_TOL = 1e-6  # multiplier at a located edge vs its target (+1, -1, |lambda| = 1)
V_TOL = 1e-8  # a fixed point vs its closed form


def logistic(v, r):
    """x -> r x (1 - x): fixed point 1 - 1/r with multiplier 2 - r, first flip at r = 3, the period-2 orbit
    (r + 1 +- sqrt((r - 3)(r + 1))) / (2r) stable up to its own flip at r = 1 + sqrt(6)."""
    return StepEval(r * v * (1.0 - v))


def logistic_jacobian(v, r):
    return np.array([[r * (1.0 - 2.0 * v[0])]]), np.array([v[0] * (1.0 - v[0])])


def fold_map(v, p):
    """(x, y) -> (x + p - x^2, y/2 + x^2): fixed points x = +-sqrt(p), y = 2x^2, multipliers 1 - 2x and 1/2;
    a fold at p = 0 (multiplier +1), stable for x in (0, 1), the x < 0 half unstable (multiplier > 1)."""
    x, y = v
    return StepEval(np.array([x + p - x * x, 0.5 * y + x * x]))


def subcritical_flip(v, p):
    """(x, y) -> (-(1 + p) x - x^3, y/2 + x^2): fixed point 0 with multipliers -(1 + p) and 1/2, a flip at p = 0;
    the period-2 orbit x = +-sqrt(-p), y = -2p exists before the flip (p < 0) and is unstable (subcritical)."""
    x, y = v
    return StepEval(np.array([-(1.0 + p) * x - x ** 3, 0.5 * y + x * x]))


def delayed_logistic(v, r):
    """(x, y) -> (r x (1 - y), x): fixed point x = y = 1 - 1/r, multipliers the roots of l^2 - l + (r - 1):
    a complex pair of modulus sqrt(r - 1) for r > 5/4, on the unit circle at r = 2 with angle pi/3."""
    x, y = v
    return StepEval(np.array([r * x * (1.0 - y), x]))


def delayed_logistic_3d(v, r):
    """The delayed logistic map with a third, contracting coordinate z -> 0.3 z + x^2 (multiplier 0.3): the
    walker's state has 3 components, so the Neimark-Sacker test function is the 3x3 compound's determinant."""
    x, y, z = v
    return StepEval(np.array([r * x * (1.0 - y), x, 0.3 * z + x * x]))


def guarded_map(with_margin):
    """(x, y) -> (x/2 + p, y/2 + x/5) whose guard 1 - x' - 0.3 x'^2 (x' = the next x) must stay positive; the
    step fails where it is negative, with the failure key "lift" (named otherwise than the margin, as the walker's
    failures are). Fixed point x = 2p, so the guard reaches 0 at x_b = (sqrt(2.2) - 1)/0.6, p_b = x_b / 2.
    with_margin=False: the step fails there without reporting any margin (only its admissibility is known)."""

    def step(v, p):
        x, y = v
        xn = 0.5 * x + p
        m = 1.0 - xn - 0.3 * xn * xn
        margins = {"guard": m, "spare": 5.0} if with_margin else {}
        if m < 0.0:
            return StepEval(None, margins, "lift")
        return StepEval(np.array([xn, 0.5 * y + 0.2 * x]), margins)

    return step


def switching_map(v, p):
    """A piecewise-linear map: x -> p - x/2 for x >= 0, p - 3x/2 for x < 0, margin "side" = the next x. Fixed
    points x = p/1.5 (p >= 0, multiplier -1/2) and x = p/2.5 (p < 0, multiplier -3/2): a border at p = 0 where
    the multiplier jumps across -1 without passing through it (a border collision, not a period doubling)."""
    x = v[0]
    xn = p - (0.5 if x >= 0.0 else 1.5) * x
    return StepEval(np.array([xn]), {"side": xn})


def only(events, kind):
    found = [e for e in events if e.kind == kind]
    assert len(found) == 1, [e.to_dict() for e in events]
    return found[0]


def test_fold_located_and_continued_onto_the_unstable_half():
    br = continue_branch(fold_map, [0.5, 0.5], 0.25, p_range=(-1.0, 0.5), ds=0.05, ds_max=0.1, direction=-1)
    fold = only(br.events, "fold")
    assert abs(fold.value) <= P_TOL  # the exact fold is p = 0 ...
    np.testing.assert_allclose(fold.v, [0.0, 0.0], atol=V_TOL)  # ... at v = 0 (the bracket bounds v as well)
    assert abs(fold.multiplier - 1.0) <= LAM_TOL and fold.tol <= P_TOL
    assert br.end == "p_range" and br.points[-1].p == pytest.approx(0.5, abs=1e-14)
    assert min(br.p) >= -P_TOL  # p turned at the fold
    past = [pt for pt in br.points if pt.s > fold.s]
    assert past and all(pt.v[0] < 0 and pt.multipliers[0].real > 1.0 and not pt.stable for pt in past)
    before = [pt for pt in br.points if pt.s < fold.s]
    assert all(pt.stable for pt in before)
    end = br.points[-1]  # the unstable half's closed form at p = 0.5
    np.testing.assert_allclose(end.v, [-math.sqrt(0.5), 1.0], atol=V_TOL)
    assert end.multipliers[0].real == pytest.approx(1.0 + 2.0 * math.sqrt(0.5), abs=LAM_TOL)
    # the unstable half has a neutral saddle at p = 1/4 (multipliers 2 and 1/2, product 1): det(C2(J) - I)
    # vanishes there, but it is no Neimark-Sacker bifurcation, so it is only noted
    assert [e.kind for e in br.events] == ["fold"] and any("no complex pair" in n for n in br.notes)
    json.dumps(br.to_dict())


@pytest.mark.parametrize("hook", [False, True])
def test_flip_and_period_two_branch_of_the_logistic_map(hook):
    prob = MapProblem(logistic, logistic_jacobian if hook else None)
    br = continue_branch(prob, [1.0 - 1.0 / 2.5], 2.5, p_range=(2.5, 3.2), ds=0.05, ds_max=0.1)
    flip = only(br.events, "period_doubling")
    assert abs(flip.value - 3.0) <= P_TOL and abs(flip.multiplier + 1.0) <= LAM_TOL
    assert flip.v[0] == pytest.approx(2.0 / 3.0, abs=V_TOL)
    assert br.stable[br.p < 3.0].all() and not br.stable[br.p > 3.0].any()
    pd = switch_period_doubling(prob, flip, p_range=(2.9, 3.5), ds=0.02, ds_max=0.05)
    r = pd.p
    assert pd.orbit is not None and pd.side == 1 and 3.0 < r < 3.01  # supercritical: the orbit is past r = 3
    root = math.sqrt((r - 3.0) * (r + 1.0))
    exact = sorted([(r + 1.0 - root) / (2 * r), (r + 1.0 + root) / (2 * r)])
    np.testing.assert_allclose(sorted(w[0] for w in pd.orbit), exact, atol=V_TOL)
    assert pd.stable
    second = only(pd.branch.events, "period_doubling")  # the period-2 orbit's own flip
    assert second.period == 2 and abs(second.value - (1.0 + math.sqrt(6.0))) <= P_TOL
    assert abs(second.multiplier + 1.0) <= LAM_TOL
    two = pd.branch
    assert two.stable[two.p < second.value].all() and not two.stable[two.p > second.value].any()
    for pt in two.points:  # every period-2 point is one of the closed-form pair
        root = math.sqrt((pt.p - 3.0) * (pt.p + 1.0))
        near = min(abs(pt.v[0] - (pt.p + 1.0 + sg * root) / (2 * pt.p)) for sg in (1, -1))
        assert near <= V_TOL
    json.dumps(pd.to_dict())


def test_subcritical_flip_switches_to_the_side_before_it():
    br = continue_branch(subcritical_flip, [0.0, 0.0], -0.5, p_range=(-0.5, 0.5), ds=0.05, ds_max=0.1)
    flip = only(br.events, "period_doubling")
    assert abs(flip.value) <= P_TOL and abs(flip.multiplier + 1.0) <= LAM_TOL
    pd = switch_period_doubling(subcritical_flip, flip, p_range=(-0.5, 0.5), ds=0.02, ds_max=0.05)
    assert pd.orbit is not None and pd.side == -1 and pd.p < 0.0 and not pd.stable
    assert pd.branch.end == "p_range" and pd.branch.p[-1] == pytest.approx(-0.5, abs=1e-14)
    for pt in pd.branch.points:
        np.testing.assert_allclose([abs(pt.v[0]), pt.v[1]], [math.sqrt(-pt.p), -2.0 * pt.p], atol=V_TOL)
        assert not pt.stable
    assert pd.branch.events == []


def test_hook_uses_fewer_maps_than_differences():
    counts = []
    for jac in (None, logistic_jacobian):
        br = continue_branch(MapProblem(logistic, jac), [0.6], 2.5, p_range=(2.5, 3.2), ds=0.05, ds_max=0.1)
        counts.append((br.maps, only(br.events, "period_doubling").maps))
    assert counts[1][0] < counts[0][0] and counts[1][1] < counts[0][1]


@pytest.mark.parametrize("case", ["fold", "flip", "neimark_sacker", "border"])
def test_smooth_problem_locates_the_same_edges_in_fewer_maps(case):
    """A map declared smooth (forward differences at the branch points, no fresh Jacobian for a predictor step
    that does not contract) locates each edge to the same tolerances as central differences, in fewer maps."""
    step, v0, p0, rng, direction, kind, exact = {
        "fold": (fold_map, [0.5, 0.5], 0.25, (-1.0, 0.5), -1, "fold", 0.0),
        "flip": (logistic, [1.0 - 1.0 / 2.5], 2.5, (2.5, 3.2), 1, "period_doubling", 3.0),
        "neimark_sacker": (delayed_logistic_3d, [1 / 3, 1 / 3, 1 / 6.3], 1.5, (1.5, 2.3), 1, "neimark_sacker", 2.0),
        "border": (guarded_map(True), [0.0, 0.0], 0.0, (-1.0, 2.0), 1, "border", (math.sqrt(2.2) - 1.0) / 1.2),
    }[case]
    runs = {}
    for smooth in (False, True):
        runs[smooth] = continue_branch(MapProblem(step, smooth=smooth), v0, p0, p_range=rng, ds=0.05, ds_max=0.1,
                                       direction=direction)
    for br in runs.values():
        edge = only(br.events, kind)
        assert abs(edge.value - exact) <= P_TOL
        if kind != "border":
            assert abs(edge.multiplier - 1.0) <= LAM_TOL or abs(edge.multiplier + 1.0) <= LAM_TOL
    assert runs[True].maps < runs[False].maps


@pytest.mark.parametrize("dim", [2, 3])
def test_neimark_sacker_of_the_delayed_logistic_map(dim):
    step, v0 = (delayed_logistic, [1 / 3, 1 / 3]) if dim == 2 else (delayed_logistic_3d, [1 / 3, 1 / 3, 1 / 6.3])
    br = continue_branch(step, v0, 1.5, p_range=(1.5, 2.3), ds=0.05, ds_max=0.1)
    ns = only(br.events, "neimark_sacker")
    assert abs(ns.value - 2.0) <= P_TOL and abs(ns.multiplier - 1.0) <= LAM_TOL
    assert ns.angle == pytest.approx(math.pi / 3.0, abs=LAM_TOL)
    np.testing.assert_allclose(ns.v[:2], [0.5, 0.5], atol=V_TOL)
    assert [e.kind for e in br.events] == ["neimark_sacker"]  # no fold or flip on the way
    assert br.stable[br.p < 2.0].all() and not br.stable[br.p > 2.0].any()


@pytest.mark.parametrize("with_margin", [True, False])
def test_border_where_the_map_fails(with_margin):
    br = continue_branch(guarded_map(with_margin), [0.0, 0.0], 0.0, p_range=(-1.0, 2.0), ds=0.05, ds_max=0.1)
    p_b = (math.sqrt(2.2) - 1.0) / 1.2
    assert br.end == "map failed: lift"
    edge = only(br.events, "border")
    # the margin that went negative in the failed step names the border; without margins, the failure key
    assert edge.constraint == ("guard" if with_margin else "lift")
    assert abs(edge.value - p_b) <= P_TOL and edge.value <= p_b  # located from the admissible side
    assert edge.tol <= P_TOL
    assert edge.multiplier == pytest.approx(0.5, abs=LAM_TOL)  # spectral radius: stable up to the border
    assert br.points[-1].p < p_b and all(br.stable)
    json.dumps(edge.to_dict())


def test_border_collision_is_a_border_not_a_flip():
    ends = {}
    for stop in (True, False):
        br = continue_branch(switching_map, [1.0 / 1.5], 1.0, p_range=(-1.0, 1.0), ds=0.05, ds_max=0.1,
                             direction=-1, stop_at_border=stop)
        edge = only(br.events, "border")
        assert edge.constraint == "side" and abs(edge.value) <= P_TOL
        ends[stop] = br
        assert edge.multiplier == pytest.approx(0.5, abs=LAM_TOL)  # the admissible side's, not a kink's mean
    assert ends[True].end == "border: side" and min(ends[True].p) > 0.0
    cont = ends[False]
    assert cont.end == "p_range" and cont.p[-1] == pytest.approx(-1.0, abs=1e-14)
    assert [e.kind for e in cont.events] == ["border"]
    assert any("not a period_doubling" in n for n in cont.notes)  # det(J + I) jumped sign: noted, not reported
    assert all(pt.multipliers[0].real == pytest.approx(-1.5, abs=LAM_TOL) for pt in cont.points if pt.p < -0.01)
    # entered from the inadmissible side, the border is still reported at its admissible end (margin >= 0)
    back = continue_branch(switching_map, [-0.4], -1.0, p_range=(-1.0, 1.0), ds=0.05, ds_max=0.1)
    edge = only(back.events, "border")
    assert back.end == "border: side" and 0.0 <= edge.value <= P_TOL
    assert edge.multiplier == pytest.approx(1.5, abs=LAM_TOL)  # the last branch point's: the kink is straddled


def test_start_where_the_map_fails_gives_an_empty_branch():
    br = continue_branch(guarded_map(True), [3.0, 0.0], 1.5, p_range=(-1.0, 2.0))
    assert br.points == [] and br.end.startswith("start failed") and "lift" in br.end


def test_period_two_margins_are_the_minimum_over_the_steps():
    prob = MapProblem(switching_map)
    e, states = prob.compose(np.array([0.3]), 0.1, 2)
    x1 = 0.1 - 0.5 * 0.3
    x2 = 0.1 - 1.5 * x1
    assert e.v_next[0] == pytest.approx(x2) and e.margins["side"] == pytest.approx(min(x1, x2))
    assert len(states) == 3 and prob.maps == 2


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"p_range": (1.0, 1.0)}, "p_range must be two finite numbers lo < hi"),
    ({"p_range": (2.0, 1.0)}, "p_range must be two finite numbers lo < hi"),
    ({"ds": 0.0}, "step sizes must satisfy"),
    ({"v0": [math.nan]}, "must be a non-empty finite vector"),
    ({"v0": []}, "must be a non-empty finite vector"),
    ({"p0": math.inf}, "must be a non-empty finite vector"),
    ({"p0": 5.0}, "lies outside p_range"),
    ({"direction": 0}, "direction must be"),
])
def test_bad_input_raises_one_clear_value_error(kwargs, message):
    args = {"v0": [0.6], "p0": 2.5, "p_range": (2.0, 3.0), "ds": 0.01}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        continue_branch(logistic, args.pop("v0"), args.pop("p0"), **args)
