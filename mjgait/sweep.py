"""Continuation sweeps and 2-D grids of periodic gaits; local processes or Dask; resumable.

Run a study file (see :mod:`mjgait.studies`)::

    python -m mjgait.sweep sweeps/crouch.toml [--engine analytic|mujoco] [--out DIR]
                           [--workers N] [--dask ADDRESS] [--resume]

How a study is computed
-----------------------
* ``sweep``: the gait at ``axis.start`` (the nominal gait) is solved first; two
  continuation branches then run in parallel, up and down, each point
  warm-started from the last stable fixed point of its branch. A failed point is
  recorded with its status and reason and the branch goes on past it; after
  ``max_failures`` consecutive failures the branch ends and its remaining values
  are recorded as ``skipped``. The edge of the stable range beyond the last
  stable point is then bisected to ``edge_tol`` (points with role ``edge``).
* ``grid``: a continuation along ``rows`` at ``axis.start`` seeds one independent
  continuation along ``axis`` per row value (each row keeps its own
  continuation, so rows run in parallel).
* ``[targets]``: per point, the adjusted parameters are solved (Newton, then
  Broyden updates) so that the held measures equal the reference gait's.
* ``[pushoff] direction = "constant"``: the push-off keeps the reference gait's
  absolute direction (the solver option :data:`PUSHOFF_OPTION`).

A point is *stable* (status ``ok``) when the solver returns status "ok", a
periodic gait and a stable one; a periodic but unstable gait gets ``unstable``.

Files in ``--out DIR`` (default ``sweep_out/<study>``)
-------------------------------------------------------
* ``points.jsonl``: the journal, one JSON object per finished point, appended,
  flushed and fsync'ed per point: a Ctrl-C or ``kill -9`` loses no finished
  point, and ``--resume`` replays it (continuation is deterministic, so the
  resumed sweep computes exactly what the uninterrupted one would have).
* ``results.csv``: one row per point, sorted (grid points by parameter value,
  then edge points); columns named as the results-JSON keys, ``energy_J.*``
  flattened. Written atomically at the end; identical for local, Dask and
  resumed runs (timings are kept out of it).
* ``results.json``: the study definition, engine, package versions, range edges,
  counts by status and wall time.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import importlib
import inspect
import io
import json
import math
import multiprocessing as mp
import os
import platform
import queue
import sys
import time
from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mjgait.params import ParamError, WalkerParams
from mjgait.studies.files import Axis, Study, StudyError, load_study
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, SECTION_NAMES, Status

__all__ = [
    "DEFAULT_SOLVER", "PUSHOFF_OPTION", "SweepOutcome", "csv_columns", "main", "read_results",
    "run_study", "solve_point", "synthetic_find_gait",
]

#: the periodic-gait solver, as "module:function"; called as f(params, engine=..., guess=...).
DEFAULT_SOLVER = "mjgait.gait.shooting:find_gait"
#: solver option giving an absolute push-off direction (rad from the vertical, + forward),
#: used by ``[pushoff] direction = "constant"``.
PUSHOFF_OPTION = "pushoff_angle_rad"
#: options given to the solver when it accepts them (none by default). E.g.
#: ``{"max_halvings": 3}`` makes failed points far cheaper (a failed point cost ~5 s
#: with find_gait's default of 8 halvings, 10x a stable one) but moved the crouch
#: edge from 27.5 to 27.19 deg in one test, so the solver's defaults are kept.
SOLVER_DEFAULTS: dict[str, Any] = {}
#: the gait parameters always written as CSV columns.
GAIT_PARAMS = ("crouch_deg", "pushoff_Ns", "hip_k_Nm_per_rad")
STATUS_SKIPPED = "skipped"
STATUS_ERROR = "error"
STATUS_TARGET = "target_not_reached"
JOURNAL_VERSION = 1


# ----------------------------------------------------------------------------- point solve

_SOLVERS: dict[str, tuple[Callable[..., Any], set[str]]] = {}


def _resolve_solver(spec: str) -> tuple[Callable[..., Any], set[str]]:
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


def _f(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def _gait_record(gait: Any) -> dict[str, Any]:
    """Flatten a PeriodicGait-like object into the JSON-able fields of one record."""
    m = dict(getattr(gait, "measures", None) or {})
    periodic = bool(getattr(gait, "periodic", False))
    stable = bool(getattr(gait, "stable", False))
    status = str(getattr(gait, "status", Status.SIM_ERROR))
    reason = str(getattr(gait, "reason", "") or "")
    if status == Status.OK and not periodic:
        status, reason = Status.NOT_CONVERGED, reason or "solver returned no periodic gait"
    elif status == Status.OK and not stable:
        fl = m.get("floquet_abs", getattr(gait, "floquet_abs", []))
        status = Status.UNSTABLE
        lam = max(map(_f, fl), default=float("nan"))
        reason = reason or f"largest Floquet multiplier magnitude {lam:.6g} >= 1"
    if status != Status.OK and not reason:
        reason = status
    rec: dict[str, Any] = {"status": status, "reason": reason, "periodic": periodic, "stable": stable}
    for k in MEASURE_KEYS:
        rec[k] = _f(m.get(k, float("nan")))
    en = m.get("energy_J") or {}
    for k in ENERGY_KEYS:
        rec[f"energy_J.{k}"] = _f(en.get(k, float("nan")))
    fl = m.get("floquet_abs", getattr(gait, "floquet_abs", None)) or []
    rec["floquet_abs"] = [_f(x) for x in fl]
    fp = getattr(gait, "fixed_point", None)
    rec["fixed_point"] = [_f(x) for x in fp] if fp is not None and periodic else None
    step = getattr(gait, "step", None)
    rec["knee_locked_by_impact"] = bool(getattr(step, "knee_locked_by_impact", False)) if step else False
    rec["pushoff_direction_deg"] = _f(getattr(step, "pushoff_direction_deg", m.get("pushoff_direction_deg")))
    return rec


def _failed_record(status: str, reason: str) -> dict[str, Any]:
    rec: dict[str, Any] = {"status": status, "reason": reason.replace("\n", " "), "periodic": False,
                           "stable": False}
    for k in MEASURE_KEYS:
        rec[k] = float("nan")
    for k in ENERGY_KEYS:
        rec[f"energy_J.{k}"] = float("nan")
    rec.update(floquet_abs=[], fixed_point=None, knee_locked_by_impact=False,
               pushoff_direction_deg=float("nan"))
    return rec


def _call_solver(solver: str, engine: str, params: dict[str, float], guess: list[float] | None,
                 guess_params: dict[str, float] | None = None, kwargs: dict[str, Any] | None = None
                 ) -> dict[str, Any]:
    """One periodic-gait solve; ``guess`` (3,) is a fixed point at ``guess_params``."""
    fn, accepted = _resolve_solver(solver)
    try:
        p = WalkerParams(**params)
    except (ParamError, TypeError) as e:
        return _failed_record(Status.INVALID_STATE, f"invalid parameters: {e}")
    import numpy as np

    kw: dict[str, Any] = {}
    if guess is not None:
        kw["guess"] = np.asarray(guess, dtype=float)
        if guess_params is not None and "guess_params" in accepted:
            kw["guess_params"] = WalkerParams(**guess_params)
    for k, v in SOLVER_DEFAULTS.items():
        if k in accepted:
            kw[k] = v
    for k, v in (kwargs or {}).items():
        if k not in accepted:
            return _failed_record(STATUS_ERROR, f"solver {solver} has no option {k!r} (needed by this study)")
        kw[k] = v
    try:
        gait = fn(p, engine=engine, **kw)
    except Exception as e:  # a solver crash is one failed point, never the end of the sweep
        return _failed_record(STATUS_ERROR, f"{type(e).__name__}: {e}")
    return _gait_record(gait)


def _solve_targets(solver: str, engine: str, params: dict[str, float], carry: dict[str, Any] | None,
                   targets: dict[str, Any], kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Adjust ``targets['adjust']`` so the held measures equal ``targets['reference']``.

    Newton on the relative residuals with a finite-difference Jacobian (or the one
    carried from the previous point), then Broyden updates. Each evaluation is a
    full periodic-gait solve warm-started from the last fixed point.
    """
    import numpy as np

    hold, adjust, tol = targets["hold"], targets["adjust"], float(targets["tol"])
    ref = np.array([targets["reference"][h] for h in hold], dtype=float)
    carry = carry or {}
    x = np.array(carry.get("adjust") or [params[a] for a in adjust], dtype=float)
    guess = carry.get("fixed_point")
    gparams = carry.get("params")
    J = np.array(carry["jac"], dtype=float) if carry.get("jac") is not None else None
    n_eval = 0

    def evaluate(xv: np.ndarray, g: list[float] | None) -> tuple[dict[str, Any], np.ndarray | None]:
        nonlocal n_eval
        n_eval += 1
        nonlocal gparams
        pv = {**params, **dict(zip(adjust, map(float, xv), strict=True))}
        rec = _call_solver(solver, engine, pv, g, gparams, kwargs)
        if rec["status"] == Status.OK:
            rec["_params"] = pv
        if rec["status"] != Status.OK:
            return rec, None
        return rec, np.array([rec[h] for h in hold], dtype=float) / ref - 1.0

    rec, r = evaluate(x, guess)
    if r is None:
        rec["reason"] = f"at {dict(zip(adjust, x.round(6).tolist(), strict=True))}: {rec['reason']}"
        return rec
    guess, gparams = rec["fixed_point"], rec["_params"]
    h = np.maximum(1e-3 * np.abs(x), 1e-3)
    for _ in range(12):
        if np.max(np.abs(r)) <= tol:
            break
        if J is None:
            J = np.empty((len(hold), len(adjust)))
            for j in range(len(adjust)):
                xp = x.copy()
                xp[j] += h[j]
                _, rp = evaluate(xp, guess)
                if rp is None:
                    xp[j] = x[j] - h[j]
                    _, rp = evaluate(xp, guess)
                    if rp is None:
                        out = dict(rec, status=STATUS_TARGET,
                                   reason=f"no stable gait near {adjust[j]}={x[j]:.6g} for the Jacobian")
                        return out
                J[:, j] = (rp - r) / (xp[j] - x[j])
        try:
            dx = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return dict(rec, status=STATUS_TARGET, reason="singular Jacobian of the held measures")
        xn = x + dx
        for j, a in enumerate(adjust):  # stay within the parameter's allowed range
            fld = WalkerParams.__dataclass_fields__[a]
            lo, hi, lo_open, _ = fld.metadata["range"]
            if xn[j] < lo or (lo_open and xn[j] <= lo):
                if x[j] <= lo + 1e-12:
                    return dict(rec, status=STATUS_TARGET,
                                reason=f"held measures need {a} < {lo:g} (lower bound of the parameter)")
                xn[j] = lo
            xn[j] = min(xn[j], hi)
        recn, rn = evaluate(xn, guess)
        if rn is None:
            return dict(recn, status=STATUS_TARGET,
                        reason="target search left the stable region at "
                               f"{dict(zip(adjust, xn.round(6).tolist(), strict=True))}:"
                               f" {recn['reason']}")
        s = xn - x
        J = J + np.outer((rn - r) - J @ s, s) / float(s @ s) if float(s @ s) > 0 else J
        x, r, rec, guess, gparams = xn, rn, recn, recn["fixed_point"], recn["_params"]
    else:
        return dict(rec, status=STATUS_TARGET,
                    reason=f"held measures not within {tol:g} after {n_eval} gait solves "
                           f"(max relative error {float(np.max(np.abs(r))):.3g})")
    if np.max(np.abs(r)) > tol:
        err = float(np.max(np.abs(r)))
        return dict(rec, status=STATUS_TARGET, reason=f"max relative error {err:.3g} > {tol:g}")
    rec = dict(rec)
    rec.pop("_params", None)
    rec["adjusted"] = dict(zip(adjust, map(float, x), strict=True))
    rec["carry_jac"] = J.tolist()
    rec["target_evaluations"] = n_eval
    return rec


def solve_point(task: dict[str, Any]) -> dict[str, Any]:
    """Solve one point (runs in a worker process or on a Dask worker).

    ``task``: ``solver`` ("module:function"), ``engine``, ``params`` (WalkerParams
    overrides), ``carry`` (None or ``{"fixed_point": [3 floats], ...}`` from the
    previous point), ``targets`` (None or the held-measure spec). Returns the
    record fields (plain JSON types) plus ``solve_time_s``.
    """
    t0 = time.perf_counter()
    carry = task.get("carry") or {}
    kwargs = task.get("kwargs")
    if task.get("targets"):
        rec = _solve_targets(task["solver"], task["engine"], task["params"], carry, task["targets"], kwargs)
    else:
        rec = _call_solver(task["solver"], task["engine"], task["params"], carry.get("fixed_point"),
                           carry.get("params"), kwargs)
    rec.pop("_params", None)
    rec["solve_time_s"] = time.perf_counter() - t0
    return rec


# ----------------------------------------------------------------------------- synthetic solver


@dataclass
class _SyntheticGait:
    params: WalkerParams
    engine: str
    status: str
    periodic: bool
    stable: bool
    fixed_point: Any
    floquet_abs: list[float]
    measures: dict[str, Any]
    reason: str = ""
    step: Any = None
    solve_time_s: float = 0.0


def synthetic_find_gait(params: WalkerParams, *, engine: str = "synthetic",
                        guess: Any = None) -> _SyntheticGait:
    """A deterministic stand-in for :func:`mjgait.cycle.find_gait`, for testing the sweep machinery.

    No physics: smooth made-up measures of (crouch c deg, push-off P N s, hip k N m/rad).
    Stable for c < 27.35 + 0.02 (P - 40) - 0.3 k, 17.3 < P < 97.7 and k < 4.83, except an
    isolated failure at 12.4 < c < 12.6 (continuation must go past it). Raises at
    63.9 < P < 64.1 (a solver crash). ``MJGAIT_SYNTHETIC_DELAY_S`` adds a sleep (s).
    """
    import numpy as np

    delay = float(os.environ.get("MJGAIT_SYNTHETIC_DELAY_S", "0") or 0)
    if delay > 0:
        time.sleep(delay)
    c, P, k = params.crouch_deg, params.pushoff_Ns, params.hip_k_Nm_per_rad
    if 63.9 < P < 64.1:
        raise RuntimeError("synthetic solver crash")
    fp = np.array([-0.2 - 0.004 * c + 0.001 * (P - 40), 1.1 + 0.01 * P, -0.5 - 0.02 * k])
    e = 10.2 * (P / 40) ** 2
    meas = {
        "speed_m_s": 0.85 + 0.005 * (P - 40) - 0.004 * c, "step_frequency_steps_s": 1.03 + 0.002 * k,
        "step_length_m": 0.83 - 0.003 * c, "peak_knee_flexion_deg": 38 - 1.1 * c + 0.1 * (P - 40) + 2 * k + c,
        "delta_kfs_deg": 38 - 1.1 * c + 0.1 * (P - 40) + 2 * k, "peak_knee_flexion_pct": 65.0,
        "knee_strike_pct": 75.0, "foot_clearance_mm": 2.2 - 0.5 * c + 0.05 * (P - 40) + 0.3 * k,
        "energy_J": {"pushoff": e, "pushoff_swing_leg": 0.25 * e, "pushoff_body": 0.75 * e,
                     "heel_strike_loss": 0.75 * e, "knee_strike_loss": 0.25 * e},
    }
    edge_c = 27.35 + 0.02 * (P - 40) - 0.3 * k
    lam = 0.5 + 0.5 * c / edge_c
    status, reason = Status.OK, ""
    if P <= 17.3:
        status, reason = Status.FALL, "synthetic: too little push-off"
    elif P >= 97.7:
        status, reason = Status.STANCE_FOOT_LIFT, "synthetic: too much push-off"
    elif 12.4 < c < 12.6:
        status, reason = Status.NOT_CONVERGED, "synthetic isolated failure"
    periodic = status == Status.OK
    stable = periodic and c < edge_c and k < 4.83
    if periodic and k >= 4.83:
        lam = 1.1
    meas["floquet_abs"] = [lam, 0.3]
    return _SyntheticGait(params, engine, status, periodic, stable, fp, [lam, 0.3], meas, reason)


# ----------------------------------------------------------------------------- branch logic


@dataclass
class _Point:
    """A point to solve: ``key`` is unique and deterministic within the study."""

    key: str
    params: dict[str, float]
    carry: dict[str, Any] | None
    meta: dict[str, Any]
    targets: dict[str, Any] | None = None
    kwargs: dict[str, Any] | None = None


@dataclass
class _Emit:
    """A record produced without solving (a skipped point)."""

    key: str
    record: dict[str, Any]


@dataclass
class _Spawn:
    """Start more branches (they run in parallel with the spawning one)."""

    branches: list[Generator]


def _ok(rec: dict[str, Any]) -> bool:
    return rec.get("status") == Status.OK


def _key(role: str, values: dict[str, float]) -> str:
    return role + "|" + "|".join(f"{k}={v!r}" for k, v in sorted(values.items()))


def _carry_of(rec: dict[str, Any]) -> dict[str, Any] | None:
    if not _ok(rec):
        return None
    c: dict[str, Any] = {"fixed_point": rec["fixed_point"], "params": rec.get("params")}
    if "adjusted" in rec:
        c["adjust"] = list(rec["adjusted"].values())
        c["jac"] = rec.get("carry_jac")
    return c


@dataclass
class _Ctx:
    """What every branch of one study needs."""

    study: Study
    targets: dict[str, Any] | None = None
    #: extra solver options (the constant push-off direction)
    kwargs: dict[str, Any] = field(default_factory=dict)

    def params(self, values: dict[str, float], carry: dict[str, Any] | None) -> dict[str, float]:
        p = {**self.study.base, **values}
        if self.targets and carry and carry.get("adjust"):
            p.update(zip(self.targets["adjust"], carry["adjust"], strict=True))
        return p


def _branch(ctx: _Ctx, axis: Axis, values: list[float], fixed_vals: dict[str, float], carry: dict | None,
            name: str, fails: int = 0,
            on_point: Callable[[float, dict, dict | None], Iterable] | None = None
            ) -> Generator[Any, Any, dict[str, Any]]:
    """Continuation along ``axis`` over ``values`` (in order), then bisection of the edge.

    ``carry`` warm-starts the first point; ``fails`` counts failures already seen
    (a failed seed). ``on_point(value, record, last_stable_carry)`` may yield more
    items (spawns).
    Returns a summary with the edge found.
    """
    last_ok_v: float | None = None
    last_ok_carry = carry
    first_fail_after_ok: float | None = None
    last_fail_reason = ""
    stopped_at: float | None = None
    for v in values:
        vals = {**fixed_vals, axis.param: v}
        meta = {"role": "grid", "branch": name}
        if fails >= axis.max_failures:
            key = _key("grid", vals)
            rec = _failed_record(STATUS_SKIPPED, f"branch {name} ended after {axis.max_failures} consecutive "
                                 f"failures (last at {axis.param}={stopped_at:g}: {last_fail_reason})")
            rec.update(meta=meta, params=ctx.params(vals, None))
            yield _Emit(key, rec)
            if on_point:
                yield from on_point(v, rec, last_ok_carry)
            continue
        rec = yield _Point(_key("grid", vals), ctx.params(vals, last_ok_carry), last_ok_carry, meta,
                           ctx.targets, ctx.kwargs)
        if _ok(rec):
            last_ok_v, last_ok_carry, fails, first_fail_after_ok = v, _carry_of(rec), 0, None
        else:
            fails += 1
            stopped_at, last_fail_reason = v, rec.get("reason", "")
            if first_fail_after_ok is None and last_ok_v is not None:
                first_fail_after_ok = v
        if on_point:
            yield from on_point(v, rec, last_ok_carry)
    summary: dict[str, Any] = {"branch": name, "param": axis.param, **{k: v for k, v in fixed_vals.items()},
                               "last_stable": last_ok_v, "first_failed": first_fail_after_ok, "edge": None,
                               "edge_tol": axis.edge_tol, "reason": ""}
    if last_ok_v is None:
        summary["reason"] = "no stable point on this branch"
        return summary
    if first_fail_after_ok is None:
        summary["reason"] = "stable up to the end of the range"
        return summary
    a, b, ca = last_ok_v, first_fail_after_ok, last_ok_carry
    reason_b = last_fail_reason
    if axis.edge_tol is not None:
        while abs(b - a) > axis.edge_tol:
            m = float(round(0.5 * (a + b), 12))
            vals = {**fixed_vals, axis.param: m}
            rec = yield _Point(_key("edge", vals), ctx.params(vals, ca), ca, {"role": "edge", "branch": name},
                               ctx.targets, ctx.kwargs)
            if _ok(rec):
                a, ca = m, _carry_of(rec)
            else:
                b, reason_b = m, rec.get("reason", "")
    summary.update(edge=a, first_failed=b, reason=reason_b)
    return summary


def _study_root(ctx: _Ctx, reference: dict[str, Any]) -> Generator[Any, Any, dict[str, Any]]:
    """Solve the start point, then spawn the continuation branches."""
    st = ctx.study
    axis = st.axis
    assert axis is not None
    start_vals = {axis.param: axis.start}
    if st.rows is not None:
        start_vals[st.rows.param] = st.rows.start
    rec = yield _Point(_key("grid", start_vals), ctx.params(start_vals, None), None,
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
        ctx.kwargs[PUSHOFF_OPTION] = math.radians(_f(rec.get("pushoff_direction_deg", float("nan"))))
    carry = _carry_of(rec)
    fails0 = 0 if _ok(rec) else 1
    def both_ways(ax: Axis, fixed: dict[str, float], c: dict | None, name: str, nf: int,
                  on_point: Callable | None = None) -> _Spawn:
        up, down = ax.values_up()[1:], ax.values_down()
        return _Spawn([_branch(ctx, ax, vals, fixed, c, name + sign, nf, on_point)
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


# ----------------------------------------------------------------------------- durable journal


class _Journal:
    """Append-only JSON-lines file, one finished point per line, fsync'ed per line."""

    def __init__(self, path: Path, header: dict[str, Any], *, resume: bool) -> None:
        self.path = path
        self.records: dict[str, dict[str, Any]] = {}
        if resume and path.exists():
            self._load(header)
            self._fh = open(path, "a", encoding="utf-8")
        else:
            self._fh = open(path, "w", encoding="utf-8")
            self._write({"journal": JOURNAL_VERSION, **header})

    def _load(self, header: dict[str, Any]) -> None:
        good_end = 0
        with open(self.path, "rb") as fh:
            data = fh.read()
        pos = 0
        first = True
        while pos < len(data):
            nl = data.find(b"\n", pos)
            if nl < 0:
                break  # a partial last line (killed mid-write): dropped below
            try:
                obj = json.loads(data[pos:nl])
            except json.JSONDecodeError:
                break
            if first:
                for k in ("study", "engine", "solver"):
                    if obj.get(k) != header.get(k):
                        raise StudyError(f"{self.path}: cannot resume: journal has {k}={obj.get(k)!r}, "
                                         f"this run has {header.get(k)!r}")
                first = False
            else:
                self.records[obj["key"]] = obj
            pos = good_end = nl + 1
        if good_end < len(data):
            with open(self.path, "r+b") as fh:
                fh.truncate(good_end)
        if first:  # empty journal
            with open(self.path, "w", encoding="utf-8") as fh:
                fh.write(json.dumps({"journal": JOURNAL_VERSION, **header}) + "\n")

    def _write(self, obj: dict[str, Any]) -> None:
        self._fh.write(json.dumps(obj) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def add(self, key: str, rec: dict[str, Any]) -> None:
        rec = {"key": key, **rec}
        self.records[key] = rec
        self._write(rec)

    def close(self) -> None:
        self._fh.close()


# ----------------------------------------------------------------------------- execution backends


class _Serial:
    """Runs tasks in this process (``--workers 1``)."""

    def submit(self, fn: Callable, arg: Any) -> cf.Future:
        f: cf.Future = cf.Future()
        try:
            f.set_result(fn(arg))
        except BaseException as e:  # pragma: no cover - solve_point catches solver errors
            f.set_exception(e)
        return f

    def close(self) -> None:
        pass


class _Local:
    def __init__(self, workers: int) -> None:
        ctx = mp.get_context("fork") if sys.platform.startswith("linux") else None
        self.ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)

    def submit(self, fn: Callable, arg: Any) -> cf.Future:
        return self.ex.submit(fn, arg)

    def close(self) -> None:
        self.ex.shutdown(wait=True, cancel_futures=True)


class _Dask:
    def __init__(self, address_or_client: Any) -> None:
        from distributed import Client

        if isinstance(address_or_client, str):
            self.client = Client(address_or_client)
            self.own = True
        else:
            self.client, self.own = address_or_client, False

    def submit(self, fn: Callable, arg: Any) -> Any:
        return self.client.submit(fn, arg, pure=False)

    def close(self) -> None:
        if self.own:
            self.client.close()


def make_backend(*, workers: int = 2, dask: Any = None) -> Any:
    """A task backend: a Dask client (address or Client), a local process pool, or serial (workers 1)."""
    if dask is not None:
        return _Dask(dask)
    if workers <= 1:
        return _Serial()
    return _Local(workers)


# ----------------------------------------------------------------------------- driver


@dataclass
class SweepOutcome:
    """What :func:`run_study` produced."""

    study: Study
    out_dir: Path
    records: list[dict[str, Any]]
    edges: list[dict[str, Any]]
    wall_s: float
    n_solved: int
    n_resumed: int
    interrupted: bool = False

    @property
    def csv_path(self) -> Path:
        return self.out_dir / "results.csv"

    @property
    def json_path(self) -> Path:
        return self.out_dir / "results.json"


def csv_columns(study: Study) -> list[str]:
    """Column names of ``results.csv`` for ``study``."""
    extra = [p for p in study.varied if p not in GAIT_PARAMS]
    if study.targets:
        extra += [a for a in study.targets.adjust if a not in GAIT_PARAMS and a not in extra]
    cols = ["role", "branch", *GAIT_PARAMS, *extra]
    cols += ["status", "reason", "periodic", "stable", "knee_locked_by_impact", *MEASURE_KEYS]
    cols += [f"energy_J.{k}" for k in ENERGY_KEYS]
    cols += ["floquet_abs", "pushoff_direction_deg"] + [f"fixed_point.{n}" for n in SECTION_NAMES]
    return cols


_DEFAULTS: dict[str, float] = WalkerParams().to_dict()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    if isinstance(v, (list, tuple)):
        return json.dumps([float(x) for x in v])
    return str(v)


def _csv_row(rec: dict[str, Any], cols: list[str]) -> list[str]:
    p = rec.get("params", {})
    fp = rec.get("fixed_point") or [None] * len(SECTION_NAMES)
    row = []
    for c in cols:
        if c in ("role", "branch"):
            v = rec["meta"][c]
        elif c in p or c in _DEFAULTS:
            v = float(p.get(c, _DEFAULTS[c]))
        elif c.startswith("fixed_point."):
            v = fp[SECTION_NAMES.index(c.split(".", 1)[1])]
        else:
            v = rec.get(c)
        row.append(_fmt(v))
    return row


def _sort_key(rec: dict[str, Any], study: Study) -> tuple:
    p = rec.get("params", {})
    return (rec["meta"]["role"] != "grid",) + tuple(float(p.get(v, 0.0)) for v in study.varied)


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def package_versions() -> dict[str, str]:
    """Versions of Python and the packages a result depends on."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("mjgait", "numpy", "scipy", "numba", "mujoco", "dask", "distributed", "matplotlib"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _drive(root: Generator, backend: Any, journal: _Journal, solver: str, engine: str,
           on_record: Callable[[dict[str, Any]], None]) -> tuple[list[dict], int, int]:
    """Run the branch generators to completion; returns (summaries, n_solved, n_resumed)."""
    done_q: queue.Queue = queue.Queue()
    active: dict[Any, tuple[Generator, _Point]] = {}
    summaries: list[dict[str, Any]] = []
    runnable: list[tuple[Generator, Any]] = [(root, None)]
    n_solved = n_resumed = 0

    def finish(pt: _Point, rec: dict[str, Any]) -> dict[str, Any]:
        rec = dict(rec)
        rec.update(meta=pt.meta, params=dict(pt.params))
        if "adjusted" in rec:
            rec["params"].update(rec["adjusted"])
        journal.add(pt.key, rec)
        on_record(rec)
        return journal.records[pt.key]

    while runnable or active:
        while runnable:
            gen, value = runnable.pop(0)
            while True:
                try:
                    item = gen.send(value)
                except StopIteration as stop:
                    if stop.value:
                        summaries.append(stop.value)
                    break
                value = None
                if isinstance(item, _Spawn):
                    runnable.extend((g, None) for g in item.branches)
                elif isinstance(item, _Emit):
                    if item.key not in journal.records:
                        journal.add(item.key, item.record)
                        on_record(journal.records[item.key])
                    else:
                        n_resumed += 1
                        on_record(journal.records[item.key])
                elif isinstance(item, _Point):
                    if item.key in journal.records:
                        n_resumed += 1
                        value = journal.records[item.key]
                        on_record(value)
                        continue
                    if item.kwargs and not all(math.isfinite(_f(v)) for v in item.kwargs.values()):
                        value = finish(item, _failed_record(
                            STATUS_ERROR, "constant push-off direction: the reference gait reports no "
                                          "push-off direction (StepResult.pushoff_direction_deg)"))
                        continue
                    task = {"solver": solver, "engine": engine, "params": item.params, "carry": item.carry,
                            "targets": item.targets, "kwargs": item.kwargs or None}
                    fut = backend.submit(solve_point, task)
                    active[fut] = (gen, item)
                    fut.add_done_callback(done_q.put)
                    break
                else:  # pragma: no cover
                    raise TypeError(f"unexpected branch item {item!r}")
        if not active:
            break
        while True:
            try:
                fut = done_q.get(timeout=0.5)
                break
            except queue.Empty:
                continue
        gen, pt = active.pop(fut)
        try:
            rec = fut.result()
        except Exception as e:  # a worker died or the cluster lost the task
            rec = _failed_record(STATUS_ERROR, f"task failed: {type(e).__name__}: {e}")
        n_solved += 1
        runnable.append((gen, finish(pt, rec)))
    return summaries, n_solved, n_resumed


def run_study(study: Study, *, engine: str = "analytic", out_dir: str | Path | None = None, workers: int = 2,
              dask: Any = None, resume: bool = False, solver: str = DEFAULT_SOLVER, progress: bool = True,
              backend: Any = None) -> SweepOutcome:
    """Run a ``sweep`` or ``grid`` study and write its journal, CSV and JSON.

    ``dask``: a scheduler address or a ``distributed.Client``; else a local pool of
    ``workers`` processes (1: in this process). ``backend`` (from
    :func:`make_backend`) may be shared by several studies. ``resume`` replays
    ``points.jsonl`` in ``out_dir``. Raises :class:`StudyError` for a swing study
    (see :mod:`mjgait.experiments`) or a journal of another study/engine.
    """
    if study.kind == "swing":
        raise StudyError(f"{study.source}: kind 'swing' is run by mjgait.experiments, "
                         "not by the sweep runner")
    out = Path(out_dir) if out_dir is not None else Path("sweep_out") / study.name
    out.mkdir(parents=True, exist_ok=True)
    header = {"study": study.name, "engine": engine, "solver": solver}
    journal = _Journal(out / "points.jsonl", header, resume=resume)
    own_backend = backend is None
    t0 = time.perf_counter()
    from tqdm import tqdm

    bar = tqdm(total=study.n_grid_points(), desc=study.name, unit="pt", disable=not progress, leave=False,
               dynamic_ncols=True)
    counts: dict[str, int] = {}

    def on_record(rec: dict[str, Any]) -> None:
        counts[rec["status"]] = counts.get(rec["status"], 0) + 1
        if rec["meta"]["role"] == "grid":
            bar.update(1)
        bar.set_postfix(ok=counts.get(Status.OK, 0), failed=sum(counts.values()) - counts.get(Status.OK, 0),
                        refresh=False)

    ctx = _Ctx(study)
    reference: dict[str, Any] = {}
    interrupted = False
    summaries: list[dict] = []
    n_solved = n_resumed = 0
    try:
        if own_backend:
            backend = make_backend(workers=workers, dask=dask)
        summaries, n_solved, n_resumed = _drive(_study_root(ctx, reference), backend, journal, solver, engine,
                                                on_record)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        journal.close()
        if own_backend and backend is not None:
            try:
                backend.close()
            except Exception:
                pass
    wall = time.perf_counter() - t0
    records = sorted(journal.records.values(), key=lambda r: _sort_key(r, study))
    edges = sorted((s for s in summaries if s.get("branch") != "start"), key=lambda s: s["branch"])
    outcome = SweepOutcome(study, out, records, edges, wall, n_solved, n_resumed, interrupted)
    if interrupted:
        return outcome
    cols = csv_columns(study)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in records:
        w.writerow(_csv_row(r, cols))
    _atomic_write(out / "results.csv", buf.getvalue())
    by_status: dict[str, int] = {}
    for r in records:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    times = [r.get("solve_time_s", 0.0) for r in records if "solve_time_s" in r]
    meta = {
        "study": study.to_dict(), "study_file": study.source, "engine": engine, "solver": solver,
        "versions": package_versions(), "cpu_count": os.cpu_count(),
        "backend": type(backend).__name__.lstrip("_").lower() if backend is not None else None,
        "edges": edges, "counts_by_status": by_status, "n_points": len(records),
        "n_solved_this_run": n_solved,
        "n_resumed": n_resumed, "wall_s": wall, "solve_time_s_total": float(sum(times)),
        "targets": ctx.targets, "solver_options": ctx.kwargs,
        "columns": cols,
    }
    _atomic_write(out / "results.json", json.dumps(meta, indent=2, default=str) + "\n")
    return outcome


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """Read ``results.csv`` back: numbers as float, booleans as bool, lists parsed."""
    rows = []
    with open(path, newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            out: dict[str, Any] = {}
            for k, v in r.items():
                if k in ("role", "branch", "status", "reason"):
                    out[k] = v
                elif v in ("true", "false"):
                    out[k] = v == "true"
                elif k == "floquet_abs":
                    out[k] = json.loads(v) if v else []
                else:
                    out[k] = float(v) if v not in ("",) else float("nan")
            rows.append(out)
    return rows


# ----------------------------------------------------------------------------- CLI


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mjgait.sweep", description=(
        "Run one study file (sweeps/*.toml): continuation of periodic gaits from the nominal gait, "
        "range edges by bisection, results CSV + JSON. Resumable."))
    ap.add_argument("study", help="study file, e.g. sweeps/crouch.toml")
    ap.add_argument("--engine", choices=("analytic", "mujoco"), default="analytic",
                    help="simulation engine (default analytic)")
    ap.add_argument("--out", default=None, help="output folder (default sweep_out/<study name>)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help="local worker processes, >= 1 (1: run in this process; default: min(2, cores))")
    ap.add_argument("--dask", metavar="ADDRESS", default=None,
                    help="dask.distributed scheduler address, e.g. tcp://host:8786 (overrides --workers)")
    ap.add_argument("--resume", action="store_true", help="continue from the journal in --out")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--solver", default=DEFAULT_SOLVER, help=argparse.SUPPRESS)
    ap.add_argument("--plot", action="store_true", help="also write the study's figure(s) into --out")
    return ap


def main(argv: list[str] | None = None) -> int:
    """CLI entry point. Exit codes: 0 done, 1 no stable start gait, 2 bad input, 130 interrupted."""
    args = _parser().parse_args(argv)
    if args.workers < 1:
        print("error: --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        study = load_study(args.study)
        if study.kind == "swing":
            from mjgait.studies.swing import run_swing_study

            res = run_swing_study(study, engine=args.engine, out_dir=args.out)
            print(f"{study.name}: wrote {res['out_dir']}")
            return 0
        outcome = run_study(study, engine=args.engine, out_dir=args.out, workers=args.workers, dask=args.dask,
                            resume=args.resume, solver=args.solver, progress=not args.no_progress)
    except StudyError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if outcome.interrupted:
        print(f"interrupted: {len(outcome.records)} finished points are in "
              f"{outcome.out_dir / 'points.jsonl'}; "
              "rerun with --resume", file=sys.stderr)
        return 130
    by = {}
    for r in outcome.records:
        by[r["status"]] = by.get(r["status"], 0) + 1
    counts = ", ".join(f"{k} {v}" for k, v in sorted(by.items()))
    print(f"{study.name}: {len(outcome.records)} points ({counts}) "
          f"in {outcome.wall_s:.1f} s -> {outcome.csv_path}")
    for e in outcome.edges:
        if e.get("edge") is not None:
            print(f"  edge {e['branch']}: {e['param']} = {e['edge']:g} (first failed {e['first_failed']:g}: "
                  f"{e['reason']})")
    if args.plot:
        from mjgait.studies.figures import plot_study

        for p in plot_study(outcome.csv_path, study, out_dir=outcome.out_dir):
            print(f"  figure {p}")
    start = [r for r in outcome.records if r["meta"]["branch"] == "start"]
    return 0 if start and start[0]["status"] == Status.OK else 1


if __name__ == "__main__":
    sys.exit(main())
