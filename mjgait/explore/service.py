"""The explorer's computations: warm-started analytic gaits, the page's payload, the crouch edge.

Everything the HTTP layer answers is built here, so it can be tested and timed
without a server. This is the one module of :mod:`mjgait.explore` that imports the
CLI's JSON schema (:func:`mjgait.cli.run.gait_json`) and its engine difference.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import OrderedDict
from typing import Any

import numpy as np

from mjgait.cli.run import _difference, gait_json  # the one import of the CLI's schema
from mjgait.gait.record import json_safe as _clean
from mjgait.walker.params import ParamError, WalkerParams

__all__ = [
    "SLIDERS", "slider_specs", "parse_point", "AnalyticService", "gait_payload", "compare_payload",
    "crouch_edge", "mujoco_gait_json", "ParamError",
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
        from mjgait.gait.continuation import find_gait

        with self._lock:
            hit = self._gaits.get(_key(p))
            if hit is not None:
                self._gaits.move_to_end(_key(p))
                return hit
            start = self._nearest(p)
            if start is None:
                g = find_gait(p, engine="analytic")
            else:
                g = find_gait(p, engine="analytic", guess=start.fixed_point, guess_params=start.params)
                if g.fixed_point is None and _scaled_distance(start.params, p) > 1.0:
                    # a long continuation that stalled (e.g. round a fold): try from the nominal gait;
                    # next to a solved gait a failure means the edge, so no second search there
                    g2 = find_gait(p, engine="analytic")
                    if g2.fixed_point is not None:
                        g = g2
            self._gaits[_key(p)] = g
            while len(self._gaits) > self._max:
                self._gaits.popitem(last=False)
            return g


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

    Extra keys: ``floquet_complex`` ([re, im] of each multiplier), ``events``
    ([name, s] in the step), ``cycle`` (one leg's angles over the gait cycle, deg),
    ``trajectory`` (points of the stick figure over one step, m).
    """
    out = gait_json(gait)
    out["floquet_complex"] = [] if gait.floquet is None else [[float(z.real), float(z.imag)] for z in gait.floquet]
    ok = gait.periodic and gait.step is not None and gait.step.t.size > 1
    out["events"] = [[n, float(t)] for n, t in gait.step.events] if ok else []
    out["cycle"] = _cycle(gait) if ok else None
    out["trajectory"] = _trajectory(gait) if ok and with_trajectory else None
    return _clean(out)


def compare_payload(analytic: dict[str, Any], mujoco: dict[str, Any]) -> dict[str, Any]:
    """``{"analytic", "mujoco", "difference"}`` as ``python -m mjgait.cli.run --compare --json -`` gives."""
    return {"analytic": analytic, "mujoco": mujoco, "difference": _clean(_difference(analytic, mujoco))}


# --- run in the background worker process ----------------------------------------------------


def mujoco_gait_json(crouch_deg: float, pushoff_Ns: float, hip_k_Nm_per_rad: float) -> dict[str, Any]:
    """The MuJoCo gait's payload at one point (the worker process's job; as the CLI finds it)."""
    from mjgait.gait.continuation import find_gait

    p = WalkerParams(crouch_deg=crouch_deg, pushoff_Ns=pushoff_Ns, hip_k_Nm_per_rad=hip_k_Nm_per_rad)
    return gait_payload(find_gait(p, engine="mujoco"))


def _good(g) -> bool:
    return bool(g.periodic and g.stable)


def crouch_edge(pushoff_Ns: float, hip_k_Nm_per_rad: float, *, step_deg: float = 2.0,
                tol_deg: float = 0.05) -> dict[str, Any]:
    """The largest crouch (deg) with a stable analytic gait at this push-off and stiffness.

    Marches up in ``step_deg`` from crouch 0 (each gait warm-started from the last),
    then bisects the first failing interval to ``tol_deg``. Returns ``edge_deg`` (None
    when not even crouch 0 walks), the status beyond the edge and the time taken.
    """
    from mjgait.gait.continuation import find_gait

    t0 = time.perf_counter()
    hi_field = dataclasses.fields(WalkerParams)[0].metadata["range"][1]
    p = WalkerParams(pushoff_Ns=pushoff_Ns, hip_k_Nm_per_rad=hip_k_Nm_per_rad)
    good = find_gait(p, engine="analytic")
    if not _good(good):
        return {"edge_deg": None, "status": good.status, "reason": good.reason,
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
            "reason": None if bad is None else bad.reason, "pushoff_Ns": pushoff_Ns,
            "hip_k_Nm_per_rad": hip_k_Nm_per_rad, "time_s": time.perf_counter() - t0}
