"""Past a period doubling: the two-step gait (a limp) that takes over, and the period-2 gait at one point.

At a period doubling of the walker's symmetric gait (one step repeated with the legs swapped) a multiplier
passes -1 and a two-step gait branches off: two different steps that alternate, a long and a short one. On
one side of the flip it exists and may be stable: the walker settles into a limp. :func:`period_two` switches
to that branch at a located flip (:mod:`mjgait.gait.branch_switch`), continues it and measures both steps at
each point; :func:`solve_period_two` finds the two-step gait at a requested parameter value by following that
branch there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjgait.engines.base import Engine
from mjgait.engines.registry import resolve_engine
from mjgait.gait.bifurcation import json_complex, json_number
from mjgait.gait.branch_switch import switch_period_doubling
from mjgait.gait.edges import EdgeRecord, WalkerMap, default_steps, field_range, find_edges, orbit_measures
from mjgait.walker.params import WalkerParams

__all__ = ["LimpBranch", "period_two", "solve_period_two"]


@dataclass
class LimpBranch:
    """The period-2 branch born at a flip: the flip, whether a two-step orbit was found and on which side, the
    branch points (p, stable, both steps' measures at sampled points), its own edges and why it ended."""

    flip: EdgeRecord
    found: bool
    side: int
    rows: list[dict[str, Any]] = field(default_factory=list)
    edges: list[EdgeRecord] = field(default_factory=list)
    end: str = ""
    maps: int = 0
    reason: str = ""
    #: the parameter at every point of the branch where the two-step gait is stable
    stable_p: list[float] = field(default_factory=list)

    @property
    def stable_range(self) -> tuple[float, float] | None:
        """The range of the parameter over which the two-step gait's branch points are stable (None if nowhere;
        the sampled rows where the branch points are not kept)."""
        ps = self.stable_p or [r["p"] for r in self.rows if r["stable"]]
        return (min(ps), max(ps)) if ps else None

    def to_dict(self) -> dict[str, Any]:
        rng = self.stable_range
        return {"flip": self.flip.to_dict(), "found": self.found, "side": self.side, "end": self.end,
                "maps": self.maps, "reason": self.reason, "stable_range": None if rng is None else list(rng),
                "rows": self.rows, "edges": [e.to_dict() for e in self.edges]}


def _asymmetry(steps: list[dict[str, Any]]) -> dict[str, Any]:
    if len(steps) < 2:
        return {}
    a, b = steps
    return {f"{k}_diff": json_number(abs(a[k] - b[k])) for k in ("step_length_m", "delta_kfs_deg")
            if a.get(k) is not None and b.get(k) is not None}


def period_two(params: WalkerParams, flip: EdgeRecord, *, engine: str | Engine = "analytic",
               p_range: tuple[float, float] | None = None, samples: int = 12, max_points: int = 150,
               ds_max: float | None = None, max_events: int | None = None, h: float = 1e-3) -> LimpBranch:
    """Switch to the two-step branch at the located flip ``flip`` (of :func:`mjgait.gait.edges.find_edges` in
    ``flip.param``) and follow it; measure both steps at about ``samples`` points along it. ``max_events``: end
    the branch at the point past its first that many edges (MuJoCo's maps cost tens of ms each: the two-step
    branch's own period doubling is then the last thing computed), else it runs to the end of ``p_range``. ``h``:
    the seed's distance from the flip along its eigenvector (:func:`mjgait.gait.branch_switch.switch_period_doubling`):
    the two-step orbit there lies O(h^2) off the flip in the parameter, which must exceed the map's noise for the
    side to come out right (MuJoCo's soft contacts: 1e-2, see docs/classic.md)."""
    if flip.kind != "period_doubling":
        raise ValueError(f"a two-step gait branches off at a period_doubling edge, not a {flip.kind}")
    eng = resolve_engine(engine)
    fname = flip.param
    lo, hi = p_range if p_range is not None else field_range(fname)
    wmap = WalkerMap(params, fname, eng)
    d0, d1 = default_steps(fname)
    d1 = ds_max or d1
    pd = switch_period_doubling(wmap.problem(), flip.edge, p_range=(lo, hi), ds=min(d0, d1), ds_max=d1,
                                max_points=max_points, max_events=max_events, h=h)
    out = LimpBranch(flip, pd.orbit is not None, pd.side, maps=pd.maps, reason=pd.reason)
    if pd.branch is None:
        return out
    out.end = pd.branch.end
    pts = pd.branch.points
    out.stable_p = [float(pt.p) for pt in pts if pt.stable]
    for pt in pts[::max(1, len(pts) // samples)] + pts[-1:]:
        steps = orbit_measures(wmap, pt.v, pt.p, 2)
        out.rows.append({"p": json_number(pt.p), "stable": bool(pt.stable),
                         "multipliers": json_complex(pt.multipliers), "steps": steps, **_asymmetry(steps)})
    name = "up" if pd.side > 0 else "down"
    out.edges = [EdgeRecord(e, fname, name, eng.name, orbit_measures(wmap, e.v, e.value, e.period)
                            if e.kind != "border" else []) for e in pd.branch.events]
    return out


def solve_period_two(params: WalkerParams, field_name: str, *, engine: str | Engine = "analytic",
                     start: WalkerParams | None = None) -> dict[str, Any]:
    """The two-step gait at ``params``: continue the symmetric gait in ``field_name`` from ``start`` (default:
    the nominal walker's value of that field) towards ``params``, switch at the first period doubling on the
    way, and follow the two-step branch to the requested value. Returns a JSON-able dict: ``found``, the flip,
    ``stable``, both ``steps`` with their measures, and ``reason`` when no two-step gait reaches the value."""
    target = float(getattr(params, field_name))
    base = start if start is not None else params.replace(**{field_name: getattr(WalkerParams(), field_name)})
    p0 = float(getattr(base, field_name))
    direction = 1 if target >= p0 else -1
    lo, hi = sorted((p0, target))
    search = find_edges(base, field_name, direction=direction, engine=engine, with_gaits=False,
                        p_range=field_range(field_name))
    flip = next((r for r in search.edges if r.kind == "period_doubling" and lo <= r.value <= hi), None)
    if flip is None:
        return {"found": False, "reason": f"no period doubling between {field_name} = {p0:g} and {target:g}"}
    eng = resolve_engine(engine)
    wmap = WalkerMap(base, field_name, eng)
    ds, ds_max = default_steps(field_name)
    # the range ends at the target (the branch lands on it) and reaches one small step past the flip on its
    # other side: there the two-step orbit of a subcritical flip starts, and its branch ends at once
    p_range = (flip.value - ds, target) if direction > 0 else (target, flip.value + ds)
    pd = switch_period_doubling(wmap.problem(), flip.edge, p_range=p_range, ds=ds, ds_max=ds_max)
    pts = [] if pd.branch is None else pd.branch.points
    hit = next((pt for pt in pts if abs(pt.p - target) <= 1e-9 * max(1.0, abs(target))), None)
    if hit is None:
        why = pd.reason or (pd.branch.end if pd.branch is not None else "no branch")
        if pd.branch is not None and pd.side == -direction:
            why = f"it branches off on the other side of the flip, {field_name} {'<' if pd.side < 0 else '>'} " \
                  f"{flip.value:.6g}"
        return {"found": False, "flip": flip.to_dict(), "reason": f"the two-step branch does not reach "
                f"{field_name} = {target:g} ({why})"}
    steps = orbit_measures(wmap, hit.v, hit.p, 2)
    return {"found": True, "flip": flip.to_dict(), "stable": bool(hit.stable),
            "multipliers": json_complex(hit.multipliers), "fixed_point": [json_number(x) for x in np.asarray(hit.v)],
            "steps": steps, **_asymmetry(steps)}
