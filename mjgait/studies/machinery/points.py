"""Solving one study point: calling the periodic-gait solver, and the records of failed points.

A point's record is :func:`mjgait.gait.record.gait_record` of the solver's gait, or
:func:`~mjgait.gait.record.failed_record` when the parameters are invalid, the
solver lacks an option the study needs, or the solver raised (one failed point,
never the end of a sweep).
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import time
from collections.abc import Callable
from typing import Any

from mjgait.gait.record import failed_record, gait_record
from mjgait.studies.machinery.targets import solve_targets
from mjgait.walker.params import ParamError, WalkerParams
from mjgait.walker.results import Status

__all__ = ["DEFAULT_SOLVER", "PUSHOFF_OPTION", "SOLVER_DEFAULTS", "call_solver", "locate_edge", "resolve_solver",
           "shared_step_maps", "shares_step_maps", "solve_point"]

#: the periodic-gait solver, as "module:function"; called as f(params, engine=..., guess=...).
DEFAULT_SOLVER = "mjgait.gait.continuation:find_gait"
#: solver option giving an absolute push-off direction (rad from the vertical, + forward),
#: used by ``[pushoff] direction = "constant"``.
PUSHOFF_OPTION = "pushoff_angle_rad"
#: options given to the solver when it accepts them (none: the solver's own defaults, which
#: decide the studies' statuses and range edges; fewer continuation halvings would make failed
#: points cheaper but can move an edge).
SOLVER_DEFAULTS: dict[str, Any] = {}

_SOLVERS: dict[str, tuple[Callable[..., Any], set[str]]] = {}


def resolve_solver(spec: str) -> tuple[Callable[..., Any], set[str]]:
    """Import "module:function" once per process; also return its keyword parameter names."""
    hit = _SOLVERS.get(spec)
    if hit is None:
        mod, _, name = spec.partition(":")
        if not mod or not name:
            raise ValueError(f"solver must be 'module:function', got {spec!r}")
        fn = getattr(importlib.import_module(mod), name)
        hit = (fn, set(inspect.signature(fn).parameters))
        _SOLVERS[spec] = hit
    return hit


def call_solver(solver: str, engine: str, params: dict[str, float], guess: list[float] | None,
                guess_params: dict[str, float] | None = None, kwargs: dict[str, Any] | None = None,
                carry: dict[str, Any] | None = None) -> dict[str, Any]:
    """One periodic-gait solve; ``guess`` (3,) is a fixed point at ``guess_params``. From a
    branch's ``carry``, the guess's Jacobian (``jacobian``, 3x3) and the fixed point before it
    (``prev``: ``fixed_point``, ``params``, ``jacobian``) go to a solver that takes ``guess_jacobian`` and
    ``guess_prev``. The record gets the gait's Jacobian (``jacobian``) for the next point."""
    fn, accepted = resolve_solver(solver)
    try:
        p = WalkerParams(**params)
    except (ParamError, TypeError) as e:
        return failed_record(Status.INVALID_STATE, f"invalid parameters: {e}")
    import numpy as np

    kw: dict[str, Any] = {}
    if guess is not None:
        kw["guess"] = np.asarray(guess, dtype=float)
        if guess_params is not None and "guess_params" in accepted:
            kw["guess_params"] = WalkerParams(**guess_params)
    c = carry or {}
    if guess is not None and c.get("jacobian") is not None and "guess_jacobian" in accepted:
        kw["guess_jacobian"] = np.asarray(c["jacobian"], dtype=float)
    prev = c.get("prev")
    if guess is not None and prev and prev.get("fixed_point") is not None and prev.get("params") is not None \
            and "guess_prev" in accepted:
        kw["guess_prev"] = (np.asarray(prev["fixed_point"], dtype=float), WalkerParams(**prev["params"]),
                            None if prev.get("jacobian") is None else np.asarray(prev["jacobian"], dtype=float))
    for k, v in SOLVER_DEFAULTS.items():
        if k in accepted:
            kw[k] = v
    for k, v in (kwargs or {}).items():
        if k not in accepted:
            return failed_record(Status.ERROR, f"solver {solver} has no option {k!r} (needed by this study)")
        kw[k] = v
    try:
        gait = fn(p, engine=engine, **kw)
    except Exception as e:  # a solver crash is one failed point, never the end of the sweep
        return failed_record(Status.ERROR, f"{type(e).__name__}: {e}")
    if gait is None:  # fast_only: the fast path gave no stable gait, nothing else was tried
        rec = failed_record(Status.NOT_CONVERGED, "the fast path from the neighbour gave no stable gait")
        rec["fast_failed"] = True
        return rec
    rec = gait_record(gait)
    jac = getattr(gait, "jacobian", None)
    if rec.get("fixed_point") is not None and jac is not None and np.all(np.isfinite(jac)):
        rec["jacobian"] = np.asarray(jac, dtype=float).tolist()
    return rec


def shares_step_maps(engine: str) -> bool:
    """Whether the engine can share its step maps between the processes of a sweep."""
    from mjgait.engines.registry import get_engine

    try:
        eng = get_engine(engine)
    except (ValueError, ImportError):  # an unknown engine fails in the points (a failed record each)
        return False
    return callable(getattr(eng, "share_step_maps", None))


def shared_step_maps(engine: str, folder: str | None) -> contextlib.AbstractContextManager:
    """The engine's step maps come from and go to the sweep's memo ``folder`` (None: not)
    (see :mod:`mjgait.engines.mujoco.memo`: a step map is a pure function of its input, and the
    points past a stability edge repeat each other's)."""
    if not folder or not shares_step_maps(engine):
        return contextlib.nullcontext()
    from mjgait.engines.registry import get_engine

    return get_engine(engine).share_step_maps(folder)


def locate_edge(task: dict[str, Any]) -> dict[str, Any]:
    """The edge between a branch's last stable point and its first failed one, located by continuation
    (:func:`mjgait.gait.edges.find_edges`) from the stable point's fixed point (``carry``) towards the failed
    value. ``task["locate"]``: ``param``, ``direction`` (+1/-1) and ``p_range`` (the two values). The record
    (status ok, no gait of its own) holds ``located``: the edge record where the stable gait ends, or None
    (the continuation found none before the failed value: the failure is the solver's, not an edge)."""
    from mjgait.gait.edges import find_edges

    loc, carry = task["locate"], task.get("carry") or {}
    rec = failed_record(Status.OK, "")
    try:
        p = WalkerParams(**task["params"])
        lo, hi = sorted(loc["p_range"])
        span = hi - lo
        es = find_edges(p, loc["param"], direction=int(loc["direction"]), engine=task["engine"],
                        p_range=(lo, hi), guess=carry.get("fixed_point"), ds=span / 20.0, ds_max=span / 4.0,
                        max_points=60, step_options=task.get("kwargs") or None, max_events=1)
    except (ParamError, ValueError, ArithmeticError) as e:
        rec.update(status=Status.ERROR, reason=f"edge not located: {type(e).__name__}: {e}")
        rec["located"] = None
        return rec
    st = es.stable_edge
    rec["located"] = None if st is None else st.to_dict()
    rec["reason"] = "" if st is not None else f"no edge before the failed point ({es.branch.end})"
    return rec


def beyond_edge(loc: dict[str, Any]) -> str:
    """Where a point lies: "beyond the <kind> (<constraint>) at <param> = <value>" of a located edge."""
    c = f" ({loc['constraint']})" if loc.get("constraint") else ""
    return f"beyond the {loc['kind'].replace('_', ' ')}{c} at {loc['param']} = {loc['value']:.6g}"


#: kinds of edge past which a branch has no periodic gait nearby (past a period doubling or a Neimark-Sacker the
#: symmetric gait goes on, unstable)
ENDS_BRANCH = ("fold", "border")
#: borders of the mode sequence, not failures (knee strike after heel strike, a toe pivot that starts or ends):
#: the gait goes on past them in another sequence of modes
MODE_BORDERS = ("knee_strike_lead_s", "stance_foot_past_toe_rad")


def ends_branch(loc: dict[str, Any] | None) -> bool:
    """Whether a located edge (an edge record's dict) leaves its branch without a periodic gait nearby."""
    return bool(loc) and loc["kind"] in ENDS_BRANCH and loc.get("constraint") not in MODE_BORDERS


def _probe(task: dict[str, Any], call: Callable[[dict[str, Any] | None], dict[str, Any]]) -> dict[str, Any]:
    """A point that may lie past its branch's edge (``task["probe"]``: the locate of :func:`locate_edge` from the
    last stable point to this one): the solver's fast path first; where it gives no stable gait, the edge is
    located before anything else, and the point is skipped when the branch ends (a fold, a border) before it,
    else solved in full. The record carries ``located`` whenever the edge was looked for."""
    kw = dict(task.get("kwargs") or {})
    if "fast_only" not in resolve_solver(task["solver"])[1]:  # a solver without a fast path: solved in full
        return call(task.get("kwargs"))
    rec = call({**kw, "fast_only": True})
    if not rec.get("fast_failed"):
        return rec
    carry = task.get("carry") or {}
    loc_task = {**task, "locate": task["probe"], "params": {**task["params"], **(carry.get("params") or {})}}
    located = locate_edge(loc_task).get("located")
    lo, hi = sorted(task["probe"]["p_range"])
    if ends_branch(located) and lo <= located["value"] <= hi:
        rec = failed_record(Status.SKIPPED, f"{beyond_edge(located)}: no periodic gait nearby on this branch")
    else:
        rec = call(task.get("kwargs"))
    rec["located"] = located
    return rec


def solve_point(task: dict[str, Any]) -> dict[str, Any]:
    """Solve one point (runs in a worker process or on a Dask worker).

    ``task``: ``solver`` ("module:function"), ``engine``, ``params`` (WalkerParams
    overrides), ``carry`` (None or ``{"fixed_point": [3 floats], ...}`` from the
    previous point), ``targets`` (None or the held-measure spec), ``step_memo`` (None or the
    sweep's folder of shared step maps, :func:`shared_step_maps`). Returns the
    record fields (plain JSON types) plus ``solve_time_s``.
    """
    t0 = time.perf_counter()
    carry = task.get("carry") or {}
    kwargs = task.get("kwargs")
    with shared_step_maps(task["engine"], task.get("step_memo")):
        if task.get("locate"):
            rec = locate_edge(task)
        elif task.get("probe") and not task.get("targets"):
            rec = _probe(task, lambda kw: call_solver(task["solver"], task["engine"], task["params"],
                                                      carry.get("fixed_point"), carry.get("params"), kw, carry))
        elif task.get("targets"):
            def call(pv: dict[str, float], guess: list[float] | None, gparams: dict[str, float] | None) -> dict:
                return call_solver(task["solver"], task["engine"], pv, guess, gparams, kwargs)

            rec = solve_targets(call, task["params"], carry, task["targets"])
        else:
            rec = call_solver(task["solver"], task["engine"], task["params"], carry.get("fixed_point"),
                              carry.get("params"), kwargs, carry)
    rec.pop("_params", None)
    rec["solve_time_s"] = time.perf_counter() - t0
    return rec
