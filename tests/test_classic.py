"""The classic passive walkers on a slope (docs/classic.md): slope, straight legs, point feet, presets.

Published values compared (tolerances justified at each test):

* compass gait (Goswami, Thuilot and Espiau 1998): first period doubling at a slope of 4.37 deg, the
  second at 4.9 deg;
* simplest walking model (Garcia et al. 1998): the period-one gait is stable up to 0.0151 rad.
"""

import math
import subprocess
import sys

import numpy as np
import pytest
from engine_limits import assert_measures_agree

from mjgait.engines.registry import get_engine
from mjgait.gait.continuation import find_gait
from mjgait.gait.edges import find_edges
from mjgait.gait.solve import solve_gait
from mjgait.walker.geometry import model_arrays
from mjgait.walker.params import ParamError, WalkerParams
from mjgait.walker.presets import COMPASS_FOOT_KG, POINT_FOOT_M

preset = WalkerParams.preset


def test_level_ground_gravity_is_exact():
    """At slope 0 the gravity vector is exactly (0, -g): no sin(0)/cos(0) products."""
    p = WalkerParams()
    assert p.gravity_forward_m_s2 == 0.0 and p.gravity_down_m_s2 == p.gravity_m_s2 == 9.81
    sc = model_arrays(p).scalars[0]
    assert sc["gravity_forward_m_s2"] == 0.0 and sc["gravity_m_s2"] == 9.81
    s = WalkerParams(slope_deg=2.0)
    assert s.gravity_forward_m_s2 == pytest.approx(9.81 * math.sin(math.radians(2.0)), rel=1e-15)


def test_level_ground_step_bit_for_bit():
    """slope_deg = 0 (and -0.0, and straight_leg False) leaves the nominal step map bit for bit; any slope
    changes it (the test can fail: a slope of 1e-6 deg moves the step's end). The stored fixed point is the
    tree's before the slope existed, recorded on one machine: numba compiles for the host CPU, and on another
    CPU its last bits moved (by 1.9e-15 rad/s), so it is compared to 1e-13; the comparisons within this run
    are exact."""
    g = find_gait(WalkerParams())
    # the nominal fixed point of the tree before the slope existed
    assert g.fixed_point.tolist() == pytest.approx([0.35808861082566323, -1.4505850268387277, -0.8232546211125835],
                                                   abs=1e-13)
    eng = get_engine("analytic")
    v = g.fixed_point
    ref = eng.step(v, WalkerParams(), record=False).v_end
    for p in (WalkerParams(slope_deg=0.0), WalkerParams(slope_deg=-0.0), WalkerParams(straight_leg=False)):
        assert np.array_equal(eng.step(v, p, record=False).v_end, ref)
        assert np.array_equal(find_gait(p).fixed_point, g.fixed_point)
    assert not np.array_equal(eng.step(v, WalkerParams(slope_deg=1e-6), record=False).v_end, ref)


def test_slope_supplies_energy():
    """Downhill the walker gains energy: at the nominal fixed point, a 1 deg slope speeds the step up."""
    eng = get_engine("analytic")
    v = find_gait(WalkerParams()).fixed_point
    flat = eng.step(v, WalkerParams(), record=False)
    down = eng.step(v, WalkerParams(slope_deg=1.0), record=False)
    assert down.v_end[1] < flat.v_end[1]  # the stance leg rotates faster (rad/s, negative forward)


@pytest.mark.parametrize("kw, words", [
    ({"slope_deg": 31.0}, "slope_deg = 31 is out of range"),
    ({"slope_deg": -30.5}, "slope_deg = -30.5 is out of range"),
    ({"straight_leg": True, "crouch_deg": 5.0}, "a straight-leg walker has no crouch"),
    ({"pushoff_Ns": 0.0}, "pushoff_Ns = 0 is allowed on a downhill slope only"),
    ({"pushoff_Ns": 0.0, "slope_deg": -1.0}, "pushoff_Ns = 0 is allowed on a downhill slope only"),
    ({"straight_leg": "yes"}, "straight_leg must be true or false"),
    ({"straight_leg": True, "knee_omega0_rad_s": 1.0}, "a straight-leg walker's swing knee never unlocks"),
])
def test_bad_input_one_line(kw, words):
    with pytest.raises(ParamError) as err:
        WalkerParams(**kw)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_zero_pushoff_downhill_allowed():
    assert WalkerParams(pushoff_Ns=0.0, slope_deg=1.0).pushoff_Ns == 0.0


def test_presets_and_bad_presets():
    c = preset("compass")
    assert c.straight_leg and c.pushoff_Ns == 0.0 and c.leg_length_m == 1.0 and c.foot_radius_m == POINT_FOOT_M
    assert c.total_mass_kg == pytest.approx(20.0 + 2 * COMPASS_FOOT_KG, abs=1e-6)  # two 1e-2 kg point feet
    assert WalkerParams.preset("compass", slope_deg=4.0).slope_deg == 4.0
    s = preset("simplest", beta=0.01)
    assert s.foot_mass_kg == 0.01 and s.upper_body_mass_kg == 1.0
    for name, kw, words in (("nope", {}, "unknown preset 'nope'"), ("compass", {"beta": 0.1}, "beta is a parameter"),
                            ("compass", {"crouch_deg": 5.0}, "no crouch"), ("compass", {"slope_deg": 40.0}, "out of"),
                            ("compass", {"nope": 1.0}, "unknown walker parameter")):
        with pytest.raises(ParamError, match=words):
            preset(name, **kw)


@pytest.mark.parametrize("args, words", [
    (["--preset", "nope"], "unknown preset"), (["--slope", "31"], "slope_deg = 31 is out of range"),
    (["--preset", "compass", "--crouch", "5"], "a straight-leg walker has no crouch"),
])
def test_cli_bad_input_exit_2(args, words):
    r = subprocess.run([sys.executable, "-m", "mjgait", "run", *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert words in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def compass_gait():
    g = find_gait(preset("compass"))
    assert g.periodic and g.stable
    return g


def test_compass_gait_at_3_deg(compass_gait):
    """The compass gait at 3 deg: the swing knee stays locked from the start (a straight leg), the point foot
    scuffs the floor in mid-swing (allowed) and the step ends in heel strike with the swing leg ahead."""
    r = compass_gait.step
    names = [e[0] for e in r.events]
    assert names[0] == "knee_strike" and r.events[0][1] == 0.0 and names[-1] == "heel_strike"
    assert "scuff" in names
    assert compass_gait.measures["energy_J"]["knee_strike_loss"] == 0.0


def test_compass_first_period_doubling(compass_gait):
    """Published 4.37 deg (Goswami et al. 1998, read from their bifurcation diagram to two decimals). Ours:
    4.37079 deg with the preset's 1e-2 kg feet (4.39142 deg with 1e-9 kg feet). Tolerance 0.05 deg: the
    published value's last digit (0.01 deg) plus the model's departures from the ideal compass (a 1e-4 m
    rolling foot; the feet's mass, which moves the period doubling by 0.021 deg between the two)."""
    es = find_edges(compass_gait.params, "slope_deg", direction=1, p_range=(3.0, 6.0), guess=compass_gait.fixed_point,
                    ds_max=0.25, with_gaits=False)
    pd = [e for e in es.edges if e.kind == "period_doubling"]
    assert pd, es.branch.notes
    assert abs(pd[0].value - 4.37) <= 0.05, pd[0].value


@pytest.mark.slow
def test_compass_second_period_doubling():
    """Published 4.9 deg (the two-step gait's own period doubling). Ours: 4.89297 deg (4.91463 deg with
    1e-9 kg feet). Tolerance 0.05 deg, as for the first (the published value has one decimal, so 0.05 is
    its rounding; the feet move it by 0.021 deg)."""
    from mjgait.gait.limp import period_two

    p = preset("compass")
    g = solve_gait(p, np.array([0.271, -1.09, -0.377]), engine="analytic")
    es = find_edges(p, "slope_deg", direction=1, p_range=(3.0, 6.0), guess=g.fixed_point, ds_max=0.25,
                    with_gaits=False)
    flip = next(e for e in es.edges if e.kind == "period_doubling")
    lb = period_two(p, flip, p_range=(3.0, 6.0), samples=4, ds_max=0.1)
    pd2 = [e for e in lb.edges if e.kind == "period_doubling"]
    assert lb.found and pd2
    assert abs(pd2[0].value - 4.9) <= 0.05, pd2[0].value


def test_simplest_fixed_point_matches_garcia():
    """Garcia et al. 1998 at gamma = 0.009 rad: theta* = 0.20031 rad, theta_dot* = -0.19983 (in units of
    sqrt(g/l)). Ours with beta = 1e-3: 0.20018, -0.19992; tolerance 1e-3 rad and 1e-3 (the gait moves by
    order beta = 1e-3 from the beta -> 0 limit)."""
    p = preset("simplest")
    eng = get_engine("analytic")
    v = np.array([0.2003, -0.19983 * math.sqrt(9.81), -0.577])
    for _ in range(100):  # the gait is stable (|multipliers| 0.58): iterate onto it, then Newton
        v = eng.step(v, p, record=False).v_end
    g = solve_gait(p, v, engine=eng, tol=1e-9)
    assert g.periodic and g.stable, g.reason
    assert abs(g.fixed_point[0] - 0.20031) <= 1e-3
    assert abs(g.fixed_point[1] / math.sqrt(9.81) + 0.19983) <= 1e-3


def test_simplest_stability_limit():
    """Garcia et al. 1998: the period-one gait is stable for 0 < gamma < 0.0151 rad, then period doubles.
    Ours (beta = 1e-3): 0.014938 rad, from the gait find_gait gives at the preset's slope and the engine's
    default tolerances. Tolerance 3e-4 rad (2 %): the published value is the beta -> 0 limit, ours has
    beta = 1e-3 (the gait moves by order beta) and a 1e-4 m rolling point foot."""
    p = preset("simplest")
    g = find_gait(p)
    assert g.periodic and g.stable, g.reason
    es = find_edges(p, "slope_deg", direction=1, p_range=(p.slope_deg, 1.5), guess=g.fixed_point, ds=0.01,
                    ds_max=0.05, with_gaits=False)
    pd = [e for e in es.edges if e.kind == "period_doubling"]
    assert pd, es.branch.notes
    assert abs(math.radians(pd[0].value) - 0.0151) <= 3e-4, math.radians(pd[0].value)


def test_simplest_step_map_round_off():
    """The straight leg's swing knee never unlocks (no knee torque for a lock to cancel): at the simplest
    walker's fixed point the step map repeats the state to round-off. Bound 1e-11 rad, rad/s: two
    orders above the 1e-13 measured, two below the 1e-9 that the cancelled 1e3 M g L torque left."""
    p = preset("simplest")
    g = find_gait(p)
    eng = get_engine("analytic")
    v = g.fixed_point
    for _ in range(3):
        w = eng.step(v, p, record=False).v_end
        assert np.max(np.abs(w - v)) < 1e-11
        v = w
    assert all(name != "knee_peak" for name, _ in g.step.events)  # the knee never moved


@pytest.mark.slow  # about 10 s of CPU, 30 s on the shared machine: a subprocess runs the whole sweep
def test_simplest_sweep(tmp_path):
    """sweeps/simplest_slope.toml from the command line: the march from the preset's 0.009 rad finds the
    period-one gait stable up to a located period doubling within 3e-4 rad of Garcia's 0.0151 rad (as
    test_simplest_stability_limit), and writes the bifurcation diagram."""
    import json

    out = tmp_path / "s"
    r = subprocess.run([sys.executable, "-m", "mjgait", "sweep", "simplest_slope", "--out", str(out), "--workers",
                        "1", "--no-progress"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    edges = json.loads((out / "results.json").read_text())["edges"]
    up = [e for e in edges if e["branch"] == "slope_deg+"]
    assert up and up[0]["kind"] == "period_doubling"
    assert abs(math.radians(up[0]["edge"]) - 0.0151) <= 3e-4, up[0]["edge"]
    assert (out / "simplest_slope_bifurcation.png").stat().st_size > 0


@pytest.mark.slow
def test_simplest_walking_limit():
    """Garcia et al. 1998: past the period doublings the simplest walker walks chaotically and, past
    gamma of about 0.019 rad, not at all. Here the walker is walked 300 steps at each slope, its state
    carried from the slope before (a slowly steepening ramp, from the period-one gait at 0.009 rad): it
    walks at 0.0186 rad (a long non-repeating sequence of steps) and has fallen by 0.0194 rad (we measured
    it walking to 0.0188 and falling at 0.0190). Tolerance: +-4e-4 rad around 0.019, the published value's
    "about" and our slope grid of 2e-4 rad."""
    from mjgait.gait.passive import walking_limit

    p0 = preset("simplest")
    slopes = np.concatenate([np.arange(0.0095, 0.0150, 0.0005), np.arange(0.0150, 0.0196, 0.0002)])
    w = walking_limit(p0, find_gait(p0).fixed_point, slopes, get_engine("analytic"))
    walked = w["walked"]
    assert w["fell"] is not None and w["why"] == "stance_foot_lift", w
    assert dict(w["distinct"])[slopes[0]] == 1  # a period-one gait at the start
    assert walked is not None and walked >= 0.019 - 4e-4, walked
    assert walked < 0.019 + 4e-4, walked  # it falls within the grid
def test_compass_sweep_is_the_preset():
    """sweeps/compass_slope.toml is the compass preset swept in slope_deg from 3 deg (a zero push-off is
    checked at the axis start, where the slope is downhill)."""
    from mjgait.studies.machinery.files import SWEEPS_DIR, load_study

    st = load_study(SWEEPS_DIR / "compass_slope.toml")
    assert st.axis.param == "slope_deg" and st.axis.start == 3.0 and st.axis.min > 0.0
    assert WalkerParams(**st.base, slope_deg=st.axis.start) == preset("compass")


def test_mujoco_gravity_tilted():
    """MuJoCo (x forward, z up): opt.gravity = (g sin s, 0, -g cos s); exactly (0, 0, -g) on level ground."""
    from mjgait.engines.mujoco.model import build_spec

    assert build_spec(WalkerParams(), scene=False).option.gravity.tolist() == [0.0, 0.0, -9.81]
    s = math.radians(2.0)
    g = build_spec(WalkerParams(slope_deg=2.0), scene=False).option.gravity
    assert np.allclose(g, [9.81 * math.sin(s), 0.0, -9.81 * math.cos(s)], rtol=1e-15, atol=0.0)


@pytest.mark.slow
@pytest.mark.parametrize("p", [WalkerParams(slope_deg=1.0, pushoff_Ns=35.0, hip_k_Nm_per_rad=3.0), preset("compass")],
                         ids=["slope_pushoff_hip", "compass"])
def test_slope_gait_both_engines(p):
    """A slope with the model's own push-off and hip spring, and the compass gait at 3 deg: MuJoCo's gait is
    the analytic one within the cross-engine limits of tests/test_cross_engine.py (1 % on speed, step length
    and frequency, 1 deg on dKFS, 1 mm on clearance, 5 % or 1e-3 J on each energy: the compass's push-off and
    knee terms are 0 in one engine and round-off in the other), both stable; the compass's Floquet
    multipliers within 0.01 (measured 1.1e-4 apart: MuJoCo's first-order time-step error)."""
    an = find_gait(p, engine="analytic")
    mj = find_gait(p, engine="mujoco")
    assert an.periodic and an.stable, an.reason
    assert mj.periodic and mj.stable, mj.reason
    assert_measures_agree(an.measures, mj.measures, energy_rel=5e-2, energy_abs=1e-3)
    if p.straight_leg:
        assert np.allclose(np.sort(np.abs(mj.floquet)), np.sort(np.abs(an.floquet)), atol=1e-2)


def test_classic_report_section_shows_published_beside_ours():
    """The report's "Classic walkers" section: each published value (classic_references.toml) beside ours,
    and "within" says whether ours is inside the tolerance (a value 0.03 deg off is within 0.05 deg, one 0.5 deg
    off is not: the test fails if the comparison is dropped). No simulation: the compass rows from a fake
    results dict without a fixed point at the edge (so no two-step branch is followed) and MuJoCo off."""
    from mjgait.studies.machinery.files import SWEEPS_DIR, load_study
    from mjgait.studies.report.classic import classic_section, references

    refs = references()
    pd = refs["compass_first_period_doubling"]
    st = {"compass_slope": load_study(SWEEPS_DIR / "compass_slope.toml")}
    start = {"branch": "start", "fixed_point.shank_st_rad": 0.27, "floquet_abs": [0.58, 0.58, 0.13]}
    for off, within in ((0.03, "yes"), (0.5, "no")):
        res = {"compass_slope": {"rows": [start], "wall_s": 1.0, "edges": [
            {"branch": "slope_deg+", "kind": "period_doubling", "value": pd["value"] + off}]}}
        L = classic_section(["compass_slope"], st, res, mujoco=False, kneed=False)
        row = next(line for line in L if line.startswith(f"| {pd['what']} |"))
        assert f"{pd['value']:g} deg" in row and f"{pd['value'] + off:.6g} deg" in row
        assert row.split("|")[6].strip() == within
    assert classic_section(["crouch"], {}, {}) == []


def test_compass_gait_near_its_period_doubling(compass_gait):
    """find_gait of the compass at 4.25 deg (0.12 deg below its first period doubling) gives the stable
    period-one gait: the one reached by continuing the 3 deg gait in slope (slope_walk), to Newton's
    tolerance (1e-8 on the state: both are solves of the same fixed point to a residual of 1e-10). The
    push-off walker's branch alone, continued to a push-off of 0 at this slope, reaches an unstable gait."""
    from mjgait.gait.passive import slope_walk

    p = preset("compass", slope_deg=4.25)
    g = find_gait(p)
    assert g.periodic and g.stable, g.reason
    ref = slope_walk(p, compass_gait, lambda q, v: solve_gait(q, v, engine="analytic"))
    assert ref is not None and ref.stable
    assert np.allclose(g.fixed_point, ref.fixed_point, rtol=0.0, atol=1e-8)


def test_paper_runs_the_classic_walkers_only_when_asked() -> None:
    """``mjgait paper`` reproduces the paper: the classic walkers' slope studies (minutes, both engines) join it
    with ``--classic`` or when ``--only`` names them, never by default."""
    from mjgait.studies.report.paper import CLASSIC_STUDIES, _choose

    default, _, _ = _choose(None, True)
    asked, _, _ = _choose(None, True, classic=True)
    named, _, _ = _choose(["compass_slope"], True)
    assert not set(CLASSIC_STUDIES) & set(default)
    assert set(CLASSIC_STUDIES) <= set(asked)
    assert named == ["compass_slope"]


def test_mujoco_two_step_compass_gait():
    """MuJoCo has the compass's two-step gait (a limp) between its period doublings: at 4.5 deg, Newton on two
    steps (the arclength corrector at a fixed slope, period 2) from the analytic limp converges in MuJoCo to an
    orbit whose two steps differ (the limp, not the period-one gait, which is also a fixed point of two steps),
    stable, next to the analytic one. The seed: the analytic step map iterated at 4.5 deg from near the period-one
    gait of 4.25 deg (the limp attracts, |multipliers| 0.37). Bounds: the two section states differ by 0.05
    (measured); a fall back onto the period-one orbit would leave 1e-10, so > 1e-2 tells them apart. MuJoCo's
    orbit within 2e-3 of the analytic (measured 3.2e-4; its period-one gait is 1.5e-4 rad apart, and the limp's
    amplitude grows as the root of the distance to the flip, which MuJoCo puts 0.0022 deg later), its
    multipliers' moduli within 0.05 (measured 0.387, 0.211 against 0.375, 0.218)."""
    from mjgait.gait.arclength import MapProblem, continue_branch
    from mjgait.gait.edges import WalkerMap

    p = preset("compass", slope_deg=4.5)
    an = get_engine("analytic")
    v = np.array([0.3078, -1.1518, -0.1641])
    for _ in range(80):
        v = an.step(v, p, record=False).v_end
    orbits = {}
    for name in ("analytic", "mujoco"):  # MuJoCo from the analytic orbit
        prob = MapProblem(WalkerMap(p, "slope_deg", get_engine(name)))
        br = continue_branch(prob, v, 4.5, p_range=(4.4, 4.6), period=2, max_points=1, detect=False)
        assert br.points, (name, br.end)
        pt = br.points[0]
        partner = prob.evaluate(pt.v, pt.p, 1).v_next
        assert pt.stable and np.max(np.abs(partner - pt.v)) > 1e-2, name
        orbits[name] = pt
        v = pt.v
    a, m = orbits["analytic"], orbits["mujoco"]
    assert np.max(np.abs(m.v - a.v)) <= 2e-3
    assert np.allclose(np.sort(np.abs(m.multipliers)), np.sort(np.abs(a.multipliers)), rtol=0.0, atol=0.05)


def test_walking_limit_carries_on():
    """walking_limit returns the last state reached: a walk split in two (the second part from the first's
    ``v``) is the walk in one, bit for bit (the same steps in the same order); ``steps`` may differ per part."""
    from mjgait.gait.passive import passive_start, walking_limit

    p = preset("simplest")
    eng = get_engine("analytic")
    v0 = passive_start(p, eng)
    slopes = np.array([0.0095, 0.0100, 0.0105])
    whole = walking_limit(p, v0, slopes, eng, steps=20, tail=10)
    a = walking_limit(p, v0, slopes[:1], eng, steps=20, tail=10)
    b = walking_limit(p, a["v"], slopes[1:], eng, steps=20, tail=10)
    assert np.array_equal(b["v"], whole["v"]) and a["distinct"] + b["distinct"] == whole["distinct"]
    assert not np.array_equal(a["v"], whole["v"])  # the second part moved on
    short = walking_limit(p, a["v"], slopes[1:], eng, steps=5, tail=5)
    assert not np.array_equal(short["v"], b["v"])


@pytest.mark.slow  # 9 s unloaded, 17 s under load: the analytic flip located, then the two-step branch
def test_period_two_mujoco_settings_analytic():
    """The settings the report gives period_two in MuJoCo (seed 1e-2 off the flip, arclength steps of at most
    0.02, ended past the first edge) find, in the analytic engine, the second period doubling the defaults
    find: within 1e-6 deg (measured 9e-9: both locate it to the continuation's locate tolerance), the branch
    leaving on the steeper side and ending at that edge ("max_events") instead of the end of the range."""
    from mjgait.gait.limp import period_two
    from mjgait.studies.report.classic import MUJOCO_SWITCH

    p = preset("compass")
    g = solve_gait(p.replace(slope_deg=4.25), np.array([0.3078, -1.1518, -0.1641]), engine="analytic")
    es = find_edges(g.params, "slope_deg", direction=1, p_range=(4.25, 6.0), guess=g.fixed_point, ds_max=0.05,
                    with_gaits=False, max_events=1)
    flip = next(e for e in es.edges if e.kind == "period_doubling")
    pd2 = {}
    for name, kw in (("mujoco settings", MUJOCO_SWITCH), ("defaults", {"ds_max": 0.1})):
        lb = period_two(p, flip, p_range=(3.0, 6.0), samples=4, **kw)
        assert lb.found and lb.side == 1, name
        pd2[name] = next(e.value for e in lb.edges if e.kind == "period_doubling")
        if "max_events" in kw:
            assert lb.end == "max_events"
    assert abs(pd2["mujoco settings"] - pd2["defaults"]) <= 1e-6, pd2


@pytest.mark.slow  # 7 s unloaded, 50 s on the shared machine under load: an analytic walk of about 4000 steps
def test_mujoco_ramp_schedule_analytic():
    """The report's MuJoCo ramp (60 steps a slope up to 0.0171 rad, 300 from there, from the gait at the simplest
    sweep's last stable slope) in the analytic engine falls where its walk of 300 steps a slope from 0.009 rad
    does (test_simplest_walking_limit: within 4e-4 rad of 0.019), on the stance foot lifting, after walking a
    two-step gait at 0.0170 rad: the shorter settling does not move the limit."""
    from mjgait.studies.report.classic import mujoco_ramp

    g = find_gait(preset("simplest", slope_deg=0.816))
    assert g.periodic and g.stable, g.reason
    w = mujoco_ramp(g, get_engine("analytic"))
    assert w["fell"] is not None and w["why"] == "stance_foot_lift", w
    assert abs(w["fell"] - 0.019) <= 4e-4 and w["walked"] < w["fell"]
    assert dict((round(s, 4), n) for s, n in w["distinct"])[0.017] == 2


def test_classic_report_mujoco_column(monkeypatch):
    """The report's MuJoCo column carries the compass's second period doubling (period_two from MuJoCo's own
    located flip, with the MuJoCo settings) and the simplest walker's ramp walk in MuJoCo, each in its row. No
    simulation: every computation is a stand-in returning a marked value (the test fails if a row drops it)."""
    from types import SimpleNamespace

    import mjgait.gait.passive as passive
    from mjgait.studies.machinery.files import SWEEPS_DIR, load_study
    from mjgait.studies.report import classic

    refs, calls = classic.references(), []
    monkeypatch.setattr(classic, "_mujoco_start", lambda st, res, name: SimpleNamespace(name=name))
    monkeypatch.setattr(classic, "_mujoco_edge", lambda st, start: SimpleNamespace(
        kind="period_doubling", value=4.3731 if start.name == "compass_slope" else 0.8586))

    def second(st, flip, engine, **kw):
        calls.append((engine, flip.value, kw))
        return SimpleNamespace(found=True, edges=[SimpleNamespace(kind="period_doubling",
                                                                  value=4.8812 if engine == "mujoco" else 4.8929)])

    monkeypatch.setattr(classic, "_second_pd", second)
    monkeypatch.setattr(classic, "mujoco_ramp", lambda start, eng: {"walked": 0.0186, "fell": 0.0188,
                                                                    "why": "tripped", "distinct": []})
    monkeypatch.setattr(passive, "walking_limit", lambda *a, **k: {"walked": 0.0188, "fell": 0.0190,
                                                                   "why": "stance_foot_lift", "distinct": []})
    monkeypatch.setattr(classic, "_compass_mujoco", lambda: "mujoco gait")
    monkeypatch.setattr(classic, "_compass_mujoco_gait", lambda: SimpleNamespace(periodic=False, reason="stub"))
    names = ["simplest_slope", "compass_slope"]
    st = {n: load_study(SWEEPS_DIR / f"{n}.toml") for n in names}
    fp = {"fixed_point.shank_st_rad": 0.2, "fixed_point.shank_st_rad_s": -0.6, "fixed_point.thigh_sw_rad_s": -0.6}
    edge = {"branch": "slope_deg+", "kind": "period_doubling", "multiplier": -1.0, "fixed_point": [0.3, -1.1, -0.2],
            "tol": 1e-8}
    res = {"simplest_slope": {"rows": [{"branch": "start", **fp}], "edges": [{**edge, "value": 0.8559}]},
           "compass_slope": {"rows": [{"branch": "start", **fp}], "edges": [{**edge, "value": 4.3708}]}}
    L = classic.classic_section(names, st, res)

    def mujoco_cell(key):
        return next(line for line in L if line.startswith(f"| {refs[key]['what']} |")).split("|")[4].strip()

    assert mujoco_cell("compass_second_period_doubling") == "4.8812 deg"
    assert mujoco_cell("compass_first_period_doubling") == "4.3731 deg"
    assert mujoco_cell("simplest_walking_limit").startswith("falls at 0.0188 rad (tripped")
    assert ("mujoco", 4.3731, classic.MUJOCO_SWITCH) in calls and any(c[0] == "analytic" for c in calls)
