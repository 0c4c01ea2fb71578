"""A patient in, a treatment comparison out.

:func:`fit` scales the walker to a patient's body and crouch and finds the push-off and hip spring that
reproduce the measured speed and step length; :func:`interventions` doses each treatment lever alone so
that it restores a target (by default the upright walker's swing knee flexion at the same speed and step
length); :func:`read_knee_curve` reads a measured knee flexion curve (OpenSim ``.mot``/``.sto`` or CSV)
and :func:`compare` sets it against the model's. ``mjgait patient`` (:mod:`mjgait.cli.patient`) is the
command line; docs/patient.md a worked example.

    >>> from mjgait.patient import Patient, fit, interventions
    >>> f = fit(Patient(crouch_deg=25, speed_m_s=0.60, step_length_m=0.45, height_m=1.30, mass_kg=28))
    >>> rows = interventions(f).to_frame()          # doctest: +SKIP
"""

from mjgait.patient.fitting import FIT_TOL, Patient, PatientError, PatientFit, fit
from mjgait.patient.knee_curve import (
    KneeComparison,
    KneeCurve,
    KneeCurveError,
    compare,
    model_knee_curve,
    read_knee_curve,
)
from mjgait.patient.levers import (
    KNEE_STOP_RULES,
    LEVER_TOL,
    LEVERS,
    Intervention,
    InterventionSet,
    Lever,
    ReferenceGait,
    Target,
    interventions,
    upright_reference,
)
from mjgait.patient.report import PatientResult, format_text, write_report

__all__ = ["Patient", "PatientError", "PatientFit", "fit", "FIT_TOL", "Lever", "LEVERS", "LEVER_TOL",
           "KNEE_STOP_RULES", "Target", "Intervention", "InterventionSet", "ReferenceGait", "interventions",
           "upright_reference", "KneeCurve", "KneeComparison", "KneeCurveError", "read_knee_curve",
           "model_knee_curve", "compare", "PatientResult", "format_text", "write_report"]
