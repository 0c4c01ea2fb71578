"""The one flattening of a periodic gait into a flat, JSON-able record.

:func:`gait_record` is used by the CLI's JSON (:func:`mjgait.cli.run.gait_json`, which
nests ``energy_J`` again), by every sweep row (:mod:`mjgait.studies`) and by the
paper's tables (:mod:`mjgait.cli.paper`). Keys::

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

from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, Status

__all__ = ["as_float", "gait_record", "failed_record", "json_safe"]


def as_float(x: Any) -> float:
    """``float(x)``, or NaN for anything that is not a number."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def _floquet(gait: Any) -> list[float]:
    m = getattr(gait, "measures", None) or {}
    fl = m.get("floquet_abs", getattr(gait, "floquet_abs", None)) or []
    return [as_float(x) for x in fl]


def gait_record(gait: Any, *, classify: bool = True) -> dict[str, Any]:
    """The flat record of one gait (a :class:`~mjgait.walker.results.PeriodicGait` or alike).

    ``classify``: a study point's status: "ok" only for a stable periodic gait
    ("not_converged" when the solver said ok without a periodic gait, "unstable"
    with the largest multiplier in the reason); otherwise the solver's own status.
    """
    m = dict(getattr(gait, "measures", None) or {})
    periodic = bool(getattr(gait, "periodic", False))
    stable = bool(getattr(gait, "stable", False))
    status = str(getattr(gait, "status", Status.SIM_ERROR))
    reason = str(getattr(gait, "reason", "") or "")
    fl = _floquet(gait)
    if classify:
        if status == Status.OK and not periodic:
            status, reason = Status.NOT_CONVERGED, reason or "solver returned no periodic gait"
        elif status == Status.OK and not stable:
            status = Status.UNSTABLE
            lam = max(fl, default=float("nan"))
            reason = reason or f"largest Floquet multiplier magnitude {lam:.6g} >= 1"
        if status != Status.OK and not reason:
            reason = status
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


def json_safe(x: Any) -> Any:
    """A JSON-safe copy of ``x``: numpy scalars and arrays to Python, NaN and infinities to None."""
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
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
