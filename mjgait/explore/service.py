"""The explorer's computations: warm-started analytic gaits, the page's payload, the crouch edge.

Everything the HTTP layer answers is built here, so it can be tested and timed
without a server. The page's gait object is the CLI's (:func:`mjgait.gait.record.gait_json`)
with what the page draws added under extra keys.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import OrderedDict
from typing import Any, Callable

import numpy as np

from mjgait.explore.words import status_words
from mjgait.explore.workers import JobCancelled
from mjgait.gait.record import gait_difference, gait_json
from mjgait.gait.record import json_safe as _clean
from mjgait.walker.params import ParamError, WalkerParams

__all__ = [
    "SLIDERS", "slider_specs", "parse_point", "AnalyticService", "gait_payload", "compare_payload",
    "crouch_edge", "mujoco_gait_json", "analytic_seed", "warm_mujoco", "ParamError",
]

#: the sliders: (query name, WalkerParams field, slider step in the field's unit)
SLIDERS = (("crouch", "crouch_deg", 0.5), ("pushoff", "pushoff_Ns", 1.0), ("hip_k", "hip_k_Nm_per_rad", 0.1))
#: engines the API accepts (a slider on an open bound stops one step inside it)
ENGINES = ("analytic", "mujoco")
#: samples of one step in the trajectory drawn by the page
TRAJECTORY_SAMPLES = 90


def slider_specs() -> list[dict[str, Any]]:
    """Name, label, range, unit and step of each slider, read from WalkerParams' field metadata."""
    fields = {f.name: f for f in dataclasses.fields(WalkerParams)}
    out = []
    for query, name, step in SLIDERS:
        f = fields[name]
        lo, hi, lo_open, hi_open = f.metadata["range"]
        out.append({
            "query": query, "field": name, "unit": f.metadata["unit"], "default": f.default,
            "min": lo + step if lo_open else lo, "max": hi - step if hi_open else hi, "step": step,
            "bounds": [lo, hi], "open": [lo_open, hi_open],
        })
    return out


def _number(query: str, text: str) -> float:
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise ParamError(f"{query} must be a number, got {text!r}") from None
    if not math.isfinite(x):
        raise ParamError(f"{query} must be a finite number, got {text!r}")
    return x


def parse_point(query: dict[str, str]) -> tuple[WalkerParams, str]:
    """WalkerParams and engine of a query (crouch, pushoff, hip_k, engine); ParamError in the CLI's words."""
    known = {q for q, _, _ in SLIDERS} | {"engine"}
    unknown = sorted(set(query) - known)
    if unknown:
        raise ParamError(f"unknown parameter {unknown[0]!r}: use crouch, pushoff, hip_k, engine")
    engine = query.get("engine", "analytic")
    if engine not in ENGINES:
        raise ParamError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    values = {name: _number(q, query[q]) for q, name, _ in SLIDERS if q in query}
    return WalkerParams(**values), engine


def _key(p: WalkerParams) -> tuple[float, float, float]:
    return (p.crouch_deg, p.pushoff_Ns, p.hip_k_Nm_per_rad)


def _scaled_distance(a: WalkerParams, b: WalkerParams) -> float:
    from mjgait.gait.continuation import CONTINUATION_STEP

    return float(np.max(np.abs(np.subtract(_key(a), _key(b))) / CONTINUATION_STEP))


class AnalyticService:
    """Analytic gaits, each warm-started from the nearest gait solved before (continuation).

    Solves run one at a time (the numba code holds the GIL, so threads would gain
    nothing); every answer is for exactly the parameters asked, whatever the order
    of the requests. Solved gaits are kept (``max_cached``) as start points and answers.

    Where the warm start finds no periodic gait, the answer is the CLI's (``find_gait``
    continued from the nominal gait): a failed continuation ends in a Newton solve from
    wherever the walk stalled, so its status (and reason) depends on where it started
    (crouch 40 deg at 40 N s: ``invalid_state`` continued from crouch 28, ``stance_foot_lift``
    from the nominal gait), and the page must say what ``mjgait run`` says.
    """

    def __init__(self, *, max_cached: int = 256) -> None:
        self._lock = threading.Lock()
        self._gaits: OrderedDict[tuple, Any] = OrderedDict()
        self._max = max_cached

    def _nearest(self, p: WalkerParams):
        best, dist = None, math.inf
        for g in self._gaits.values():
            if g.fixed_point is None:
                continue
            d = _scaled_distance(g.params, p)
            if d < dist:
                best, dist = g, d
        return best

    def gait(self, p: WalkerParams):
        """The analytic PeriodicGait at ``p`` (continued from the nearest solved one)."""
        return self.solve(p)[0]

    def solve(self, p: WalkerParams) -> tuple[Any, bool]:
        """(the analytic PeriodicGait at ``p``, whether it was a cached answer)."""
        from mjgait.gait.continuation import find_gait

        with self._lock:
            hit = self._gaits.get(_key(p))
            if hit is not None:
                self._gaits.move_to_end(_key(p))
                return hit, True
            start = self._nearest(p)
            if start is None:
                g = find_gait(p, engine="analytic")
            else:
                g = find_gait(p, engine="analytic", guess=start.fixed_point, guess_params=start.params)
                if not g.periodic:  # the CLI's answer (see the class docstring)
                    g = find_gait(p, engine="analytic")
            self._gaits[_key(p)] = g
            while len(self._gaits) > self._max:
                self._gaits.popitem(last=False)
            return g, False


def _trajectory(gait) -> dict[str, Any]:
    """Stick-figure points of one step (role-labelled), resampled evenly in time, for the page."""
    from mjgait.walker.geometry import segment_points

    step = gait.step
    T = float(step.step_time_s)
    t = np.linspace(0.0, T, TRAJECTORY_SAMPLES)
    tt = step.t - step.t[0]
    q = np.stack([np.interp(t, tt, step.q[:, j]) for j in range(6)], axis=1)
    pts = segment_points(q, gait.params)
    out: dict[str, Any] = {"t_s": t, "step_time_s": T, "step_length_m": float(step.step_length_m)}
    for name in ("hip", "knee_st", "ankle_st", "knee_sw", "ankle_sw"):
        out[name] = np.round(pts[name], 5)
    for role in ("st", "sw"):
        out[f"sole_{role}"] = np.round(pts[f"sole_{role}"][:, ::3, :], 5)
    return out


def _cycle(gait) -> dict[str, Any]:
    from mjgait.gait.measures import cycle_angles

    c = cycle_angles(gait.step)
    return {k: np.round(v, 4) for k, v in c.items()}


def gait_payload(gait, *, with_trajectory: bool = True) -> dict[str, Any]:
    """``gait_json(gait)`` (the CLI's object) plus what the page draws, under extra keys.

    Extra keys: ``words`` (the status in plain words, :mod:`mjgait.explore.words`),
    ``floquet_complex`` ([re, im] of each multiplier), ``events``
    ([name, s] in the step), ``cycle`` (one leg's angles over the gait cycle, deg),
    ``trajectory`` (points of the stick figure over one step, m).
    """
    out = gait_json(gait)
    out["words"] = status_words(out["status"])
    out["floquet_complex"] = [] if gait.floquet is None else [[float(z.real), float(z.imag)] for z in gait.floquet]
    ok = gait.periodic and gait.step is not None and gait.step.t.size > 1
    out["events"] = [[n, float(t)] for n, t in gait.step.events] if ok else []
    out["cycle"] = _cycle(gait) if ok else None
    out["trajectory"] = _trajectory(gait) if ok and with_trajectory else None
    return _clean(out)


def compare_payload(analytic: dict[str, Any], mujoco: dict[str, Any]) -> dict[str, Any]:
    """``{"analytic", "mujoco", "difference"}`` as ``python -m mjgait.cli.run --compare --json -`` gives."""
    return {"analytic": analytic, "mujoco": mujoco, "difference": _clean(gait_difference(analytic, mujoco))}


# --- run in the background worker process ----------------------------------------------------


def mujoco_gait_json(crouch_deg: float, pushoff_Ns: float, hip_k_Nm_per_rad: float,
                     seed: tuple | None = None) -> dict[str, Any]:
    """The MuJoCo gait's payload at one point (the worker process's job).

    ``seed``: the analytic gait at the same point as the page shows it, ``(fixed point, Jacobian)`` as
    tuples (:func:`analytic_seed`). MuJoCo's Newton starts there with the analytic Jacobian as its first
    estimate: what ``find_gait(engine="mujoco")`` does after solving the analytic gait itself, so the
    worker skips that solve (a continuation from the nominal gait: tens of analytic step maps). Without
    a seed, or where the seeded Newton fails, the gait is found as the CLI finds it.
    """
    from mjgait.gait.continuation import find_gait

    p = WalkerParams(crouch_deg=crouch_deg, pushoff_Ns=pushoff_Ns, hip_k_Nm_per_rad=hip_k_Nm_per_rad)
    if seed is not None:
        from mjgait.gait.solve import solve_gait

        t0 = time.perf_counter()
        fp, jac = (np.asarray(x, dtype=float) for x in seed)
        g = solve_gait(p, fp, engine="mujoco", jacobian=jac if jac.size else None)
        if g.periodic:
            g.solve_time_s = time.perf_counter() - t0
            return gait_payload(g)
    return gait_payload(find_gait(p, engine="mujoco"))


def analytic_seed(gait) -> tuple | None:
    """``(fixed point, Jacobian)`` of an analytic gait as hashable tuples (the worker job's argument
    and part of its cache key), or None where it is not periodic (no seed: MuJoCo solves its own way)."""
    if gait is None or not gait.periodic or gait.fixed_point is None:
        return None
    jac = () if gait.jacobian is None else tuple(map(tuple, np.asarray(gait.jacobian, dtype=float).tolist()))
    return tuple(np.asarray(gait.fixed_point, dtype=float).tolist()), jac


def warm_mujoco(threads: int = 1) -> None:
    """Load MuJoCo's model and compiled step loop and run one recorded MuJoCo step map from the nominal
    analytic fixed point (a worker's warm-up: one map, so a respawned worker is soon ready), so that the
    page's first cross-check costs only its own step maps. ``threads`` > 1: the engine's
    :meth:`~mjgait.engines.mujoco.engine.MujocoEngine.step_many` then runs on that many threads, each of
    which is warmed the same way (one map each, at once)."""
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait

    p = WalkerParams()
    g = find_gait(p, engine="analytic")
    eng = get_engine("mujoco")
    eng.step(g.fixed_point, p, record=True)
    if threads > 1:
        eng.threads = threads
        eng.step_many([g.fixed_point] * threads, p)


def _good(g) -> bool:
    return bool(g.periodic and g.stable)


def crouch_edge(pushoff_Ns: float, hip_k_Nm_per_rad: float, *, step_deg: float = 2.0,
                tol_deg: float = 0.05, should_stop: Callable[[], bool] | None = None) -> dict[str, Any]:
    """The largest crouch (deg) with a stable analytic gait at this push-off and stiffness.

    Marches up in ``step_deg`` from crouch 0 (each gait warm-started from the last), then locates
    the edge in the first failing interval by continuation (:func:`mjgait.gait.edges.find_edges`:
    ``kind``, ``meaning``, the critical ``multiplier``), or bisects it to ``tol_deg`` where no edge is
    located. Returns ``edge_deg`` (None when not even crouch 0 walks), the status beyond the edge
    and the time taken.
    ``should_stop``: asked before each solve; when it says True the search raises
    :class:`mjgait.explore.workers.JobCancelled` (nobody waits for the answer any more).
    """
    from mjgait.gait.continuation import find_gait as _find

    def find_gait(*args, **kw):
        if should_stop is not None and should_stop():
            raise JobCancelled("nobody waits for this crouch edge any more")
        return _find(*args, **kw)

    t0 = time.perf_counter()
    hi_field = dataclasses.fields(WalkerParams)[0].metadata["range"][1]
    p = WalkerParams(pushoff_Ns=pushoff_Ns, hip_k_Nm_per_rad=hip_k_Nm_per_rad)
    good = find_gait(p, engine="analytic")
    if not _good(good):
        return {"edge_deg": None, "status": good.status, "words": status_words(good.status), "reason": good.reason,
                "pushoff_Ns": pushoff_Ns, "hip_k_Nm_per_rad": hip_k_Nm_per_rad,
                "time_s": time.perf_counter() - t0}
    bad_c, bad = None, None
    c = 0.0
    while c + step_deg < hi_field:
        g = find_gait(p.replace(crouch_deg=c + step_deg), engine="analytic", guess=good.fixed_point,
                      guess_params=good.params)
        if not _good(g):
            bad_c, bad = c + step_deg, g
            break
        c, good = c + step_deg, g
    located = None
    if bad_c is not None:  # the edge between c and bad_c, located and named by continuation
        from mjgait.gait.edges import find_edges

        es = find_edges(good.params, "crouch_deg", direction=1, p_range=(c, bad_c), guess=good.fixed_point,
                        ds=step_deg / 20.0, ds_max=step_deg / 4.0, max_points=60, max_events=1, tail_points=2,
                        with_gaits=False)
        located = es.stable_edge
    if located is not None:
        return {"edge_deg": located.value, "kind": located.kind, "constraint": located.edge.constraint,
                "meaning": located.to_dict()["meaning"], "multiplier": located.edge.multiplier,
                "status": bad.status, "words": status_words(bad.status), "reason": bad.reason,
                "pushoff_Ns": pushoff_Ns, "hip_k_Nm_per_rad": hip_k_Nm_per_rad, "time_s": time.perf_counter() - t0}
    if bad_c is not None:
        lo = c
        while bad_c - lo > tol_deg:
            mid = 0.5 * (lo + bad_c)
            g = find_gait(p.replace(crouch_deg=mid), engine="analytic", guess=good.fixed_point,
                          guess_params=good.params)
            if _good(g):
                lo, good = mid, g
            else:
                bad_c, bad = mid, g
        c = lo
    return {"edge_deg": c, "status": None if bad is None else bad.status,
            "words": None if bad is None else status_words(bad.status),
            "reason": None if bad is None else bad.reason, "pushoff_Ns": pushoff_Ns,
            "hip_k_Nm_per_rad": hip_k_Nm_per_rad, "time_s": time.perf_counter() - t0}
