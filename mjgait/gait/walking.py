"""Walks: N consecutive steps from a periodic gait (no periodic solve), with perturbations.

:func:`walk` starts at the fixed point of the periodic gait at ``params`` and runs
``steps`` steps of the engine's step map, each from where the last one ended:

* ``floor_step_m`` (m, positive: down): from the first heel strike on, the floor is
  that much lower. The first step's heel strike is the swing sole reaching
  ``y = -floor_step_m``; the state is then shifted so that the new stance contact is at
  (0, 0) again, and the next step starts from that *full* state (its trailing foot is
  ``floor_step_m`` above the new floor, so the reduced section state does not
  describe it); from the second heel strike on both feet are on the new level again
  (the step options ``floor_m`` and ``start``: both engines).
* ``floor_contact`` (an engine with the step option ``swing_floor_contact``: MuJoCo): the swing
  foot collides with the floor during swing (:mod:`mjgait.engines.mujoco.perturb`); each
  swing-foot contact is logged.
* ``pushoff_duration_s`` (an engine with that step option: MuJoCo): every push-off is a
  force of constant magnitude over that time in late stance, ending at heel strike, instead
  of an impulse (:mod:`mjgait.engines.mujoco.perturb`).

A step that fails (no valid heel strike, a fall, a trip, ...) ends the walk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjgait.engines.base import Engine
from mjgait.engines.registry import capabilities_of, resolve_engine, unsupported_option
from mjgait.gait.measures import compute_measures
from mjgait.gait.record import json_safe
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, SECTION_NAMES, Status, StepResult

__all__ = ["Walk", "walk", "walk_json", "check_walk_options", "WALK_STEP_OPTIONS"]


@dataclass
class Walk:
    """A walk's outcome. ``steps``: the successful steps' results (recorded), in order;
    ``measures``: their measures (``compute_measures``); ``contacts``: every swing-foot
    contact (``step``, ``t_s``, ``pct_cycle``, ``duration_s``, ``impulse_Ns``)."""

    params: WalkerParams
    engine: str
    n_steps: int
    gait: Any = None
    steps: list[StepResult] = field(default_factory=list)
    measures: list[dict] = field(default_factory=list)
    contacts: list[dict] = field(default_factory=list)
    status: str = Status.OK
    reason: str = ""
    options: dict = field(default_factory=dict)

    @property
    def steps_completed(self) -> int:
        return len(self.steps)

    @property
    def fell(self) -> bool:
        """The walk ended before ``n_steps`` steps (a step failed)."""
        return self.steps_completed < self.n_steps

    def section_deviation(self) -> float:
        """Largest |section state at a step's end − the fixed point| over the walk."""
        fp = self.gait.fixed_point
        return max((float(np.max(np.abs(s.v_end - fp))) for s in self.steps), default=math.nan)

    def delta_kfs_deviation_deg(self) -> float:
        """Largest |ΔKFS of a step − the periodic gait's| over the walk, deg."""
        ref = self.gait.measures["delta_kfs_deg"]
        return max((abs(m["delta_kfs_deg"] - ref) for m in self.measures), default=math.nan)


#: the walk's perturbation options and the engine step options that carry them
WALK_STEP_OPTIONS = {"floor_step_m": "floor_m", "floor_contact": "swing_floor_contact",
                     "pushoff_duration_s": "pushoff_duration_s"}


def check_walk_options(engine: str | Engine, *, floor_step_m: float = 0.0, floor_contact: bool = False,
                       pushoff_duration_s: float = 0.0) -> None:
    """Raise ValueError (one line) for options out of range or that the engine (a name or an
    engine: its capabilities, the engine is not made) cannot do; the messages name the options
    (``floor_step_m``, ``floor_contact``, ``pushoff_duration_s``)."""
    for name, x in (("floor step", floor_step_m), ("push-off duration", pushoff_duration_s)):
        if not math.isfinite(x):
            raise ValueError(f"{name} must be a finite number, got {x!r}")
    if abs(floor_step_m) > 0.1:
        raise ValueError(f"floor step must be within ±100 mm, got {floor_step_m * 1e3:g} mm")
    if not 0.0 <= pushoff_duration_s <= 1.0:
        raise ValueError(f"push-off duration must be within 0-1000 ms, got {pushoff_duration_s * 1e3:g} ms")
    caps = capabilities_of(engine)
    why = {"floor_step_m": "", "floor_contact": "the swing foot passes through the floor otherwise, as in the paper",
           "pushoff_duration_s": "the push-off is an impulse otherwise"}
    for name, x in (("floor_step_m", floor_step_m), ("floor_contact", floor_contact),
                    ("pushoff_duration_s", pushoff_duration_s)):
        if x and not caps.supports(WALK_STEP_OPTIONS[name]):
            raise ValueError(unsupported_option(name, why[name], step_option=WALK_STEP_OPTIONS[name]))
    if pushoff_duration_s > 0.0 and floor_step_m != 0.0:
        raise ValueError("floor_step_m with pushoff_duration_s is not supported")
    if floor_contact and floor_step_m != 0.0:
        raise ValueError("floor_contact with floor_step_m is not supported (where the floor's edge is "
                         "would have to be chosen)")


def walk(params: WalkerParams, *, engine: str = "analytic", steps: int = 20, floor_step_m: float = 0.0,
         floor_contact: bool = False, pushoff_duration_s: float = 0.0, gait=None) -> Walk:
    """Simulate ``steps`` steps from the periodic gait at ``params`` (see the module docstring).

    ``gait``: the periodic gait to start from (default: ``find_gait(params, engine=engine)``).
    """
    from mjgait.gait.continuation import find_gait

    check_walk_options(engine, floor_step_m=floor_step_m, floor_contact=floor_contact,
                       pushoff_duration_s=pushoff_duration_s)
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    eng = resolve_engine(engine)
    w = Walk(params=params, engine=eng.name, n_steps=int(steps),
             options={"floor_step_mm": floor_step_m * 1e3, "floor_contact": bool(floor_contact),
                      "pushoff_duration_ms": pushoff_duration_s * 1e3})
    w.gait = gait if gait is not None else find_gait(params, engine=eng.name)
    if not w.gait.periodic:
        w.status, w.reason = w.gait.status, f"no periodic gait to start from: {w.gait.reason}"
        return w
    v = np.asarray(w.gait.fixed_point, dtype=float)
    start = None
    caps = eng.capabilities
    fixed: dict[str, Any] = {k: x for k, x in (("swing_floor_contact", bool(floor_contact)),
                                               ("pushoff_duration_s", pushoff_duration_s)) if caps.supports(k)}
    for i in range(int(steps)):
        floor = -floor_step_m if i == 0 else 0.0
        opts: dict[str, Any] = {"floor_m": floor, "start": start, **fixed}
        r = eng.step(v, params, record=True, **opts)
        for c in r.swing_floor_contacts:
            # % of the gait cycle; a failed step's is taken on the periodic step's time
            pct = 50.0 + 50.0 * c["t_s"] / (r.step_time_s if r.ok else w.gait.step.step_time_s)
            w.contacts.append({"step": i + 1, **c, "pct_cycle": pct})  # steps count from 1, as in the rows
        if not r.ok:
            w.status, w.reason = r.status, f"step {i + 1}: {r.reason or r.status}"
            break
        w.steps.append(r)
        w.measures.append(compute_measures(r))
        start = None
        if floor != 0.0:
            st = r.state_after_swap
            start = (st[:6].copy(), st[6:].copy())
        v = r.v_end
    return w


def walk_json(w: Walk) -> dict[str, Any]:
    """The JSON object of ``mjgait walk``: summary, swing-floor contacts and per-step measures
    (the measure keys of ``mjgait run``'s JSON, ``energy_J`` nested, the section states)."""
    per_step = []
    for i, (r, m) in enumerate(zip(w.steps, w.measures, strict=True)):
        row = {k: m[k] for k in MEASURE_KEYS}
        row["energy_J"] = {k: m["energy_J"].get(k) for k in ENERGY_KEYS}
        row.update({"step": i + 1, "status": r.status, "knee_locked_by_impact": m["knee_locked_by_impact"],
                    "pushoff_direction_deg": r.pushoff_direction_deg,
                    "section_start": dict(zip(SECTION_NAMES, r.v_start, strict=True)),
                    "section_end": dict(zip(SECTION_NAMES, r.v_end, strict=True)),
                    "swing_floor_contacts": [c for c in w.contacts if c["step"] == i + 1]})
        per_step.append(row)
    out = {
        "engine": w.engine,
        "params": {"crouch_deg": w.params.crouch_deg, "pushoff_Ns": w.params.pushoff_Ns,
                   "hip_k_Nm_per_rad": w.params.hip_k_Nm_per_rad},
        "options": w.options,
        "steps_requested": w.n_steps,
        "steps_completed": w.steps_completed,
        "fell": w.fell,
        "status": str(w.status),
        "reason": w.reason,
        "swing_floor_contacts": w.contacts,
        "periodic_gait": None if w.gait is None or not w.gait.periodic else {
            "fixed_point": dict(zip(SECTION_NAMES, w.gait.fixed_point, strict=True)),
            "delta_kfs_deg": w.gait.measures.get("delta_kfs_deg")},
        "max_section_deviation": w.section_deviation() if w.steps else None,
        "max_delta_kfs_deviation_deg": w.delta_kfs_deviation_deg() if w.steps else None,
        "steps": per_step,
    }
    return json_safe(out)
