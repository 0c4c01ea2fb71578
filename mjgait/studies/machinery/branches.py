"""Continuation branches, edge bisection and grid rows, as generators of points to solve.

A branch yields :class:`Point` (solve this; the driver sends back its record),
:class:`Emit` (a record made without solving: a skipped point) and :class:`Spawn`
(start more branches, run in parallel). The driver is :mod:`mjgait.studies.machinery.runner`.

* ``sweep``: the gait at ``axis.start`` is solved first; two branches then run
  up and down, each point warm-started from the last stable fixed point of its
  branch. A failed point is recorded and the branch goes on past it; after
  ``max_failures`` consecutive failures the branch ends and its remaining values
  are recorded as ``skipped``. Where the solver's fast path from a stable point gives no stable
  gait at the next value, the edge between them is located by continuation
  (:func:`mjgait.gait.edges.find_edges`, in the same task) and named (fold, period doubling,
  Neimark-Sacker, border) before the value is solved in full; past a fold or a border that value
  and the branch's remaining ones are skipped without a solve. A solver without a fast path locates
  at the first failure instead (role ``locate``). Where no edge is located (other solvers, held
  targets), the edge is bisected to ``edge_tol`` (role ``edge``; :func:`mjgait.gait.bisect.bisection`).
* ``grid``: a continuation along ``rows`` at ``axis.start`` seeds one independent
  continuation along ``axis`` per row value.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass, field
from typing import Any

from mjgait.gait.bisect import bisection
from mjgait.gait.record import as_float, failed_record
from mjgait.studies.machinery.files import Axis, Study
from mjgait.studies.machinery.points import PUSHOFF_OPTION, beyond_edge, ends_branch
from mjgait.walker.results import Status

__all__ = ["Ctx", "Emit", "Point", "Spawn", "study_root"]


@dataclass
class Point:
    """A point to solve: ``key`` is unique and deterministic within the study."""

    key: str
    params: dict[str, float]
    carry: dict[str, Any] | None
    meta: dict[str, Any]
    targets: dict[str, Any] | None = None
    kwargs: dict[str, Any] | None = None
    #: not a gait to solve but the edge to locate between two values (see points.locate_edge)
    locate: dict[str, Any] | None = None
    #: solve the gait, but where the fast path from the neighbour fails, locate the edge between the neighbour
    #: and this point first, and skip the point when the branch ends before it (see points._probe)
    probe: dict[str, Any] | None = None


@dataclass
class Emit:
    """A record produced without solving (a skipped point)."""

    key: str
    record: dict[str, Any]


@dataclass
class Spawn:
    """Start more branches (they run in parallel with the spawning one)."""

    branches: list[Generator]


def _edge_midpoint(a: float, b: float) -> float:
    """The middle of an edge's bracket, rounded to 12 decimals (short keys in the journal)."""
    return float(round(0.5 * (a + b), 12))


def _ok(rec: dict[str, Any]) -> bool:
    return rec.get("status") == Status.OK


def _key(role: str, values: dict[str, float]) -> str:
    return role + "|" + "|".join(f"{k}={v!r}" for k, v in sorted(values.items()))


def _carry_of(rec: dict[str, Any], prev: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """What the next point of a branch starts from: the fixed point, its parameters and Jacobian,
    and (``prev``, the carry before it) the fixed point before it, for a secant predictor."""
    if not _ok(rec):
        return None
    c: dict[str, Any] = {"fixed_point": rec["fixed_point"], "params": rec.get("params")}
    if rec.get("jacobian") is not None:
        c["jacobian"] = rec["jacobian"]
    if prev and prev.get("fixed_point") is not None:
        c["prev"] = {"fixed_point": prev["fixed_point"], "params": prev.get("params"),
                     "jacobian": prev.get("jacobian")}
    if "adjusted" in rec:
        c["adjust"] = list(rec["adjusted"].values())
        c["jac"] = rec.get("carry_jac")
    return c


@dataclass
class Ctx:
    """What every branch of one study needs."""

    study: Study
    targets: dict[str, Any] | None = None
    #: extra solver options (the constant push-off direction)
    kwargs: dict[str, Any] = field(default_factory=dict)
    #: locate each branch's edge by continuation (the default solver on the engines' step maps; held-target
    #: studies and other solvers bisect as before)
    locate_edges: bool = False

    def params(self, values: dict[str, float], carry: dict[str, Any] | None) -> dict[str, float]:
        p = {**self.study.base, **values}
        if self.targets and carry and carry.get("adjust"):
            p.update(zip(self.targets["adjust"], carry["adjust"], strict=True))
        return p


def _locate(ctx: Ctx, axis: Axis, fixed_vals: dict[str, float], a: float, b: float, carry: dict | None,
            name: str) -> Generator[Any, Any, dict[str, Any] | None]:
    """Locate the edge between the stable value ``a`` and the failed value ``b`` (its record's ``located``,
    or None where the continuation finds none: the failure was the solver's, and bisection decides)."""
    if not ctx.locate_edges or ctx.targets is not None or carry is None:
        return None
    vals = {**fixed_vals, axis.param: a}
    rec = yield Point(_key("locate", vals), ctx.params(vals, carry), carry, {"role": "locate", "branch": name},
                      None, ctx.kwargs, {"param": axis.param, "direction": 1 if b > a else -1, "p_range": [a, b]})
    loc = rec.get("located")
    return loc if loc and min(a, b) <= loc["value"] <= max(a, b) else None


def _branch(ctx: Ctx, axis: Axis, values: list[float], fixed_vals: dict[str, float], carry: dict | None,
            name: str, fails: int = 0,
            on_point: Callable[[float, dict, dict | None], Iterable] | None = None
            ) -> Generator[Any, Any, dict[str, Any]]:
    """Continuation along ``axis`` over ``values`` (in order), then the edge.

    ``carry`` warm-starts the first point; ``fails`` counts failures already seen
    (a failed seed). ``on_point(value, record, last_stable_carry)`` may yield more
    items (spawns). Each point after a stable one is a probe (:func:`mjgait.studies.machinery.points._probe`):
    where the fast path from its neighbour gives no stable gait, the edge between the two is located by
    continuation before the point is solved in full, and the point itself is skipped when the branch ends
    (a fold, a border) before it: no Newton solve fails past the edge. Past a fold or a border the branch has
    no gait nearby, so its remaining values are recorded as skipped without a solve. A failure with no probe
    behind it (a solver without a fast path) locates the edge then (:func:`_locate`). Where no edge is
    located, the edge is bisected as before. Returns a summary with the edge found.
    """
    last_ok_v: float | None = None
    last_ok_carry = carry
    first_fail_after_ok: float | None = None
    last_fail_reason = ""
    stopped_at: float | None = None
    located: dict[str, Any] | None = None
    for v in values:
        vals = {**fixed_vals, axis.param: v}
        meta = {"role": "grid", "branch": name}
        if fails >= axis.max_failures or ends_branch(located):
            key = _key("grid", vals)
            if ends_branch(located) and fails < axis.max_failures:
                why = f"{beyond_edge(located)}: no periodic gait nearby on this branch"
            else:
                why = (f"branch {name} ended after {axis.max_failures} consecutive failures "
                       f"(last at {axis.param}={stopped_at:g}: {last_fail_reason})")
            rec = failed_record(Status.SKIPPED, why)
            rec.update(meta=meta, params=ctx.params(vals, None))
            yield Emit(key, rec)
            if on_point:
                yield from on_point(v, rec, last_ok_carry)
            continue
        probe = None
        if ctx.locate_edges and ctx.targets is None and located is None and last_ok_v is not None \
                and first_fail_after_ok is None and last_ok_carry is not None:
            probe = {"param": axis.param, "direction": 1 if v > last_ok_v else -1, "p_range": [last_ok_v, v]}
        rec = yield Point(_key("grid", vals), ctx.params(vals, last_ok_carry), last_ok_carry, meta,
                          ctx.targets, ctx.kwargs, probe=probe)
        probed = probe is not None and "located" in rec
        if probed and located is None:
            loc = rec.get("located")
            located = loc if loc and min(last_ok_v, v) <= loc["value"] <= max(last_ok_v, v) else None
        if _ok(rec):
            last_ok_v, last_ok_carry, fails, first_fail_after_ok = v, _carry_of(rec, last_ok_carry), 0, None
        else:
            fails += 1
            stopped_at, last_fail_reason = v, rec.get("reason", "")
            if first_fail_after_ok is None and last_ok_v is not None:
                first_fail_after_ok = v
                if located is None and not probed:
                    located = yield from _locate(ctx, axis, fixed_vals, last_ok_v, v, last_ok_carry, name)
        if on_point:
            yield from on_point(v, rec, last_ok_carry)
    return (yield from _summary(ctx, axis, fixed_vals, name, last_ok_v, last_ok_carry, first_fail_after_ok,
                                last_fail_reason, located))


def _summary(ctx: Ctx, axis: Axis, fixed_vals: dict[str, float], name: str, last_ok_v: float | None,
             ca: dict | None, first_fail: float | None, reason_b: str, located: dict[str, Any] | None
             ) -> Generator[Any, Any, dict[str, Any]]:
    """The branch's edge: the located one (its kind, value, critical multiplier, constraint and gait), else
    the bisection of the bracket between the last stable and the first failed value."""
    summary: dict[str, Any] = {"branch": name, "param": axis.param, **{k: v for k, v in fixed_vals.items()},
                               "last_stable": last_ok_v, "first_failed": first_fail, "edge": None,
                               "edge_tol": axis.edge_tol, "reason": ""}
    if last_ok_v is None:
        summary["reason"] = "no stable point on this branch"
        return summary
    if first_fail is None:
        summary["reason"] = "stable up to the end of the range"
        return summary
    if located is not None:
        summary.update({k: located[k] for k in ("kind", "value", "multiplier", "constraint", "meaning", "tol",
                                                "multipliers", "gait", "fixed_point")})
        summary.update(edge=located["value"], edge_tol=located["tol"],
                       reason=f"{located['kind'].replace('_', ' ')}: {located['meaning']}")
        return summary
    a, b = last_ok_v, first_fail
    if axis.edge_tol is not None:  # each trial warm-started from the last stable one
        search = bisection(a, b, axis.edge_tol, midpoint=_edge_midpoint)
        try:
            m = next(search)
            while True:
                vals = {**fixed_vals, axis.param: m}
                rec = yield Point(_key("edge", vals), ctx.params(vals, ca), ca, {"role": "edge", "branch": name},
                                  ctx.targets, ctx.kwargs)
                if _ok(rec):
                    ca = _carry_of(rec, ca)
                else:
                    reason_b = rec.get("reason", "")
                m = search.send(_ok(rec))
        except StopIteration as stop:
            a, b = stop.value
    summary.update(edge=a, first_failed=b, reason=reason_b)
    return summary


def study_root(ctx: Ctx, reference: dict[str, Any]) -> Generator[Any, Any, dict[str, Any]]:
    """Solve the start point, then spawn the continuation branches."""
    st = ctx.study
    axis = st.axis
    assert axis is not None
    start_vals = {axis.param: axis.start}
    if st.rows is not None:
        start_vals[st.rows.param] = st.rows.start
    rec = yield Point(_key("grid", start_vals), ctx.params(start_vals, None), None,
                       {"role": "grid", "branch": "start"}, None)
    reference.update(rec)
    if ctx.study.targets is not None:
        if _ok(rec):
            ctx.targets = {"hold": list(st.targets.hold), "adjust": list(st.targets.adjust),
                           "tol": st.targets.tol, "reference": {h: rec[h] for h in st.targets.hold}}
        else:
            ctx.targets = {"hold": list(st.targets.hold), "adjust": list(st.targets.adjust),
                           "tol": st.targets.tol, "reference": {h: float("nan") for h in st.targets.hold}}
    if st.pushoff_direction == "constant":
        # the reference gait's absolute push-off direction (NaN: not reported, every point fails)
        ctx.kwargs[PUSHOFF_OPTION] = math.radians(as_float(rec.get("pushoff_direction_deg", float("nan"))))
    carry = _carry_of(rec)
    fails0 = 0 if _ok(rec) else 1
    def both_ways(ax: Axis, fixed: dict[str, float], c: dict | None, name: str, nf: int,
                  on_point: Callable | None = None) -> Spawn:
        up, down = ax.values_up()[1:], ax.values_down()
        return Spawn([_branch(ctx, ax, vals, fixed, c, name + sign, nf, on_point)
                       for vals, sign in ((up, "+"), (down, "-")) if vals])

    if st.rows is None:
        yield both_ways(axis, {}, carry, axis.param, fails0)
        return {"branch": "start", "record_status": rec["status"]}
    rows = st.rows

    def spawn_row(rv: float, rrec: dict[str, Any], fallback: dict | None) -> Iterable:
        # a row whose seed failed starts from its seed branch's last stable gait
        rcarry = _carry_of(rrec) or fallback
        nf = 0 if _ok(rrec) else 1
        fixed = {rows.param: rv}
        yield both_ways(axis, fixed, rcarry, f"{axis.param}@{rows.param}={rv:g}", nf)

    yield from spawn_row(rows.start, rec, None)
    ax0 = {axis.param: axis.start}
    yield both_ways(rows, ax0, carry, rows.param, fails0, spawn_row)
    return {"branch": "start", "record_status": rec["status"]}
