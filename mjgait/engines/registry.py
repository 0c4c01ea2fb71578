"""Engines by name, created once per process (the shooting solver, the CLIs and the studies ask here)."""

from __future__ import annotations

from mjgait.engines.base import ENGINE_NAMES, Engine

__all__ = ["get_engine", "resolve_engine"]

_ENGINES: dict[str, Engine] = {}


def get_engine(name: str) -> Engine:
    """The engine registered under ``name`` ("analytic" or "mujoco"), created once."""
    eng = _ENGINES.get(name)
    if eng is None:
        if name == "analytic":
            from mjgait.engines.analytic.engine import AnalyticEngine

            eng = AnalyticEngine()
        elif name == "mujoco":
            from mjgait.engines.mujoco.engine import MujocoEngine

            eng = MujocoEngine()
        else:
            raise ValueError(f"unknown engine {name!r}: choose one of {', '.join(map(repr, ENGINE_NAMES))}")
        _ENGINES[name] = eng
    return eng


def resolve_engine(engine: str | Engine) -> Engine:
    """``engine`` itself, or the registered engine of that name."""
    return get_engine(engine) if isinstance(engine, str) else engine
