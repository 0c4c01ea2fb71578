"""The one flattening of a periodic gait into a flat, JSON-able record, and the gait's JSON object.

:func:`gait_record` is the flat record: every sweep row (:mod:`mjgait.studies`), the paper's
tables (:mod:`mjgait.studies.report.paper`) and the walk studies' rows read it, and
:func:`gait_json` (the object of ``mjgait run --json`` and of the explorer) nests it again;
:func:`gait_difference` is the engine difference of ``mjgait run --compare``. Keys::

    status, reason, periodic, stable,
    <MEASURE_KEYS>, energy_J.<ENERGY_KEYS>, floquet_abs (list, largest first),
    fixed_point (list or None), knee_locked_by_impact, pushoff_direction_deg

Only typed fields are read: ``PeriodicGait`` attributes, its ``measures`` dict
(the documented measure keys) and the typed ``StepResult`` fields; never
``StepResult.extra``. Missing numbers are NaN.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjgait._version import __version__
from mjgait.gait.periodic import final_status
from mjgait.walker.params import GAIT_PARAMS
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, SECTION_NAMES, Status

__all__ = ["as_float", "dotted", "gait_record", "failed_record", "json_safe", "gait_json", "gait_difference"]


def as_float(x: Any) -> float:
    """``float(x)``, or NaN for anything that is not a number."""
    try:
        return float(x)
    except (TypeError, ValueError, OverflowError):
        return float("nan")


def _floquet(gait: Any) -> list[float]:
    m = getattr(gait, "measures", None) or {}
    fl = m.get("floquet_abs", getattr(gait, "floquet_abs", None)) or []
    return [as_float(x) for x in fl]


def gait_record(gait: Any, *, classify: bool = True) -> dict[str, Any]:
    """The flat record of one gait (a :class:`~mjgait.gait.periodic.PeriodicGait` or alike).

    ``classify``: the status of a study point, by :func:`~mjgait.gait.periodic.final_status`
    (the one decider; a gait of :func:`~mjgait.gait.solve.solve_gait` carries it already, so this
    only settles gaits of other solvers: "ok" without a periodic or a stable gait). Without it,
    the gait's own status and reason as they are.
    """
    m = dict(getattr(gait, "measures", None) or {})
    periodic = bool(getattr(gait, "periodic", False))
    stable = bool(getattr(gait, "stable", False))
    status = str(getattr(gait, "status", Status.SIM_ERROR))
    reason = str(getattr(gait, "reason", "") or "")
    fl = _floquet(gait)
    if classify:
        status, reason = final_status(status, periodic=periodic, stable=stable, floquet_abs=fl, reason=reason)
    rec: dict[str, Any] = {"status": status, "reason": reason, "periodic": periodic, "stable": stable}
    for k in MEASURE_KEYS:
        rec[k] = as_float(m.get(k, float("nan")))
    en = m.get("energy_J") or {}
    for k in ENERGY_KEYS:
        rec[f"energy_J.{k}"] = as_float(en.get(k, float("nan")))
    rec["floquet_abs"] = fl
    fp = getattr(gait, "fixed_point", None)
    rec["fixed_point"] = [as_float(x) for x in fp] if fp is not None and periodic else None
    step = getattr(gait, "step", None)
    rec["knee_locked_by_impact"] = bool(getattr(step, "knee_locked_by_impact", False)) if step else False
    rec["pushoff_direction_deg"] = as_float(getattr(step, "pushoff_direction_deg", float("nan")))
    return rec


def failed_record(status: str, reason: str) -> dict[str, Any]:
    """The record of a point without a gait (NaN measures), ``reason`` on one line."""
    rec: dict[str, Any] = {"status": status, "reason": reason.replace("\n", " "), "periodic": False,
                           "stable": False}
    for k in MEASURE_KEYS:
        rec[k] = float("nan")
    for k in ENERGY_KEYS:
        rec[f"energy_J.{k}"] = float("nan")
    rec.update(floquet_abs=[], fixed_point=None, knee_locked_by_impact=False, pushoff_direction_deg=float("nan"))
    return rec


def dotted(d: dict[str, Any] | None, key: str) -> Any:
    """``d["a"]["b"]`` for the key ``"a.b"`` (a record key such as ``energy_J.pushoff`` in a nested
    JSON object); None where a part is missing."""
    for part in key.split("."):
        d = d.get(part) if isinstance(d, dict) else None
    return d


def json_safe(x: Any) -> Any:
    """A JSON-safe copy of ``x``: numpy scalars and arrays to Python, NaN and infinities to None,
    tuples to lists, dict keys to strings (as JSON has them, so a copy read back compares equal)."""
    if isinstance(x, dict):
        return {k if isinstance(k, str) else str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, np.ndarray) and x.ndim > 0 and x.dtype.kind in "fiub":
        # the same as element by element, in one pass: tolist() gives Python floats, ints and bools
        if x.dtype.kind == "f" and not np.isfinite(x).all():
            return np.where(np.isfinite(x), x, None).tolist()
        return x.tolist()
    if isinstance(x, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def gait_json(gait: Any) -> dict[str, Any]:
    """The results object of one gait (``mjgait run --json``): the outcome measures (README, "The
    model") plus engine, params, status, the fixed point by name (``fixed_point``: section
    coordinate -> value) and the package version.

    Built from :func:`gait_record` (the gait's own status, not reclassified; ``energy_J``
    nested; ``fixed_point`` the last Newton iterate even when it did not converge).
    """
    rec = gait_record(gait, classify=False)
    out: dict[str, Any] = {k: rec[k] for k in MEASURE_KEYS}
    out["energy_J"] = {k: rec[f"energy_J.{k}"] for k in ENERGY_KEYS}
    out["floquet_abs"] = rec["floquet_abs"]
    out.update({
        "engine": gait.engine,
        "params": {k: getattr(gait.params, k) for k in GAIT_PARAMS},
        "periodic": rec["periodic"],
        "stable": rec["stable"],
        "status": rec["status"],
        "reason": rec["reason"],
        "fixed_point": None if gait.fixed_point is None else dict(zip(SECTION_NAMES, gait.fixed_point, strict=True)),
        "residual": gait.residual,
        "knee_locked_by_impact": rec["knee_locked_by_impact"],
        "pushoff_direction_deg": rec["pushoff_direction_deg"],
        "solve_time_s": gait.solve_time_s,
        "mjgait_version": __version__,
    })
    return json_safe(out)


def gait_difference(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """``b - a`` of two engines' :func:`gait_json` objects, measure by measure (``energy_J``
    nested; None where either lacks the value): the ``difference`` of ``mjgait run --compare``."""
    out: dict[str, Any] = {}
    for k in MEASURE_KEYS:
        out[k] = None if a.get(k) is None or b.get(k) is None else b[k] - a[k]
    out["energy_J"] = {k: (None if a["energy_J"].get(k) is None or b["energy_J"].get(k) is None
                           else b["energy_J"][k] - a["energy_J"][k]) for k in ENERGY_KEYS}
    return out
