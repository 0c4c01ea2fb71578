"""Where and why stable walking ends: the walker's gaits continued in one parameter, each edge located and named.

The step map of either engine at fixed parameters, with one :class:`~mjgait.walker.params.WalkerParams` field
``p`` free, is a map problem of :mod:`mjgait.gait.arclength`: :class:`WalkerMap` evaluates it (the step's
``v_end``, its named margins, and the failure status where the step is not a motion of the hybrid model).
:func:`find_edges` continues the periodic gait from a solved point in one direction of ``p`` by pseudo-arclength
continuation, through folds onto the unstable branch, and returns every located edge on the way:

* ``fold``: a stable and an unstable gait merge and vanish (a multiplier through +1);
* ``period_doubling``: a multiplier through -1; past it a two-step gait (a limp) may take over
  (:func:`period_two` follows it);
* ``neimark_sacker``: a complex pair of multipliers leaves the unit circle;
* ``border``: a constraint of the hybrid model becomes marginal (the failure status names it, e.g.
  ``heel_impulse_tensile``: the heel-strike impulse would pull on the floor); past it the step is not a motion.

Each edge becomes an :class:`EdgeRecord`: the kind, the located value, the critical multiplier, the constraint
(key and words), a sentence on what it means for the walker, the tolerance, and the gait there. The first
edge at which the stable gait ends is :attr:`EdgeSearch.stable_edge`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjgait.engines.base import Engine
from mjgait.engines.registry import resolve_engine
from mjgait.gait.arclength import Branch, MapProblem, StepEval, continue_branch
from mjgait.gait.bifurcation import Edge, json_number
from mjgait.walker.params import ParamError, WalkerParams
from mjgait.walker.results import Status

__all__ = ["KIND_WORDS", "WalkerMap", "EdgeRecord", "EdgeSearch", "find_edges", "edge_words", "default_steps",
           "field_range", "orbit_measures"]

#: what each kind of edge means for the walker, in a sentence
KIND_WORDS: dict[str, str] = {
    "fold": "the stable gait merges with an unstable one and both vanish (a Floquet multiplier reaches +1): "
            "beyond it there is no periodic gait nearby, the walker falls or drifts to another motion",
    "period_doubling": "a Floquet multiplier reaches -1: the symmetric gait loses stability to a two-step gait "
                       "that alternates long and short steps (a limp)",
    "neimark_sacker": "a complex pair of Floquet multipliers leaves the unit circle: the gait gives way to a "
                      "step-to-step oscillation that does not repeat",
    "border": "a constraint of the model becomes marginal",
}

#: the largest arclength step for each gait parameter (in the parameter's own unit, with the state in rad and
#: rad/s): about the continuation step of the sweeps, so a branch costs tens of points
_DS_MAX = {"crouch_deg": 0.5, "pushoff_Ns": 4.0, "hip_k_Nm_per_rad": 0.25}


def default_steps(field_name: str) -> tuple[float, float]:
    """(ds, ds_max) of the arclength continuation in ``field_name``."""
    ds_max = _DS_MAX.get(field_name, 0.5)
    return 0.1 * ds_max, ds_max


#: the border of a margin that no failure status names, in words (else MARGIN_KEYS's description is used)
BORDER_WORDS: dict[str, str] = {
    "heel_friction_cone_margin_rad": "the impulse that would make the leading foot stick at heel strike leaves "
                                     "the friction cone: past it MuJoCo's heel slides in the collision",
}


def edge_words(kind: str, constraint: str = "") -> str:
    """The physical meaning of an edge in a sentence. A border's constraint is a failure status or a margin
    key of the hybrid model (:data:`mjgait.engines.automaton.MARGIN_KEYS`): the status's message names it,
    or :data:`BORDER_WORDS` for a margin without a status."""
    if kind != "border":
        return KIND_WORDS[kind]
    if constraint == "param_range":
        return "the parameter's allowed range ends here"
    if constraint in BORDER_WORDS:
        return f"{KIND_WORDS['border']}: {BORDER_WORDS[constraint]}"
    from mjgait.engines import automaton

    status = next((st for st, keys in getattr(automaton, "STATUS_MARGINS", {}).items() if constraint in keys),
                  constraint)
    try:
        return f"{KIND_WORDS['border']}: {Status(status).message}"
    except ValueError:
        what = getattr(automaton, "MARGIN_KEYS", {}).get(constraint)
        return f"{KIND_WORDS['border']}: {what[1] if what else constraint.replace('_', ' ')}"


@dataclass
class WalkerMap:
    """The step map of one engine with ``field`` free: ``(v, p) -> StepEval``.

    A step that fails (any status but ok) has no ``v_next``; its status is the failure key. A value of ``p``
    outside the field's allowed range fails with the key ``param_range``. ``margins`` are the step's named margins
    (positive = admissible) where the engine reports them."""

    params: WalkerParams
    field: str
    engine: Engine
    step_options: dict[str, Any] = dataclasses.field(default_factory=dict)

    def at(self, p: float) -> WalkerParams:
        return self.params.replace(**{self.field: float(p)})

    def problem(self) -> MapProblem:
        """This map as a continuation problem, differenced as the engine's smoothness allows
        (``capabilities.smooth_map``)."""
        return MapProblem(self, smooth=bool(getattr(self.engine.capabilities, "smooth_map", False)))

    def __call__(self, v: np.ndarray, p: float) -> StepEval:
        try:
            q = self.at(p)
        except ParamError:
            return StepEval(None, {}, "param_range")
        r = self.engine.step(np.asarray(v, dtype=float), q, record=False, **self.step_options)
        margins = dict(getattr(r, "margins", None) or {})
        if r.status != Status.OK or r.v_end is None:
            return StepEval(None, margins, str(r.status))
        return StepEval(np.asarray(r.v_end, dtype=float), margins)

    def steps(self, v: np.ndarray, p: float, period: int = 1) -> list[Any]:
        """The ``period`` recorded steps of the orbit through ``v`` at ``p`` (StepResults)."""
        out, q = [], self.at(p)
        for _ in range(period):
            r = self.engine.step(np.asarray(v, dtype=float), q, record=True, **self.step_options)
            out.append(r)
            if r.v_end is None:
                break
            v = r.v_end
        return out


def orbit_measures(wmap: WalkerMap, v: np.ndarray, p: float, period: int) -> list[dict[str, Any]]:
    """Step length and time, ΔKFS, speed and clearance of each of the ``period`` steps of the orbit through v."""
    from mjgait.gait.measures import compute_measures

    rows = []
    for r in wmap.steps(v, p, period):
        if r.status != Status.OK:
            break
        m = compute_measures(r)
        rows.append({"step_length_m": json_number(r.step_length_m), "step_time_s": json_number(r.step_time_s),
                     **{k: json_number(m[k]) for k in ("delta_kfs_deg", "speed_m_s", "foot_clearance_mm")}})
    return rows


@dataclass
class EdgeRecord:
    """A located edge of the walker's gait branch (see the module docstring)."""

    edge: Edge
    param: str
    branch: str
    engine: str
    gait: list[dict[str, Any]] = field(default_factory=list)

    @property
    def kind(self) -> str:
        return self.edge.kind

    @property
    def value(self) -> float:
        return self.edge.value

    def to_dict(self) -> dict[str, Any]:
        e = self.edge
        return {"kind": e.kind, "value": json_number(e.value), "multiplier": json_number(e.multiplier),
                "constraint": e.constraint, "meaning": edge_words(e.kind, e.constraint), "tol": json_number(e.tol),
                "param": self.param, "branch": self.branch, "engine": self.engine, "period": e.period,
                "multipliers": e.to_dict()["multipliers"], "mismatch": json_number(e.mismatch),
                "fixed_point": [json_number(x) for x in e.v], "gait": self.gait, "maps": e.maps}


@dataclass
class EdgeSearch:
    """The continued branch, its edges (in order along the branch) and the edge where the stable gait ends."""

    branch: Branch
    edges: list[EdgeRecord]
    param: str
    direction: int
    engine: str

    @property
    def stable_edge(self) -> EdgeRecord | None:
        """Where the stable gait ends: the first edge of a branch that starts stable (a bifurcation through which
        it loses stability, or a border met while stable); None when the branch starts unstable, has no edge, or
        its first edge is the end of the parameter's range."""
        if not self.branch.points or not self.branch.points[0].stable or not self.edges:
            return None
        first = self.edges[0]
        return None if first.edge.constraint == "param_range" else first

    def to_dict(self) -> dict[str, Any]:
        st = self.stable_edge
        pts = self.branch.points
        return {"param": self.param, "direction": self.direction, "engine": self.engine, "end": self.branch.end,
                "maps": self.branch.maps, "edges": [r.to_dict() for r in self.edges],
                "stable_edge": None if st is None else st.to_dict(),
                "branch": {"p": [json_number(pt.p) for pt in pts], "stable": [bool(pt.stable) for pt in pts],
                           "spectral_radius": [json_number(float(np.max(np.abs(pt.multipliers)))) for pt in pts]},
                "notes": list(self.branch.notes)}


def field_range(field_name: str) -> tuple[float, float]:
    """The allowed range (lo, hi) of a number field of WalkerParams; ValueError for any other name."""
    fields = {f.name: f for f in dataclasses.fields(WalkerParams)}
    if field_name not in fields or "range" not in fields[field_name].metadata:
        raise ValueError(f"cannot continue in {field_name!r}: not a number field of WalkerParams")
    lo, hi, _, _ = fields[field_name].metadata["range"]
    return float(lo), float(hi)


def find_edges(params: WalkerParams, field_name: str, *, direction: int = 1, engine: str | Engine = "analytic",
               p_range: tuple[float, float] | None = None, guess: np.ndarray | None = None,
               ds: float | None = None, ds_max: float | None = None, max_points: int = 400,
               step_options: dict[str, Any] | None = None, with_gaits: bool = True,
               **continue_kw: Any) -> EdgeSearch:
    """Continue the periodic gait at ``params`` in ``field_name`` (``direction`` +1 up, -1 down) and locate
    every edge on the branch until it ends (at a border, at the end of ``p_range``, or after ``max_points``).

    ``guess``: a fixed point at ``params`` (else :func:`mjgait.gait.continuation.find_gait` solves it).
    ``p_range`` defaults to the field's allowed range. ``ds``/``ds_max`` default to :func:`default_steps`.
    Raises ValueError for a field that is not a number field, an empty range or a start outside it."""
    lo, hi = field_range(field_name)
    if p_range is not None:
        lo, hi = float(p_range[0]), float(p_range[1])
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            raise ValueError(f"the range of {field_name} must be two finite numbers lo < hi, got {p_range!r}")
    p0 = float(getattr(params, field_name))
    if not lo <= p0 <= hi:
        raise ValueError(f"{field_name} = {p0:g} lies outside the range [{lo:g}, {hi:g}]")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    eng = resolve_engine(engine)
    if guess is None:
        from mjgait.gait.continuation import find_gait

        g = find_gait(params, engine=eng.name)
        if g.fixed_point is None:
            raise ValueError(f"no periodic gait at the start ({field_name} = {p0:g}): {g.reason}")
        guess = g.fixed_point
    d0, d1 = default_steps(field_name)
    wmap = WalkerMap(params, field_name, eng, dict(step_options or {}))
    prob = wmap.problem()
    ds, ds_max = (d0 if ds is None else ds), (d1 if ds_max is None else ds_max)
    br = continue_branch(prob, np.asarray(guess, dtype=float), p0, p_range=(lo, hi), ds=ds, ds_max=ds_max,
                         direction=direction, max_points=max_points, **continue_kw)
    name = "up" if direction > 0 else "down"
    recs = [EdgeRecord(e, field_name, name, eng.name,
                       orbit_measures(wmap, e.v, e.value, e.period) if with_gaits and e.kind != "border" else [])
            for e in br.events]
    return EdgeSearch(br, recs, field_name, direction, eng.name)
