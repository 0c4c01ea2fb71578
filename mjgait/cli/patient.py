"""Command line: a patient in, a treatment comparison out.

    mjgait patient --crouch DEG --speed M_S --step-length M [--height M --mass KG]
                   [--knee-curve FILE] [--engine analytic|mujoco] [--json PATH|-]
                   [--report FILE.pdf|FILE.html] [--target clearance_mm=VALUE] [--levers NAME,...]

The walker is scaled to the patient and fitted to the measured speed and step length
(:func:`mjgait.patient.fit`); each treatment lever alone is then dosed to restore the target
(:func:`mjgait.patient.interventions`). Exit codes: 0 done (a lever that falls short of its target is
a result, not an error); 1 no stable gait reproduces the patient (one line naming the range the fit
found); 2 bad input (one line, before any simulation: an impossible speed or step length, a knee
curve file that cannot be used, a body out of range, an unknown report type); 3 an output could not
be written; 130 interrupted.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

from mjgait.cli.common import BadInput, Parser, check_outputs, finite_float, prog_name, run_command, say
from mjgait.infra.outputs import write_json

__all__ = ["main", "build_parser", "LEVER_KEYS", "parse_target"]

#: --levers names -> the lever's name in mjgait.patient.levers.LEVERS
LEVER_KEYS = {"crouch": "crouch reduction", "pushoff": "push-off", "hip": "hip flexion spring",
              "knee-pulse": "knee flexion pulse", "knee-velocity": "knee velocity at toe-off"}


def build_parser(prog: str | None = None) -> Parser:
    from mjgait.patient.fitting import HEIGHT_RANGE_M, MASS_RANGE_KG
    from mjgait.walker.params import WalkerParams

    d = WalkerParams()

    p = Parser(prog=prog_name("mjgait.cli.patient", prog), description=(
        "Fit the walker to a patient (body, crouch, speed, step length) and compare treatment levers, each "
        "alone, by the dose that restores the upright walker's swing knee flexion (or a clearance target)."))
    p.add_argument("--crouch", type=finite_float("--crouch"), required=True, metavar="DEG",
                   help="stance knee flexion (crouch), 0 <= DEG < 60 deg")
    p.add_argument("--speed", type=finite_float("--speed"), required=True, metavar="M_S",
                   help="walking speed, m/s (Froude number v^2/(g L) below 1)")
    p.add_argument("--step-length", type=finite_float("--step-length"), required=True, metavar="M",
                   help="step length (heel strike to the other foot's heel strike), m")
    p.add_argument("--height", type=finite_float("--height"), default=None, metavar="M",
                   help=f"body height, {HEIGHT_RANGE_M[0]:g}-{HEIGHT_RANGE_M[1]:g} m (with --mass; default the "
                        f"paper's walker, {d.height_m:.3g} m)")
    p.add_argument("--mass", type=finite_float("--mass"), default=None, metavar="KG",
                   help=f"body mass, {MASS_RANGE_KG[0]:g}-{MASS_RANGE_KG[1]:g} kg (with --height; default "
                        f"{d.total_mass_kg:.3g} kg)")
    p.add_argument("--knee-curve", default=None, metavar="FILE",
                   help="the patient's knee flexion over the cycle: OpenSim .mot/.sto (knee_angle_r or "
                        "knee_angle_l) or CSV (%% cycle, knee flexion deg)")
    p.add_argument("--engine", choices=("analytic", "mujoco"), default="analytic",
                   help="simulation engine (default analytic: the exact hybrid model)")
    p.add_argument("--json", metavar="PATH|-", default=None,
                   help="write the results as one JSON object to PATH, or to stdout with '-'")
    p.add_argument("--report", metavar="FILE", default=None,
                   help="a one-page report: FILE.pdf (matplotlib) or FILE.html (self-contained)")
    p.add_argument("--target", metavar="MEASURE=VALUE", default=None,
                   help="what each lever restores: clearance_mm=VALUE (foot clearance, mm) or "
                        "delta_kfs_deg=VALUE (default: the upright walker's dKFS at the same speed and step length)")
    p.add_argument("--levers", metavar="NAME,...", default=None,
                   help=f"the levers to dose (default all): {', '.join(LEVER_KEYS)}")
    return p


def parse_target(text: str | None):
    """``clearance_mm=2.0`` -> Target; None -> None (the default target). BadInput for anything else."""
    if text is None:
        return None
    from mjgait.patient.levers import TARGET_MEASURES, Target

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or key not in TARGET_MEASURES:
        raise BadInput(f"--target must be MEASURE=VALUE with MEASURE one of {', '.join(TARGET_MEASURES)}, got {text!r}")
    try:
        x = float(value)
    except ValueError:
        raise BadInput(f"--target {key}: {value!r} is not a number") from None
    if not math.isfinite(x):
        raise BadInput(f"--target {key}: must be a finite number, got {value!r}")
    measure, unit = TARGET_MEASURES[key]
    return Target(measure, x, unit, source="--target")


def _levers(text: str | None):
    from mjgait.patient.levers import LEVERS

    if text is None:
        return LEVERS
    names = [t.strip() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in LEVER_KEYS]
    if bad or not names:
        raise BadInput(f"--levers: unknown lever {', '.join(bad) or repr(text)} (choose from {', '.join(LEVER_KEYS)})")
    return tuple(lv for lv in LEVERS if lv.name in {LEVER_KEYS[n] for n in names})


def _check(argv: Sequence[str] | None, prog: str | None) -> dict[str, Any]:
    from mjgait.patient.fitting import Patient
    from mjgait.patient.knee_curve import read_knee_curve
    from mjgait.patient.report import REPORT_SUFFIXES

    args = build_parser(prog).parse_args(argv)
    patient = Patient(args.crouch, args.speed, args.step_length, args.height, args.mass)
    target = parse_target(args.target)
    levers = _levers(args.levers)
    if args.report is not None and not args.report.lower().endswith(REPORT_SUFFIXES):
        raise BadInput(f"--report must end in {', '.join(REPORT_SUFFIXES)}, got {args.report!r}")
    knee = read_knee_curve(args.knee_curve) if args.knee_curve is not None else None
    check_outputs({"--json": args.json, "--report": args.report})
    return {"args": args, "patient": patient, "target": target, "levers": levers, "knee": knee}


def _act(c: dict[str, Any], prog: str) -> int:
    from mjgait.patient.fitting import fit
    from mjgait.patient.levers import interventions
    from mjgait.patient.report import PatientResult, format_text, write_report

    args = c["args"]
    fitted = fit(c["patient"], engine=args.engine)
    iset = None
    if fitted.reached:
        iset = interventions(fitted, target=c["target"], engine=args.engine, levers=c["levers"])
    result = PatientResult(fitted, iset, c["knee"])
    out = sys.stderr if args.json == "-" else sys.stdout
    print(format_text(result), file=out, flush=True)
    if args.json is not None:
        write_json(args.json, result.to_dict())
    if args.report is not None:
        write_report(args.report, result)
    if not fitted.reached:
        say(prog, f"error: {fitted.failure_text()}")
        return 1
    return 0


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 done, 1 no stable gait reproduces the patient, 2 bad input, 3 I/O failure, 130
    interrupted (:func:`mjgait.cli.common.run_command`)."""
    name = prog_name("mjgait.cli.patient", prog)
    return run_command(name, lambda: _check(argv, prog), lambda c: _act(c, name), io_what="cannot write output")


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.patient"))
