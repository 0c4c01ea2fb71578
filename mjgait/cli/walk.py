"""Command line: walk N steps from the periodic gait at one point, optionally perturbed.

    mjgait walk [--engine mujoco|analytic] [--steps N] [--crouch DEG] [--pushoff NS]
                [--hip-k NM_PER_RAD] [--floor-contact] [--floor-step-mm H]
                [--pushoff-duration-ms T] [--json PATH|-]

``--floor-step-mm H``: from the first heel strike on, the floor is H mm lower (negative:
higher), both engines. ``--floor-contact``: the swing foot collides with the floor (MuJoCo).
``--pushoff-duration-ms T``: each push-off is a force of constant magnitude P/T over the
last T ms of stance, ending at heel strike (MuJoCo; 0 is the impulse). See :mod:`mjgait.gait.walking`.

Exit codes: 0 all steps walked; 1 the walk ended early (a fall, a trip, no heel strike)
or no periodic gait to start from; 2 bad input; 3 an output could not be written; 4 an
internal error; 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from mjgait.cli.common import (
    DEFAULT_ENGINE,
    BadInput,
    Parser,
    add_engine,
    add_gait_params,
    add_json,
    check_outputs,
    finite_float,
    gait_params,
    prog_name,
    run_command,
)
from mjgait.walker.params import WalkerParams

__all__ = ["main", "build_parser"]


def build_parser(prog: str | None = None) -> Parser:
    p = Parser(prog=prog_name("mjgait.cli.walk", prog), description=(
        "Walk N consecutive steps from the periodic gait (no periodic solve), with optional "
        "perturbations: a floor under the swing foot, a floor step, a push-off with duration."))
    add_engine(p, default=DEFAULT_ENGINE, help=f"simulation engine (default {DEFAULT_ENGINE})")
    p.add_argument("--steps", type=int, default=20, metavar="N", help="steps to walk (default 20)")
    add_gait_params(p)
    p.add_argument("--floor-contact", action="store_true",
                   help="the swing foot collides with the floor during swing (mujoco only)")
    p.add_argument("--floor-step-mm", type=finite_float("--floor-step-mm"), default=0.0, metavar="H",
                   help="from the first heel strike on the floor is H mm lower (negative: higher)")
    p.add_argument("--pushoff-duration-ms", type=finite_float("--pushoff-duration-ms"), default=0.0,
                   metavar="T", help="each push-off as a constant force over the last T ms of stance, ending at "
                                     "heel strike (mujoco only; 0: the impulse)")
    add_json(p, "write the walk as one JSON object to PATH, or to stdout with '-'")
    return p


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
        lines.append(f"swing-floor contact: step {c['step']}, t {c['t_s']:.4f} s, "
                     f"{c['pct_cycle'] if c['pct_cycle'] is not None else float('nan'):.1f} % cycle, "
                     f"impulse {c['impulse_Ns']:.4g} N s")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 walked, 1 ended early, 2 bad input, 3 I/O failure, 4 internal error, 130 interrupted."""
    return run_command(prog_name("mjgait.cli.walk", prog), lambda: _check(argv, prog), lambda c: _walk(*c),
                       io_what="cannot write output")


def _check(argv: Sequence[str] | None, prog: str | None) -> tuple[argparse.Namespace, WalkerParams]:
    from mjgait.gait.walking import check_walk_options

    args = build_parser(prog).parse_args(argv)
    if not 1 <= args.steps <= 10000:
        raise BadInput(f"--steps must be 1-10000, got {args.steps}")
    params = gait_params(args)
    check_walk_options(args.engine, floor_step_m=args.floor_step_mm * 1e-3, floor_contact=args.floor_contact,
                       pushoff_duration_s=args.pushoff_duration_ms * 1e-3)  # ValueError: exit 2
    check_outputs({"--json": args.json})
    return args, params


def _walk(args: argparse.Namespace, params: WalkerParams) -> int:
    from mjgait.gait.walking import walk, walk_json
    from mjgait.infra.outputs import write_json

    w = walk(params, engine=args.engine, steps=args.steps, floor_step_m=args.floor_step_mm * 1e-3,
             floor_contact=args.floor_contact, pushoff_duration_s=args.pushoff_duration_ms * 1e-3)
    obj = walk_json(w)
    print(format_walk(obj), file=sys.stderr if args.json == "-" else sys.stdout)
    if args.json is not None:
        write_json(args.json, obj)
    return 0 if not obj["fell"] and obj["steps_completed"] == obj["steps_requested"] else 1


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.walk"))
