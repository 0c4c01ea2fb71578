"""Engines by name, created once per process (the shooting solver, the CLIs and the studies ask here),
and what each can do, read without making it (:func:`engine_capabilities`)."""

from __future__ import annotations

import importlib

from mjgait.engines.base import ENGINE_NAMES, Engine, EngineCapabilities

__all__ = ["get_engine", "resolve_engine", "engine_capabilities", "capabilities_of", "engines_supporting",
           "unsupported_option"]

_ENGINES: dict[str, Engine] = {}


def _check_name(name: str) -> None:
    if name not in ENGINE_NAMES:
        raise ValueError(f"unknown engine {name!r}: choose one of {', '.join(map(repr, ENGINE_NAMES))}")


def get_engine(name: str) -> Engine:
    """The engine registered under ``name`` ("analytic" or "mujoco"), created once."""
    eng = _ENGINES.get(name)
    if eng is None:
        _check_name(name)
        if name == "analytic":
            from mjgait.engines.analytic.engine import AnalyticEngine

            eng = AnalyticEngine()
        else:
            from mjgait.engines.mujoco.engine import MujocoEngine

            eng = MujocoEngine()
        _ENGINES[name] = eng
    return eng


def resolve_engine(engine: str | Engine) -> Engine:
    """``engine`` itself, or the registered engine of that name."""
    return get_engine(engine) if isinstance(engine, str) else engine


def engine_capabilities(name: str) -> EngineCapabilities:
    """What the engine ``name`` can do (its package's ``CAPABILITIES``), without making the engine
    (no MuJoCo import)."""
    _check_name(name)
    return importlib.import_module(f"mjgait.engines.{name}").CAPABILITIES


def capabilities_of(engine: str | Engine) -> EngineCapabilities:
    """:func:`engine_capabilities` of a name, or an engine's own ``capabilities``."""
    return engine_capabilities(engine) if isinstance(engine, str) else engine.capabilities


def engines_supporting(option: str) -> list[str]:
    """The names of the engines whose ``step`` takes the option ``option``."""
    return [n for n in ENGINE_NAMES if engine_capabilities(n).supports(option)]


def unsupported_option(option: str, why: str = "", *, step_option: str | None = None) -> str:
    """The one-line message for an option an engine does not support; it names the option and the
    engines that support it: ``"pushoff_duration_s needs an engine that supports it (mujoco)"``,
    then ``why`` after a colon. ``step_option``: the engines' step option that carries ``option``
    (default: ``option`` itself; e.g. the walk's ``floor_contact`` is ``swing_floor_contact``)."""
    names = engines_supporting(step_option or option)
    where = f" ({', '.join(names)})" if names else " (no engine does)"
    return f"{option} needs an engine that supports it{where}" + (f": {why}" if why else "")
