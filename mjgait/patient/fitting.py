"""The walker fitted to a patient: scaled to the body, at the patient's crouch, with the push-off and
hip spring that reproduce the measured speed and step length.

The body is :meth:`WalkerParams.scaled` (the paper's walker's proportions at the patient's height and
mass; the paper's walker itself when neither is given). Push-off and hip stiffness are found by held
targets on speed and step length (:func:`mjgait.patient.held.continue_targets`: the studies'
held-target Newton, 2x2, from the scaled nominal gait: push-off scaled as M sqrt(g L), no hip spring).
Where no stable gait of that crouch reaches the measured pair, the result says so, names the nearest
stable gait the search reached and why it stopped there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from mjgait.gait.periodic import PeriodicGait
from mjgait.patient.held import HeldResult, Solver, continue_targets, status_words
from mjgait.walker.params import ParamError, WalkerParams, as_number, range_text

__all__ = ["Patient", "PatientError", "PatientFit", "fit", "gait_at", "FIT_TOL", "HEIGHT_RANGE_M", "MASS_RANGE_KG",
           "FIT_HOLD", "FIT_ADJUST"]

#: relative tolerance on speed and step length (the studies' held-target tolerance): parameters then
#: come out to about 1e-5 relative (the round-trip test asks for 1e-3)
FIT_TOL = 1e-6
#: the bodies accepted (m, kg): a toddler to the tallest and heaviest adults; the walker keeps the
#: paper's adult proportions at every size, so a body outside this is not a patient of this model
HEIGHT_RANGE_M = (0.6, 2.5)
MASS_RANGE_KG = (5.0, 300.0)
FIT_HOLD = ["speed_m_s", "step_length_m"]
FIT_ADJUST = ["pushoff_Ns", "hip_k_Nm_per_rad"]


class PatientError(ParamError):
    """A patient's data is impossible or out of range (one line, naming the quantity)."""


@dataclass(frozen=True)
class Patient:
    """What the gait lab measured: crouch (stance knee flexion, deg), walking speed (m/s), step length
    (m, one step: heel strike to the other foot's heel strike) and, optionally, height (m) and mass (kg)
    (both or neither; neither: the paper's walker, 1.87 m, 82.3 kg)."""

    crouch_deg: float
    speed_m_s: float
    step_length_m: float
    height_m: float | None = None
    mass_kg: float | None = None

    def __post_init__(self) -> None:
        for name in ("crouch_deg", "speed_m_s", "step_length_m", "height_m", "mass_kg"):
            v = getattr(self, name)
            if v is not None:
                try:
                    object.__setattr__(self, name, as_number(name, v))
                except ParamError as e:
                    raise PatientError(str(e)) from None
        if (self.height_m is None) != (self.mass_kg is None):
            d = WalkerParams()
            raise PatientError("height_m and mass_kg go together: give both or neither (neither: the paper's "
                               f"walker, {d.height_m:.3g} m, {d.total_mass_kg:.3g} kg)")
        for name, (lo, hi), unit in (("height_m", HEIGHT_RANGE_M, "m"), ("mass_kg", MASS_RANGE_KG, "kg")):
            v = getattr(self, name)
            if v is not None and not lo <= v <= hi:
                raise PatientError(f"{name} = {v:g} is out of range: allowed [{lo:g}, {hi:g}] {unit}")
        lo, hi, _, hi_open = WalkerParams.__dataclass_fields__["crouch_deg"].metadata["range"]
        if not (lo <= self.crouch_deg and (self.crouch_deg < hi if hi_open else self.crouch_deg <= hi)):
            raise PatientError(f"crouch_deg = {self.crouch_deg:g} is out of range: allowed {range_text('crouch_deg')}")
        if self.speed_m_s <= 0.0:
            raise PatientError(f"speed_m_s must be > 0, got {self.speed_m_s:g}")
        if self.step_length_m <= 0.0:
            raise PatientError(f"step_length_m must be > 0, got {self.step_length_m:g}")
        body = self.body()
        leg, g = body.leg_length_m, body.gravity_m_s2
        froude = self.speed_m_s ** 2 / (g * leg)
        if froude >= 1.0:
            raise PatientError(f"speed {self.speed_m_s:g} m/s is not a walk: Froude number v^2/(g L) = {froude:.3g} "
                               f">= 1 (leg length L = {leg:.3g} m; walking needs v < {math.sqrt(g * leg):.3g} m/s)")
        if self.step_length_m >= 2.0 * leg:
            raise PatientError(f"step length {self.step_length_m:g} m is not a step: it must be shorter than two "
                               f"leg lengths ({2.0 * leg:.3g} m)")

    def body(self) -> WalkerParams:
        """The walker's body for this patient at the patient's crouch (push-off and hip spring at the
        scaled nominal values: the fit's start)."""
        p = WalkerParams()
        if self.height_m is not None:
            p = p.scaled(height_m=self.height_m, mass_kg=float(self.mass_kg))
        return p.replace(crouch_deg=self.crouch_deg)

    @property
    def froude(self) -> float:
        b = self.body()
        return self.speed_m_s ** 2 / (b.gravity_m_s2 * b.leg_length_m)

    def to_dict(self) -> dict[str, Any]:
        return {"crouch_deg": self.crouch_deg, "speed_m_s": self.speed_m_s, "step_length_m": self.step_length_m,
                "height_m": self.body().height_m if self.height_m is None else self.height_m,
                "mass_kg": self.body().total_mass_kg if self.mass_kg is None else self.mass_kg,
                "froude": self.froude}


@dataclass
class PatientFit:
    """The fitted walker. ``reached``: a stable gait reproduces the measured speed and step length
    (within :data:`FIT_TOL` relative); then ``params`` is the fitted walker and ``gait`` its periodic
    gait. Otherwise ``params``/``gait`` are the nearest stable gait the search reached, ``reason`` says
    why it stopped there and ``status`` is the gait failure (:class:`mjgait.walker.results.Status`)
    that stopped it. ``residual``: the relative errors of speed and step length (and their maximum);
    ``explored``: the range of speed and step length over every stable gait the search met."""

    patient: Patient
    reached: bool
    params: WalkerParams
    gait: PeriodicGait | None
    residual: dict[str, float]
    reason: str = ""
    status: str = "ok"
    fraction: float = 1.0
    explored: dict[str, tuple[float, float]] = field(default_factory=dict)
    evaluations: int = 0
    solve_time_s: float = float("nan")
    engine: str = "analytic"

    @property
    def pushoff_Ns(self) -> float:
        return self.params.pushoff_Ns

    @property
    def hip_k_Nm_per_rad(self) -> float:
        return self.params.hip_k_Nm_per_rad

    @property
    def measures(self) -> dict[str, Any]:
        return self.gait.measures if self.gait is not None else {}

    def failure_text(self) -> str:
        """One line: why no stable gait reproduces the patient, the nearest one and the range found."""
        if not self.explored:
            return (f"no stable gait at crouch {self.patient.crouch_deg:g} deg was found at all for this body (the "
                    f"fit starts from the scaled nominal gait, continued to that crouch): "
                    f"{status_words(self.status)}: {self.reason}")
        m = self.measures
        sp, sl = self.explored.get("speed_m_s", (math.nan, math.nan)), self.explored.get("step_length_m",
                                                                                          (math.nan, math.nan))
        return (f"no stable gait at crouch {self.patient.crouch_deg:g} deg reaches speed {self.patient.speed_m_s:g} "
                f"m/s and step length {self.patient.step_length_m:g} m: the stable gaits found span speed "
                f"{sp[0]:.3f}-{sp[1]:.3f} m/s and step length {sl[0]:.3f}-{sl[1]:.3f} m; nearest: speed "
                f"{m.get('speed_m_s', math.nan):.3f} m/s, step length {m.get('step_length_m', math.nan):.3f} m "
                f"(push-off {self.pushoff_Ns:.4g} N s, hip spring {self.hip_k_Nm_per_rad:.4g} N m/rad, "
                f"{100 * self.fraction:.0f} % of the way from the nominal gait); stopped by "
                f"{status_words(self.status)}: {self.reason}")

    def to_dict(self) -> dict[str, Any]:
        """The ``fit`` object of the JSON."""
        return {"reached": self.reached, "pushoff_Ns": self.pushoff_Ns, "hip_k_Nm_per_rad": self.hip_k_Nm_per_rad,
                "residual": dict(self.residual), "status": self.status, "reason": self.reason,
                "explored": {k: list(v) for k, v in self.explored.items()}, "evaluations": self.evaluations,
                "solve_time_s": self.solve_time_s, "engine": self.engine, "patient": self.patient.to_dict(),
                "params": self.params.to_dict()}

    def to_frame(self):
        """One row: the patient, the fitted push-off and stiffness, the residual (needs pandas)."""
        from mjgait.patient.frames import frame

        row = {**{f"patient_{k}": v for k, v in self.patient.to_dict().items()}, "reached": self.reached,
               "pushoff_Ns": self.pushoff_Ns, "hip_k_Nm_per_rad": self.hip_k_Nm_per_rad,
               **{f"residual_{k}": v for k, v in self.residual.items()}, "status": self.status}
        return frame([row])


def _residual(rec: dict[str, Any], goal: dict[str, float]) -> dict[str, float]:
    out = {h: float(rec[h]) / goal[h] - 1.0 for h in FIT_HOLD}
    out["max_relative"] = max(abs(v) for v in out.values())
    return out


def gait_at(params: WalkerParams, rec: dict[str, Any], engine: str) -> PeriodicGait | None:
    """The periodic gait (with its recorded step) at ``params``, from the record's fixed point there."""
    if rec.get("fixed_point") is None:
        return None
    import numpy as np

    from mjgait.gait.continuation import find_gait

    return find_gait(params, engine=engine, guess=np.asarray(rec["fixed_point"], dtype=float), guess_params=params)


def fit(patient: Patient, *, engine: str = "analytic", tol: float = FIT_TOL) -> PatientFit:
    """Fit the walker to ``patient`` (module docstring). Never raises for a gait that is not found: the
    result's ``reached`` is False and its ``reason`` says why."""
    import time

    t0 = time.perf_counter()
    start = patient.body()
    solver = Solver(engine)
    base = start.to_dict()
    rec0 = solver(base, None, None)
    goal = {"speed_m_s": patient.speed_m_s, "step_length_m": patient.step_length_m}
    if rec0["status"] != "ok":
        res = HeldResult(False, {a: base[a] for a in FIT_ADJUST}, rec0, status=rec0["status"], fraction=0.0,
                         reason=f"the scaled nominal gait at crouch {patient.crouch_deg:g} deg: {rec0['reason']}")
    else:
        res = continue_targets(solver, base, rec0, FIT_HOLD, FIT_ADJUST, goal, tol)
    params = start.replace(**res.x)
    gait = gait_at(params, res.record, engine)
    explored = {}
    if solver.stable:
        for h in FIT_HOLD:
            vals = [float(r[h]) for _, r in solver.stable]
            explored[h] = (min(vals), max(vals))
    residual = _residual(res.record, goal) if res.record.get("fixed_point") is not None else \
        {h: math.nan for h in FIT_HOLD} | {"max_relative": math.nan}
    return PatientFit(patient=patient, reached=res.reached and gait is not None and gait.stable, params=params,
                      gait=gait, residual=residual, reason=res.reason, status=res.status, fraction=res.fraction,
                      explored=explored, evaluations=solver.calls, solve_time_s=time.perf_counter() - t0,
                      engine=engine)
