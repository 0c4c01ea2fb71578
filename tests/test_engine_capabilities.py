"""Engines declare what they can do (EngineCapabilities); the solver and the walk ask there, never
an engine's name."""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mjgait.engines.base import RECORD_DIFFERS, EngineCapabilities
from mjgait.engines.registry import engine_capabilities, engines_supporting, get_engine, unsupported_option
from mjgait.walker.params import WalkerParams

GAIT = Path(__file__).resolve().parent.parent / "mjgait" / "gait"


def test_both_engines_declare_capabilities_on_the_class():
    from mjgait.engines.analytic.engine import AnalyticEngine
    from mjgait.engines.mujoco.engine import MujocoEngine

    for cls, name in ((AnalyticEngine, "analytic"), (MujocoEngine, "mujoco")):
        caps = cls.capabilities
        assert isinstance(caps, EngineCapabilities)
        assert caps is engine_capabilities(name)
        assert cls.newton_tol == caps.newton_tol
        assert caps.step_many == callable(getattr(cls, "step_many", None))
        assert caps.shared_step_maps == callable(getattr(cls, "share_step_maps", None))
        assert caps.seeded_by is None or caps.seeded_by in ("analytic", "mujoco")
    assert engines_supporting("pushoff_duration_s") == ["mujoco"]
    assert engines_supporting("floor_m") == ["analytic", "mujoco"]
    with pytest.raises(ValueError, match="unknown engine"):
        engine_capabilities("bullet")


def test_capabilities_read_without_loading_mujoco():
    code = ("import sys; from mjgait.engines.registry import engine_capabilities; "
            "c = engine_capabilities('mujoco'); assert c.supports('swing_floor_contact'); "
            "print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", ["analytic", "mujoco"])
def test_declared_step_options_are_the_step_keywords(name):
    """Each declared option is a keyword of the step (MuJoCo: of ``_step``, which ``step`` forwards
    to through its memo), and no keyword beyond ``record`` is left undeclared."""
    eng = get_engine(name)
    fn = eng._step if name == "mujoco" else eng.step
    kw = {k for k, prm in inspect.signature(fn).parameters.items() if prm.kind is prm.KEYWORD_ONLY}
    assert kw - {"record"} == set(eng.capabilities.step_options)


def test_solver_and_walk_never_ask_for_an_engine_name():
    for f in ("solve.py", "continuation.py", "walking.py"):
        src = (GAIT / f).read_text()
        for pat in (r"\.name\s*[!=]=", r"getattr\(eng", r"hasattr\(", r"engine\s*[!=]=\s*\""):
            assert not re.search(pat, src), (f, pat)


def test_unsupported_options_are_named_not_flags():
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.walking import check_walk_options

    msg = unsupported_option("pushoff_duration_s")
    assert msg == "pushoff_duration_s needs an engine that supports it (mujoco)"
    for kw, name in (({"floor_contact": True}, "floor_contact"), ({"pushoff_duration_s": 0.05}, "pushoff_duration_s")):
        with pytest.raises(ValueError) as e:
            check_walk_options("analytic", **kw)
        text = str(e.value)
        assert text.startswith(f"{name} needs an engine that supports it (mujoco)") and "--" not in text
        assert "\n" not in text
    with pytest.raises(ValueError, match=r"^pushoff_duration_s needs an engine that supports it \(mujoco\)$"):
        find_gait(WalkerParams(), engine="analytic", pushoff_duration_s=0.05)
    check_walk_options("mujoco", floor_contact=True, pushoff_duration_s=0.05)  # supported: no error


class _Probe:
    """The analytic engine behind other capabilities: no batch maps, recording that may differ,
    so the solver must not call ``step_many`` and must record one extra step for the gait."""

    name = "probe"

    def __init__(self) -> None:
        base = get_engine("analytic")
        self._eng = base
        self.capabilities = EngineCapabilities(newton_tol=base.capabilities.newton_tol, recording=RECORD_DIFFERS,
                                               step_options=base.capabilities.step_options)
        self.newton_tol = self.capabilities.newton_tol
        self.recorded = 0

    def step(self, v, params, *, record=True, **opts):
        self.recorded += bool(record)
        return self._eng.step(v, params, record=record, **opts)

    def step_many(self, vs, params, **opts):  # declared absent: must never be called
        raise AssertionError("step_many called although not declared")

    def initial_guess(self, params):
        return self._eng.initial_guess(params)


def test_solver_follows_declared_capabilities():
    """With RECORD_DIFFERS every Newton and Floquet map is unrecorded and the gait's step is one
    extra recorded map; the fixed point is the analytic engine's own (the same maps, bit for bit)."""
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.solve import solve_gait

    p = WalkerParams()
    ref = find_gait(p)
    probe = _Probe()
    g = solve_gait(p, ref.fixed_point, engine=probe)
    assert g.periodic and g.stable
    assert probe.recorded == 1 and g.step.t.size > 0
    np.testing.assert_allclose(g.fixed_point, ref.fixed_point, atol=1e-10)  # Newton tolerance 1e-11
    np.testing.assert_allclose(g.floquet_abs, ref.floquet_abs, atol=1e-6)  # central differences, eps 1e-6
