"""MuJoCo's heel-strike friction-cone margin (``heel_friction_cone_margin_rad``, mjgait.engines.mujoco.friction):
its sign is MuJoCo's sticking zone, it is read without changing the step, and it names the border where the
lower push-off branch of MuJoCo ends (the heel starts to slide, and the step map has a kink there)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjgait.engines.automaton import MARGIN_KEYS
from mjgait.engines.mujoco import step as mj_step_module
from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.engines.mujoco.friction import contact_stick_margin_rad, stick_margin_rad
from mjgait.engines.registry import get_engine
from mjgait.gait.continuation import find_gait
from mjgait.gait.edges import edge_words, find_edges
from mjgait.walker.params import WalkerParams

KEY = "heel_friction_cone_margin_rad"
#: the push-off sweep's walker (sweeps/pushoff.toml)
BASE = WalkerParams(crouch_deg=0.0, hip_k_Nm_per_rad=0.0)
#: MuJoCo fixed points on the lower push-off branch (inputs: states from its continuation, corrected to 1e-10),
#: one where the heel strike sticks, one a little lower where it slides
V_15229 = np.array([0.1246220381374681, -0.6740906636244562, -0.6082295192604652])
P_15229 = 15.229063420602168
V_15201 = np.array([0.12377095911447804, -0.6712369206576183, -0.6062479093083796])
P_15201 = 15.201166813434465


def _sticks(jar: np.ndarray, mu: float, friction: np.ndarray) -> float:
    """MuJoCo's sticking (bottom) zone test of an elliptic contact, as its solver writes it: mu N + T <= 0 with
    N = mu jar_0, T = |friction * jar_t|; returns mu N + T (<= 0: sticks)."""
    return mu * mu * jar[0] + float(np.linalg.norm(friction * jar[1:]))


def test_stick_margin_by_hand():
    # jar = (-1, 0.5, 0), mu = friction = 10: the sticking force leans atan(0.5) from the normal
    assert stick_margin_rad(np.array([-1.0, 0.5, 0.0]), 10.0, np.array([10.0, 10.0])) == pytest.approx(
        math.atan(10.0) - math.atan(0.5), abs=1e-15)
    # on the cone's edge (|jar_t| = mu |jar_0|): 0 to round-off of atan/atan2 (1e-15 rad)
    assert abs(stick_margin_rad(np.array([-1.0, 0.0, 10.0]), 10.0, np.array([10.0, 10.0]))) < 1e-15
    # a contact that would separate (jar_0 > 0) does not stick: beyond the cone
    assert stick_margin_rad(np.array([1.0, 0.0, 0.0]), 10.0, np.array([10.0, 10.0])) < -math.pi / 2


@pytest.mark.parametrize("mu, friction", [(10.0, (10.0, 10.0)), (1.0, (10.0, 10.0)), (0.5, (0.5, 2.0))])
def test_stick_margin_sign_is_mujocos_sticking_zone(mu, friction):
    """The margin's sign is the solver's zone test for any residual (a regularised mu below the friction
    coefficient is impratio > 1; anisotropic friction too). Samples within 1e-9 of the zone's edge are skipped
    (the two expressions round differently there)."""
    rng = np.random.default_rng(7)
    fr = np.array(friction)
    n = 0
    for jar in rng.normal(size=(2000, 3)) * np.array([1.0, 5.0, 5.0]):
        z = _sticks(jar, mu, fr)
        if abs(z) < 1e-9:
            continue
        assert (stick_margin_rad(jar, mu, fr) > 0.0) == (z <= 0.0)
        n += 1
    assert n > 1900


def _recorded(monkeypatch) -> list[tuple[float, list[int]]]:
    """Record, at each settle step of the heel collision, the margin and the solver states of the arc's contacts."""
    seen: list[tuple[float, list[int]]] = []

    def spy(m, d, geom):
        g = contact_stick_margin_rad(m, d, geom)
        states = [int(d.efc_state[d.contact.efc_address[c]]) for c in range(d.ncon)
                  if geom in d.contact.geom[c] and d.contact.efc_address[c] >= 0]
        seen.append((g, states))
        return g

    monkeypatch.setattr(mj_step_module, "contact_stick_margin_rad", spy)
    return seen


@pytest.mark.parametrize("contacts", ["default", "convergent"])
@pytest.mark.parametrize("v, p", [(V_15229, P_15229), (V_15201, P_15201)])
def test_margin_sign_is_the_solvers_stick_or_slide(monkeypatch, v, p, contacts):
    """At each settle step the margin is positive exactly where every contact of the leading arc is in the
    solver's sticking (quadratic) state; the step's margin is the smallest of them. Also with the convergent
    contact settings (impratio 100: the regularised mu is not the friction coefficient)."""
    seen = _recorded(monkeypatch)
    eng = get_engine("mujoco") if contacts == "default" else MujocoEngine(contacts=contacts)
    r = eng.step(v, BASE.replace(pushoff_Ns=p), record=False)
    assert r.ok and len(seen) == 3
    for g, states in seen:
        assert states and (g > 0.0) == all(s == mujoco.mjtConstraintState.mjCNSTRSTATE_QUADRATIC for s in states)
    assert r.margins[KEY] == min(g for g, _ in seen)


def test_stick_above_the_border_slide_below():
    eng = get_engine("mujoco")
    m_hi = eng.step(V_15229, BASE.replace(pushoff_Ns=P_15229), record=False).margins[KEY]
    m_lo = eng.step(V_15201, BASE.replace(pushoff_Ns=P_15201), record=False).margins[KEY]
    assert m_hi > 0.0 > m_lo


def test_margin_positive_at_16_Ns_and_read_only(monkeypatch):
    """At the 16 N s MuJoCo gait the heel sticks; reading the margin leaves the step bit for bit as it was."""
    p = BASE.replace(pushoff_Ns=16.0)
    g = find_gait(p, engine="mujoco")
    assert g.fixed_point is not None
    eng = get_engine("mujoco")
    r = eng.step(g.fixed_point, p, record=False)
    assert r.ok and r.margins[KEY] > 0.0
    monkeypatch.setattr(mj_step_module, "contact_stick_margin_rad", lambda m, d, geom: None)
    r0 = eng.step(g.fixed_point, p, record=False)
    assert KEY not in r0.margins
    assert np.array_equal(r0.v_end, r.v_end) and r0.step_time_s == r.step_time_s


@pytest.mark.slow
def test_mujoco_lower_pushoff_branch_ends_at_the_friction_border_at_its_kink():
    """find_edges from the 15.229 N s gait down (short steps: the border is 8 mN s away) ends at the friction
    border, located (to 1e-6 N s: the differences below resolve 2e-4) where the step map has its kink: at the
    border state v_b the map's one-sided differences in the push-off (h = 2e-4 N s) disagree at p_b by far more
    than 1e-3 N s to either side, where each side is smooth (more than 100 times: the differences' own mismatch
    there is round-off, about 1e-9; the kink's is the slide's change of slope, about 1e-4). So the border is
    within 1e-3 N s of the kink."""
    es = find_edges(BASE.replace(pushoff_Ns=P_15229), "pushoff_Ns", direction=-1, engine="mujoco",
                    p_range=(15.15, P_15229), guess=V_15229, ds=0.01, ds_max=0.02, with_gaits=False,
                    locate_tol=1e-6)
    assert es.branch.end == f"border: {KEY}"
    st = es.stable_edge
    assert st is not None and st.kind == "border" and st.edge.constraint == KEY
    vb, pb = np.asarray(st.edge.v), st.edge.value
    assert 15.15 < pb < P_15229
    eng = get_engine("mujoco")

    def S(p: float) -> np.ndarray:
        return np.asarray(eng.step(vb, BASE.replace(pushoff_Ns=p), record=False).v_end)

    h = 2e-4

    def mismatch(p: float) -> float:
        s_m, s_0, s_p = S(p - h), S(p), S(p + h)
        return float(np.max(np.abs((s_p - s_0) - (s_0 - s_m)) / h))

    at, below, above = mismatch(pb), mismatch(pb - 1e-3), mismatch(pb + 1e-3)
    assert at > 100.0 * max(below, above)


def test_the_border_has_words():
    assert MARGIN_KEYS[KEY][0] == ("mujoco",)
    words = edge_words("border", KEY)
    assert "friction cone" in words and "slides" in words
