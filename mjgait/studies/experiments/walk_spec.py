"""The ``[walk]`` table of a walk study (``kind = "walk"``): :class:`WalkSpec` and its validation.

Kept apart from :mod:`mjgait.studies.experiments.walks` (which runs the studies) so that
:mod:`mjgait.studies.machinery.files` can import it without an import cycle. Problems raise
:class:`WalkSpecError` (one line); ``files`` re-raises them as ``StudyError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from mjgait.engines.base import ENGINE_NAMES
from mjgait.walker.params import ParamError, WalkerParams

__all__ = ["WALK_MEASURES", "WalkSpec", "WalkSpecError", "parse_walk"]


class WalkSpecError(ValueError):
    """A malformed ``[walk]`` table (one line naming the file and the key)."""


WALK_MEASURES = ("trip", "floor_step", "gsn", "pushoff_duration")
_MUJOCO_ONLY = ("trip", "pushoff_duration")
_KEYS = {"measure", "engines", "crouch_deg", "pushoff_Ns", "steps", "tol_mm", "max_mm", "duration_ms"}
_EXTRA = {"trip": set(), "gsn": set(), "floor_step": {"tol_mm", "max_mm"}, "pushoff_duration": {"duration_ms"}}


@dataclass(frozen=True)
class WalkSpec:
    """A parsed ``[walk]`` table (angles deg, impulses N s, heights mm, durations ms)."""

    measure: str
    engines: tuple[str, ...]
    crouch_deg: tuple[float, ...]
    pushoff_Ns: tuple[float, ...]
    steps: int = 20
    tol_mm: float = 0.5
    max_mm: float = 40.0
    duration_ms: tuple[float, ...] = ()

    def n_points(self) -> int:
        n = len(self.crouch_deg) * len(self.pushoff_Ns) * len(self.engines)
        return n * (len(self.duration_ms) if self.measure == "pushoff_duration" else 1)


def _err(msg: str) -> Exception:
    return WalkSpecError(msg)


def _numbers(where: str, key: str, v: Any, lo: float, hi: float) -> tuple[float, ...]:
    if not isinstance(v, list) or not v:
        raise _err(f"{where}: '{key}' must be a non-empty list of numbers")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise _err(f"{where}: '{key}' must hold finite numbers, got {x!r}")
        try:
            x = float(x)
        except OverflowError:  # an integer of hundreds of digits
            raise _err(f"{where}: '{key}' must hold finite numbers, got one too large for a float") from None
        if not math.isfinite(x):
            raise _err(f"{where}: '{key}' must hold finite numbers, got {x!r}")
        if not lo <= x <= hi:
            raise _err(f"{where}: '{key}' value {x:g} lies outside [{lo:g}, {hi:g}]")
        out.append(float(x))
    if len(set(out)) != len(out):
        raise _err(f"{where}: '{key}' lists a value twice")
    return tuple(out)


def _number(where: str, key: str, v: Any, lo: float, hi: float) -> float:
    return _numbers(where, key, [v], lo, hi)[0]


def parse_walk(source: str, table: Any, base: dict[str, float]) -> WalkSpec:
    """Validate a ``[walk]`` table; ``base`` is the study's ``[base]``."""
    where = f"{source}: [walk]"
    if not isinstance(table, dict):
        raise _err(f"{where}: must be a table")
    for k in table:
        if k not in _KEYS:
            raise _err(f"{where}: unknown key '{k}' (allowed: {', '.join(sorted(_KEYS))})")
    for k in ("measure", "crouch_deg"):
        if k not in table:
            raise _err(f"{where}: missing key '{k}'")
    m = table["measure"]
    if m not in WALK_MEASURES:
        raise _err(f"{where}: 'measure' must be one of {', '.join(WALK_MEASURES)}, got {m!r}")
    for k in sorted(set(table) & (set().union(*_EXTRA.values()) - _EXTRA[m])):
        raise _err(f"{where}: '{k}' does not apply to measure {m!r}")
    if m == "pushoff_duration" and "duration_ms" not in table:
        raise _err(f"{where}: measure 'pushoff_duration' needs 'duration_ms' (a list of durations, ms)")
    eng = table.get("engines", ["mujoco"] if m in _MUJOCO_ONLY else list(ENGINE_NAMES))
    if not isinstance(eng, list) or not eng or any(e not in ENGINE_NAMES for e in eng) or len(set(eng)) != len(eng):
        raise _err(f"{where}: 'engines' must be a list of distinct engines from {', '.join(ENGINE_NAMES)}")
    if m in _MUJOCO_ONLY and eng != ["mujoco"]:
        raise _err(f"{where}: measure {m!r} needs the mujoco engine alone (engines = [\"mujoco\"])")
    for k in ("crouch_deg", "pushoff_Ns"):
        if k in table and k in base:
            raise _err(f"{where}: {k!r} is both varied and fixed in [base]")
    crouch = _numbers(where, "crouch_deg", table["crouch_deg"], 0.0, 60.0)
    pushoff = (_numbers(where, "pushoff_Ns", table["pushoff_Ns"], 0.0, 400.0) if "pushoff_Ns" in table
               else (float(base.get("pushoff_Ns", WalkerParams().pushoff_Ns)),))
    for c in crouch:
        for P in pushoff:
            try:
                WalkerParams(**{**base, "crouch_deg": c, "pushoff_Ns": P})
            except ParamError as e:
                raise _err(f"{where}: crouch {c:g}, push-off {P:g}: {e}") from None
    steps = table.get("steps", 20)
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= 1000:
        raise _err(f"{where}: 'steps' must be an integer in 1..1000, got {steps!r}")
    tol = _number(where, "tol_mm", table.get("tol_mm", 0.5), 1e-3, 10.0)
    mx = _number(where, "max_mm", table.get("max_mm", 40.0), 0.0, 100.0)
    if mx <= tol:
        raise _err(f"{where}: 'max_mm' {mx:g} must exceed 'tol_mm' {tol:g}")
    dur = _numbers(where, "duration_ms", table["duration_ms"], 0.0, 1000.0) if "duration_ms" in table else ()
    return WalkSpec(m, tuple(eng), crouch, pushoff, steps, tol, mx, tuple(sorted(dur)))
