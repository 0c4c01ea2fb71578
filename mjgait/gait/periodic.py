"""A periodic gait of one engine at one parameter set (or the failure to find one)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjgait.walker.params import WalkerParams
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, Status, StepResult

__all__ = ["PeriodicGait", "final_status", "nan_measures"]


def final_status(status: str, *, periodic: bool, stable: bool, floquet_abs: Sequence[float] = (),
                 reason: str = "") -> tuple[str, str]:
    """The outcome of a gait search as (status, reason), decided here alone.

    "ok" is a stable periodic gait: a search that says "ok" without a periodic gait is
    "not_converged", and a periodic gait that is not stable is "unstable" (the reason, unless
    one is given, names the largest multiplier magnitude of ``floquet_abs``). Any other status is
    the search's own, and a failure always has a reason (its status when none was given).
    :func:`mjgait.gait.solve.solve_gait` settles its gaits with it, so their status is final, and
    :func:`mjgait.gait.record.gait_record` settles the gaits of other solvers (on a gait of
    solve_gait it keeps the status; a failure without a reason gets its status as the reason).
    """
    if status == Status.OK and not periodic:
        status, reason = Status.NOT_CONVERGED, reason or "solver returned no periodic gait"
    elif status == Status.OK and not stable:
        lam = max(floquet_abs, default=math.nan)
        status, reason = Status.UNSTABLE, reason or f"largest Floquet multiplier magnitude {lam:.6g} >= 1"
    if status != Status.OK and not reason:
        reason = status
    return status, reason


@dataclass
class PeriodicGait:
    """A periodic gait (or the failure to find one) of one engine at one parameter set.

    ``measures`` holds every outcome measure (:data:`MEASURE_KEYS`, ``energy_J`` with
    :data:`ENERGY_KEYS`, ``floquet_abs``, ``knee_locked_by_impact``); for a gait that
    was not found (``periodic`` False, ``status``/``reason`` say why) the values are NaN.
    ``step`` is the recorded step at the fixed point (None when none was found). ``status`` is
    final (:func:`final_status`) once the Floquet multipliers are known: "unstable" for a
    periodic gait that is not stable.
    """

    params: WalkerParams
    engine: str
    status: str
    periodic: bool
    stable: bool
    fixed_point: np.ndarray | None
    residual: float
    iterations: int
    reason: str = ""
    floquet: np.ndarray | None = None
    #: dS/dv (3, 3) at the fixed point, whose eigenvalues are the Floquet multipliers
    jacobian: np.ndarray | None = None
    step: StepResult | None = None
    measures: dict[str, Any] = field(default_factory=dict)
    solve_time_s: float = float("nan")
    trace: list[dict[str, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.measures:
            self.measures = nan_measures()

    @property
    def floquet_abs(self) -> list[float]:
        """Magnitudes of the Floquet multipliers, largest first (empty when none were computed)."""
        if self.floquet is None:
            return []
        return sorted((float(abs(z)) for z in self.floquet), reverse=True)

    def to_frame(self):
        """One gait cycle (101 samples, 0-100 %) as a pandas DataFrame: time, % cycle, both legs'
        hip, knee, thigh and shank angles, hip position and centre of mass, with units in the
        column names (the export's CSV table). Needs pandas (``pip install 'mjgait[pandas]'``)."""
        from mjgait.viz.export import cycle_frame

        return cycle_frame(self)


def nan_measures() -> dict[str, Any]:
    """The measures of a gait that was not found: every key present, NaN values."""
    nan = float("nan")
    out: dict[str, Any] = {k: nan for k in MEASURE_KEYS}
    out["energy_J"] = {k: nan for k in ENERGY_KEYS}
    out["knee_locked_by_impact"] = False
    out["floquet_abs"] = []
    return out
