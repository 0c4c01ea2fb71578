"""The explorer's patient panel: ``mjgait patient`` through the JSON API.

The page sends what ``mjgait patient`` takes (crouch, speed, step length, optionally height and mass,
engine, target, levers) as query keys; :func:`parse_patient` checks them in the server process
(one-line :class:`ParamError`, HTTP 400, before any simulation), :func:`patient_json` runs the fit and
the interventions (:mod:`mjgait.patient`) in a worker process, and a knee curve uploaded with the
request (:func:`knee_curve_upload`: the file's bytes, read by :func:`mjgait.patient.read_knee_curve`)
is compared with the fitted model's curve in the server (:func:`with_knee_curve`), so one fit serves
every curve compared with it.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from mjgait.walker.params import ParamError

__all__ = ["PATIENT_KEYS", "PATIENT_TIMEOUT_S", "MAX_UPLOAD_BYTES", "parse_patient", "patient_json",
           "knee_curve_upload", "with_knee_curve"]

#: query key -> (the Patient field or option, what it is) of the patient panel
PATIENT_KEYS = {"crouch": "crouch_deg", "speed": "speed_m_s", "step_length": "step_length_m", "height": "height_m",
                "mass": "mass_kg", "engine": "engine", "target": "target", "levers": "levers"}
#: a fit and five levers take about a minute on two busy cores (analytic); MuJoCo takes longer
PATIENT_TIMEOUT_S = 900.0
#: a knee curve of one gait cycle is a few kB; anything far larger is not one
MAX_UPLOAD_BYTES = 2_000_000
#: query keys of a knee curve upload
UPLOAD_KEYS = ("knee_name",)


def _number(key: str, text: str) -> float:
    import math

    try:
        x = float(text)
    except (TypeError, ValueError):
        raise ParamError(f"{key} must be a number, got {text!r}") from None
    if not math.isfinite(x):
        raise ParamError(f"{key} must be a finite number, got {text!r}")
    return x


def parse_patient(query: dict[str, str]) -> dict[str, Any]:
    """The panel's query as :func:`patient_json`'s keyword arguments (values checked as ``mjgait patient``
    checks them); :class:`ParamError` (one line) for anything wrong."""
    from mjgait.cli.common import BadInput
    from mjgait.cli.patient import LEVER_KEYS, parse_target
    from mjgait.patient.fitting import Patient

    unknown = sorted(set(query) - set(PATIENT_KEYS))
    if unknown:
        raise ParamError(f"unknown parameter {unknown[0]!r}: use {', '.join(PATIENT_KEYS)}")
    for key in ("crouch", "speed", "step_length"):
        if key not in query:
            raise ParamError(f"{key} is required ({PATIENT_KEYS[key]})")
    nums = {PATIENT_KEYS[k]: _number(k, query[k]) for k in ("crouch", "speed", "step_length", "height", "mass")
            if query.get(k, "") != ""}
    Patient(**nums)  # PatientError (a ParamError): an impossible speed, a body out of range, ...
    engine = query.get("engine", "analytic")
    if engine not in ("analytic", "mujoco"):
        raise ParamError(f"engine must be analytic or mujoco, got {engine!r}")
    target = query.get("target") or None
    try:
        parse_target(target)
    except BadInput as e:
        raise ParamError(str(e).replace("--target", "target")) from None
    levers = query.get("levers") or None
    if levers is not None:
        names = [t.strip() for t in levers.split(",") if t.strip()]
        bad = [n for n in names if n not in LEVER_KEYS]
        if bad or not names:
            raise ParamError(f"levers: unknown lever {', '.join(bad) or repr(levers)} "
                             f"(choose from {', '.join(LEVER_KEYS)})")
        levers = ",".join(names)
    return {**{k: nums.get(k) for k in ("crouch_deg", "speed_m_s", "step_length_m", "height_m", "mass_kg")},
            "engine": engine, "target": target, "levers": levers}


def _curve(c) -> dict[str, list[float]] | None:
    return None if c is None else {"pct": [float(x) for x in c.pct], "knee_deg": [float(x) for x in c.knee_deg]}


def patient_json(crouch_deg: float, speed_m_s: float, step_length_m: float, height_m: float | None,
                 mass_kg: float | None, engine: str = "analytic", target: str | None = None,
                 levers: str | None = None) -> dict[str, Any]:
    """``mjgait patient --json``'s object for one patient (the worker process's job), plus what the page
    draws: ``gait`` (the fitted gait's payload, :func:`mjgait.explore.service.gait_payload`),
    ``model_curve`` and ``reference_curve`` (knee flexion over the cycle, deg) and ``text`` (the
    command's table)."""
    from mjgait.cli.patient import LEVER_KEYS, parse_target
    from mjgait.explore.service import gait_payload
    from mjgait.patient import LEVERS, Patient, PatientResult, fit, format_text, interventions

    patient = Patient(crouch_deg, speed_m_s, step_length_m, height_m, mass_kg)
    chosen = LEVERS if levers is None else tuple(lv for lv in LEVERS
                                                 if lv.name in {LEVER_KEYS[n] for n in levers.split(",")})
    fitted = fit(patient, engine=engine)
    iset = interventions(fitted, target=parse_target(target), engine=engine, levers=chosen) if fitted.reached \
        else None
    result = PatientResult(fitted, iset, None)
    out = result.to_dict()
    out["text"] = format_text(result)
    out["failure"] = None if fitted.reached else fitted.failure_text()
    out["gait"] = gait_payload(fitted.gait) if fitted.gait is not None else None
    out["model_curve"] = _curve(result.model_curve)
    out["reference_curve"] = _curve(result.reference_curve)
    return out


def knee_curve_upload(name: str, data: bytes):
    """The :class:`mjgait.patient.KneeCurve` of an uploaded file (its name gives the format); one-line
    :class:`ParamError` for a file that cannot be used, naming it."""
    from mjgait.patient.knee_curve import CURVE_SUFFIXES, KneeCurveError, read_knee_curve

    base = Path(name or "").name
    if not base.lower().endswith(CURVE_SUFFIXES):
        raise ParamError(f"knee curve file must end in {', '.join(CURVE_SUFFIXES)}, got {base!r}")
    if not data:
        raise ParamError(f"{base}: the upload is empty")
    if len(data) > MAX_UPLOAD_BYTES:
        raise ParamError(f"{base}: {len(data)} bytes is too large for one gait cycle's knee curve "
                         f"(at most {MAX_UPLOAD_BYTES} bytes)")
    with tempfile.TemporaryDirectory(prefix="mjgait-knee-") as tmp:
        path = Path(tmp) / base
        path.write_bytes(data)
        try:
            curve = read_knee_curve(path)
        except KneeCurveError as e:
            raise ParamError(str(e)) from None
    curve.source = base
    return curve


def with_knee_curve(out: dict[str, Any], curve) -> dict[str, Any]:
    """``out`` (:func:`patient_json`) with the uploaded curve (``patient_curve``) and its comparison with
    the model's (``knee_curve``: RMS over swing, peak and timing differences), as ``mjgait patient
    --knee-curve`` reports it."""
    import numpy as np

    from mjgait.gait.record import json_safe
    from mjgait.patient.knee_curve import KneeCurve, compare

    out = dict(out, patient_curve=_curve(curve))
    mc = out.get("model_curve")
    if mc is not None:
        c = compare(curve, KneeCurve(np.asarray(mc["pct"]), np.asarray(mc["knee_deg"]), "model", "knee_deg"))
        out["knee_curve"] = json_safe({**c.to_dict(), "source": curve.source, "column": curve.column,
                                       "flipped": curve.flipped, "in_degrees": curve.in_degrees})
    return out
