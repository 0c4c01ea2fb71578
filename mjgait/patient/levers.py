"""Treatment levers, each alone, from the fitted gait: the dose that restores a target.

The target is a measure and a value: by default the swing knee flexion (dKFS) of the upright walker
(crouch 0, the same body) fitted to the patient's speed and step length (:func:`upright_reference`); or
a foot clearance (``Target("foot_clearance_mm", 2.0)``). Each lever moves one parameter of the fitted
walker, everything else held, and :func:`mjgait.patient.held.lever_dose` finds the value at which the
target measure equals the target value (within :data:`LEVER_TOL`, absolute). Where the lever cannot get
there inside the stable region, the row says how far it gets and what stopped it.

Levers (:data:`LEVERS`; dose = the change from the fitted walker, in the lever's direction):

* crouch reduction (deg): less stance knee flexion, e.g. hamstring lengthening or a ground-reaction
  AFO; dose = fitted crouch - new crouch;
* push-off (N s): a larger push-off impulse under the trailing foot (ankle plantarflexor strength, a
  stiffer AFO); dose = new - fitted push-off;
* hip flexion spring (N m/rad): the inter-leg hip spring that pulls the swing thigh forward (hip
  flexor strength or an elastic hip orthosis); dose = new - fitted stiffness;
* knee flexion pulse (N m): a half-sine flexion torque at the swing knee over the first 30 % of the
  swing reference time (e.g. a rectus femoris transfer or a powered knee orthosis); dose = amplitude;
* knee velocity at toe-off (rad/s): the swing knee leaves toe-off already flexing at this rate (what a
  quicker, stronger push-off or a knee flexion assist at toe-off does); dose = the velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mjgait.gait.periodic import PeriodicGait
from mjgait.patient.fitting import Patient, PatientFit, fit
from mjgait.patient.held import ERROR_KEY, HeldResult, Solver, lever_dose
from mjgait.walker.params import WalkerParams

__all__ = ["Lever", "LEVERS", "KNEE_STOP_RULES", "Target", "TARGET_MEASURES", "Intervention", "InterventionSet",
           "ReferenceGait", "interventions", "upright_reference", "LEVER_TOL", "work_per_step"]

#: absolute tolerance on the target measure (deg for dKFS, mm for clearance): far below what a gait
#: lab resolves, and well above the periodic gait's own numerical noise in these measures
LEVER_TOL = 1e-4
#: the measures a target may hold: name in --target -> (measure key, unit)
TARGET_MEASURES = {"delta_kfs_deg": ("delta_kfs_deg", "deg"), "clearance_mm": ("foot_clearance_mm", "mm"),
                   "foot_clearance_mm": ("foot_clearance_mm", "mm")}
#: the swing knee's stop rules a lever with ``per_stop_rule`` runs under: name -> the parameter changes
#: that select it (``WalkerParams.knee_stop``, :mod:`mjgait.engines.contact_rules`): the swing knee stops
#: at the crouch angle (the stance knee's angle) and stays locked until heel strike ("crouch", the paper's
#: rule), or the stop releases the knee when holding it would need a pull ("unilateral"). The knee pulse
#: lever runs once per rule, each row naming its rule.
KNEE_STOP_RULES: dict[str, dict[str, Any]] = {"crouch": {}, "unilateral": {"knee_stop": "unilateral"}}
#: energies that are work put into the walker per step (on a periodic gait their sum equals the
#: heel-strike and knee-strike losses)
WORK_INPUTS = ("pushoff", "knee_unlock", "knee_torque_work", "swing_hip_torque_work", "stance_hip_torque_work")


def _torque_scale(p: WalkerParams) -> float:
    """M g L of the body relative to the paper's walker (torques and stiffnesses scale so)."""
    d = WalkerParams()
    return p.total_mass_kg * p.gravity_m_s2 * p.leg_length_m / (d.total_mass_kg * d.gravity_m_s2 * d.leg_length_m)


@dataclass(frozen=True)
class Lever:
    """One treatment lever: the WalkerParams field it moves, the dose's unit and sign (dose =
    ``sign`` x (value - fitted value)), the fields set with it (``fixed``, e.g. the pulse's window), the
    first step of its march for a body (``step``), and whether it runs once per knee stop rule."""

    name: str
    param: str
    unit: str
    sign: float
    step: Callable[[WalkerParams], float]
    fixed: dict[str, float] = field(default_factory=dict)
    per_stop_rule: bool = False


LEVERS: tuple[Lever, ...] = (
    Lever("crouch reduction", "crouch_deg", "deg", -1.0, lambda p: 2.0),
    Lever("push-off", "pushoff_Ns", "N s", 1.0, lambda p: 0.1 * p.pushoff_Ns),
    Lever("hip flexion spring", "hip_k_Nm_per_rad", "N m/rad", 1.0, lambda p: 0.25 * _torque_scale(p)),
    Lever("knee flexion pulse", "knee_pulse_Nm", "N m", 1.0, lambda p: 2.0 * _torque_scale(p),
          fixed={"knee_pulse_start_pct": 0.0, "knee_pulse_end_pct": 30.0}, per_stop_rule=True),
    Lever("knee velocity at toe-off", "knee_omega0_rad_s", "rad/s", 1.0,
          lambda p: 0.5 * math.sqrt(WalkerParams().leg_length_m / p.leg_length_m)),
)


@dataclass(frozen=True)
class Target:
    """What a lever restores: ``measure`` (a key of the gait record) equal to ``value``."""

    measure: str
    value: float
    unit: str
    source: str = ""


def work_per_step(rec: dict[str, Any]) -> float:
    """The work put into the walker per step (J): push-off, knee unlock and the joint torques' work."""
    return float(sum(float(rec.get(f"energy_J.{k}", 0.0) or 0.0) for k in WORK_INPUTS))


@dataclass
class Intervention:
    """One lever's outcome. ``dose`` in ``unit`` (module docstring); ``value`` the parameter's new value;
    ``reached`` whether the target was restored; otherwise the row is the farthest stable gait and
    ``reason`` says what stopped it (``status`` the gait failure, ``ok`` when the lever's measure turned
    back or its range ended). The measures are those of the gait at the dose."""

    lever: str
    param: str
    dose: float
    unit: str
    value: float
    target: float
    target_measure: str
    reached: bool
    delta_kfs_deg: float
    foot_clearance_mm: float
    speed_m_s: float
    step_length_m: float
    work_J_per_step: float
    extra_work_J: float
    reason: str
    status: str
    stop_rule: str = ""
    evaluations: int = 0

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        return asdict(self)


@dataclass
class ReferenceGait:
    """The upright walker the default target comes from: its fit (crouch 0, same body, speed and step
    length) and how it was found (``how``)."""

    fit: PatientFit
    how: str

    @property
    def gait(self) -> PeriodicGait | None:
        return self.fit.gait


@dataclass
class InterventionSet:
    """Every lever's :class:`Intervention` from one fitted gait, for one :class:`Target`."""

    fit: PatientFit
    target: Target
    rows: list[Intervention]
    reference: ReferenceGait | None = None
    solve_time_s: float = float("nan")

    def to_dicts(self) -> list[dict[str, Any]]:
        return [r.to_dict() for r in self.rows]

    def to_frame(self):
        """One row per lever (needs pandas)."""
        from mjgait.patient.frames import frame

        return frame(self.to_dicts())


def upright_reference(fitted: PatientFit, *, engine: str | None = None) -> ReferenceGait:
    """The upright walker (crouch 0) of the patient's body with push-off and hip spring fitted to the
    patient's speed and step length; where no stable upright gait reaches both, the push-off alone
    held to the speed (no hip spring)."""
    p = fitted.patient
    engine = engine or fitted.engine
    up = fit(Patient(0.0, p.speed_m_s, p.step_length_m, p.height_m, p.mass_kg), engine=engine)
    if up.reached:
        return ReferenceGait(up, "upright walker fitted to the patient's speed and step length")
    base = up.params.replace(hip_k_Nm_per_rad=0.0)
    solver = Solver(engine, {ERROR_KEY: lambda r: 1.0 + (float(r["speed_m_s"]) - p.speed_m_s)})
    rec0 = solver(base.to_dict(), None, None)
    if rec0["status"] != "ok":
        return ReferenceGait(up, f"no upright gait found ({up.reason})")
    sign = 1.0 if float(rec0["speed_m_s"]) < p.speed_m_s else -1.0
    res = lever_dose(solver, base.to_dict(), rec0, "pushoff_Ns", "speed_m_s", p.speed_m_s, 1e-6,
                     0.1 * base.pushoff_Ns, sign=sign)
    params = base.replace(pushoff_Ns=res.x["pushoff_Ns"])
    from mjgait.patient.fitting import gait_at

    gait = gait_at(params, res.record, engine)
    ref = PatientFit(patient=up.patient, reached=res.reached, params=params, gait=gait,
                     residual={"speed_m_s": float(res.record["speed_m_s"]) / p.speed_m_s - 1.0},
                     reason=res.reason, status=res.status, evaluations=solver.calls, engine=engine)
    return ReferenceGait(ref, "upright walker, push-off alone fitted to the patient's speed (no stable upright "
                              f"gait reaches both speed and step length: {up.reason})")


def _row(lever: Lever, rule: str, fitted: PatientFit, res: HeldResult, target: Target, start_work: float,
         evaluations: int) -> Intervention:
    r = res.record
    x = res.x[lever.param]
    x0 = getattr(fitted.params, lever.param)
    return Intervention(
        lever=lever.name if len(KNEE_STOP_RULES) == 1 or not lever.per_stop_rule else f"{lever.name} ({rule})",
        param=lever.param, dose=lever.sign * (x - x0), unit=lever.unit, value=x, target=target.value,
        target_measure=target.measure, reached=res.reached, delta_kfs_deg=float(r["delta_kfs_deg"]),
        foot_clearance_mm=float(r["foot_clearance_mm"]), speed_m_s=float(r["speed_m_s"]),
        step_length_m=float(r["step_length_m"]), work_J_per_step=work_per_step(r),
        extra_work_J=work_per_step(r) - start_work, reason=res.reason, status=str(res.status),
        stop_rule=rule if lever.per_stop_rule else "", evaluations=evaluations)


def interventions(fitted: PatientFit, *, target: Target | None = None, engine: str | None = None,
                  levers: tuple[Lever, ...] = LEVERS, with_reference: bool = True) -> InterventionSet:
    """Each lever of ``levers`` alone, from the fitted gait, dosed to restore ``target`` (default: the
    upright reference's dKFS, :func:`upright_reference`). ``fitted`` must have ``reached`` its patient.
    ``with_reference``: the upright reference is solved (for its knee curve) with an explicit target too."""
    import time

    if not fitted.reached or fitted.gait is None:
        raise ValueError("interventions need a fitted gait: " + (fitted.reason or "the fit was not reached"))
    t0 = time.perf_counter()
    engine = engine or fitted.engine
    reference = upright_reference(fitted, engine=engine) if (target is None or with_reference) else None
    if target is None:
        ref_gait = reference.gait
        if ref_gait is None or not ref_gait.stable:
            raise ValueError(f"no upright reference gait for the default target: {reference.how}; give a target")
        target = Target("delta_kfs_deg", float(ref_gait.measures["delta_kfs_deg"]), "deg",
                        source=reference.how)
    rows: list[Intervention] = []
    from mjgait.gait.record import gait_record

    start_rec = gait_record(fitted.gait)
    start_work = work_per_step(start_rec)
    for lever in levers:
        for rule, changes in (KNEE_STOP_RULES.items() if lever.per_stop_rule else [("", {})]):
            params = fitted.params.replace(**lever.fixed, **changes)
            solver = Solver(engine, {ERROR_KEY: lambda r, m=target.measure: 1.0 + (float(r[m]) - target.value)})
            base = params.to_dict()
            rec0 = solver(base, start_rec["fixed_point"], fitted.params.to_dict()) if (lever.fixed or changes) \
                else dict(start_rec, **{ERROR_KEY: 1.0 + (float(start_rec[target.measure]) - target.value)})
            if rec0["status"] != "ok":
                res = HeldResult(False, {lever.param: base[lever.param]}, rec0, status=rec0["status"],
                                 reason=f"no stable gait with the lever's settings: {rec0['reason']}")
            else:
                res = lever_dose(solver, base, rec0, lever.param, target.measure, target.value, LEVER_TOL,
                                 lever.step(params), sign=lever.sign)
            rows.append(_row(lever, rule, fitted, res, target, start_work, solver.calls))
    return InterventionSet(fitted, target, rows, reference, time.perf_counter() - t0)
