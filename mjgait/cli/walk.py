"""Command line: walk N steps from the periodic gait at one point, optionally perturbed.

    python -m mjgait.cli.walk [--engine mujoco|analytic] [--steps N] [--crouch DEG] [--pushoff NS]
                          [--hip-k NM_PER_RAD] [--floor-contact] [--floor-step-mm H]
                          [--pushoff-duration-ms T] [--json PATH|-]

``--floor-step-mm H``: from the first heel strike on, the floor is H mm lower (negative:
higher), both engines. ``--floor-contact``: the swing foot collides with the floor (MuJoCo).
``--pushoff-duration-ms T``: each push-off is a force of constant magnitude P/T over the
last T ms of stance, ending at heel strike (MuJoCo; 0 is the impulse). See :mod:`mjgait.gait.walking`.

Exit codes: 0 all steps walked; 1 the walk ended early (a fall, a trip, no heel strike)
or no periodic gait to start from; 2 bad input; 3 an output could not be written; 130
interrupted.
"""

from __future__ import annotations

import sys
from typing import Sequence

from mjgait.cli.run import (
    _DEFAULTS,
    _GAIT_OPTIONS,
    DEFAULT_ENGINE,
    ENGINES,
    _BadInput,
    _finite_float,
    _Parser,
    param_range_text,
)
from mjgait.infra.outputs import EXIT_EPILOG, probe_output, write_json
from mjgait.walker.params import ParamError, WalkerParams

__all__ = ["main", "build_parser"]


def build_parser() -> _Parser:
    p = _Parser(prog="python -m mjgait.cli.walk", description=(
        "Walk N consecutive steps from the periodic gait (no periodic solve), with optional "
        "perturbations: a floor under the swing foot, a floor step, a push-off with duration."),
        epilog=EXIT_EPILOG)
    p.add_argument("--engine", choices=ENGINES, default=DEFAULT_ENGINE,
                   help=f"simulation engine (default {DEFAULT_ENGINE})")
    p.add_argument("--steps", type=int, default=20, metavar="N", help="steps to walk (default 20)")
    for flag, name, metavar, what in _GAIT_OPTIONS:
        p.add_argument(flag, type=_finite_float(flag), default=_DEFAULTS[name], metavar=metavar,
                       help=f"{what}, {param_range_text(name, metavar)} (default {_DEFAULTS[name]:g})")
    p.add_argument("--floor-contact", action="store_true",
                   help="the swing foot collides with the floor during swing (mujoco only)")
    p.add_argument("--floor-step-mm", type=_finite_float("--floor-step-mm"), default=0.0, metavar="H",
                   help="from the first heel strike on the floor is H mm lower (negative: higher)")
    p.add_argument("--pushoff-duration-ms", type=_finite_float("--pushoff-duration-ms"), default=0.0,
                   metavar="T", help="each push-off as a constant force over the last T ms of stance, ending at "
                                     "heel strike (mujoco only; 0: the impulse)")
    p.add_argument("--json", metavar="PATH|-", default=None,
                   help="write the walk as one JSON object to PATH, or to stdout with '-'")
    return p


def _error(code: int, msg: str) -> int:
    print(f"mjgait.cli.walk: error: {msg}", file=sys.stderr)
    return code


def format_walk(obj: dict) -> str:
    """A short text summary of a walk's JSON object."""
    lines = [f"{obj['engine']}: {obj['steps_completed']}/{obj['steps_requested']} steps"
             + (f", ended: {obj['reason']}" if obj["fell"] else "")]
    lines.append(f"{'step':>4} {'speed m/s':>10} {'dKFS deg':>9} {'clear. mm':>10} {'length m':>9}")
    for r in obj["steps"]:
        def f(k, fmt, r=r):
            return fmt.format(r[k]) if r.get(k) is not None else "-"
        lines.append(f"{r['step']:>4} {f('speed_m_s', '{:10.4f}')} {f('delta_kfs_deg', '{:9.3f}')} "
                     f"{f('foot_clearance_mm', '{:10.3f}')} {f('step_length_m', '{:9.4f}')}")
    for c in obj["swing_floor_contacts"]:
        lines.append(f"swing-floor contact: step {c['step'] + 1}, t {c['t_s']:.4f} s, "
                     f"{c['pct_cycle'] if c['pct_cycle'] is not None else float('nan'):.1f} % cycle, "
                     f"impulse {c['impulse_Ns']:.4g} N s")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Exit codes: 0 walked, 1 ended early, 2 bad input, 3 I/O failure, 130 interrupted."""
    from mjgait.gait.walking import check_walk_options

    try:
        args = build_parser().parse_args(argv)
        if not 1 <= args.steps <= 10000:
            raise _BadInput(f"--steps must be 1-10000, got {args.steps}")
        params = WalkerParams(crouch_deg=args.crouch, pushoff_Ns=args.pushoff, hip_k_Nm_per_rad=args.hip_k)
        check_walk_options(args.engine, floor_step_m=args.floor_step_mm * 1e-3, floor_contact=args.floor_contact,
                           pushoff_duration_s=args.pushoff_duration_ms * 1e-3)
        if args.json is not None:
            msg = probe_output(args.json, "--json")
            if msg:
                raise _BadInput(msg)
    except (_BadInput, ParamError, ValueError) as e:
        return _error(2, str(e))
    try:
        from mjgait.gait.walking import walk, walk_json

        w = walk(params, engine=args.engine, steps=args.steps, floor_step_m=args.floor_step_mm * 1e-3,
                 floor_contact=args.floor_contact, pushoff_duration_s=args.pushoff_duration_ms * 1e-3)
        obj = walk_json(w)
        print(format_walk(obj), file=sys.stderr if args.json == "-" else sys.stdout)
        if args.json is not None:
            write_json(args.json, obj)
        return 0 if not obj["fell"] and obj["steps_completed"] == obj["steps_requested"] else 1
    except OSError as e:
        return _error(3, f"cannot write output: {e}")
    except KeyboardInterrupt:
        return _error(130, "interrupted")


if __name__ == "__main__":
    sys.exit(main())
