"""Command line: find the periodic gait at one parameter set and report its measures.

    mjgait run [--engine mujoco|analytic] [--crouch DEG] [--pushoff NS]
               [--hip-k NM_PER_RAD] [--json PATH|-] [--compare] [render options]

(also ``python -m mjgait.run``). Exit codes: 0 a periodic gait was found; 1 none was found
(the JSON then says ``periodic: false`` and the classified ``status``); 2 bad input (one line
on stderr, before any simulation); 3 an output could not be written (one line); 4 an internal
error; 130 interrupted. The JSON object is :func:`mjgait.gait.record.gait_json`.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, Sequence

from mjgait.cli.common import (
    DEFAULT_ENGINE,
    BadInput,
    Parser,
    add_engine,
    add_gait_params,
    add_json,
    check_outputs,
    gait_params,
    prog_name,
    run_command,
)
from mjgait.engines.base import ENGINE_NAMES
from mjgait.gait.record import gait_difference, gait_json, json_safe
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import ENERGY_KEYS

__all__ = ["main", "build_parser", "format_table", "DEFAULT_ENGINE"]

#: the engine difference under its old name here, for the explorer until it imports
#: mjgait.gait.record itself (as gait_json, which this module imports)
_difference = gait_difference

#: every output option of run (the rendering ones when its extras are installed)
OUTPUT_OPTIONS = ("json", "render", "stick", "plot", "export", "osim")


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    p = Parser(prog=prog_name("mjgait.run", prog), description=(
        "Find the periodic gait of the passive-knee walker and print its outcome measures."))
    add_engine(p, default=None, help=f"simulation engine (default {DEFAULT_ENGINE}); 'analytic' is the exact "
                                     "hybrid model; not with --compare")
    add_gait_params(p)
    add_json(p, "write the results as one JSON object to PATH, or to stdout with '-'")
    p.add_argument("--compare", action="store_true",
                   help="run both engines (analytic and mujoco; --engine is an error here) and show them side "
                        "by side (JSON: analytic, mujoco, difference)")
    try:
        from mjgait.cli.render_options import add_render_args
    except ImportError:  # rendering extras not installed
        pass
    else:
        add_render_args(p)
    return p


_ROWS = [
    ("speed_m_s", "speed", "m/s", "{:.4f}"),
    ("step_frequency_steps_s", "step frequency", "steps/s", "{:.4f}"),
    ("step_length_m", "step length", "m", "{:.4f}"),
    ("peak_knee_flexion_deg", "peak knee flexion (PKFS)", "deg", "{:.2f}"),
    ("delta_kfs_deg", "swing knee flexion (dKFS)", "deg", "{:.2f}"),
    ("peak_knee_flexion_pct", "PKFS at", "% cycle", "{:.1f}"),
    ("knee_strike_pct", "knee strike at", "% cycle", "{:.1f}"),
    ("foot_clearance_mm", "foot clearance (60-90 %)", "mm", "{:.2f}"),
] + [(f"energy_J.{k}", f"energy: {k.replace('_', ' ')}", "J", "{:.3f}") for k in ENERGY_KEYS]


def _get(d: dict, key: str) -> Any:
    for part in key.split("."):
        d = d.get(part) if isinstance(d, dict) else None
    return d


def _fmt(fmt: str, x: Any) -> str:
    return "-" if x is None else fmt.format(x)


def format_table(results: dict[str, dict[str, Any]]) -> str:
    """A readable table of one or more engines' results (columns = engines)."""
    names = list(results)
    lines = []
    first = results[names[0]]
    pr = first["params"]
    lines.append(f"crouch {pr['crouch_deg']:g} deg, push-off {pr['pushoff_Ns']:g} N s, "
                 f"hip spring {pr['hip_k_Nm_per_rad']:g} N m/rad")
    head = f"{'measure':<30}{'unit':<9}" + "".join(f"{n:>14}" for n in names)
    if len(names) == 2:
        head += f"{'difference':>14}"
    lines += [head, "-" * len(head)]
    for key, label, unit, fmt in _ROWS:
        vals = [_get(results[n], key) for n in names]
        row = f"{label:<30}{unit:<9}" + "".join(f"{_fmt(fmt, x):>14}" for x in vals)
        if len(names) == 2:
            d = None if None in vals else vals[1] - vals[0]
            row += f"{_fmt(fmt, d):>14}"
        lines.append(row)
    for label, fn in (("status", lambda r: r["status"]), ("stable", lambda r: "yes" if r["stable"] else "no"),
                      ("Floquet |multipliers|", lambda r: " ".join(f"{a:.3f}" for a in r["floquet_abs"]) or "-"),
                      ("solve time (s)", lambda r: f"{r['solve_time_s']:.2f}")):
        lines.append(f"{label:<39}" + "".join(f"{fn(results[n]):>{max(14, len(fn(results[n])) + 2)}}"
                                              for n in names))
    for n in names:
        if results[n]["reason"]:
            lines.append(f"{n}: {results[n]['reason']}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 periodic gait(s) found, 1 none, 2 bad input, 3 I/O failure, 4 internal error,
    130 interrupted."""
    name = prog_name("mjgait.run", prog)
    return run_command(name, lambda: _check(argv, prog), lambda c: _run(*c, prog=name),
                       io_what="cannot write output")


def _check(argv: Sequence[str] | None, prog: str | None) -> tuple[argparse.Namespace, WalkerParams]:
    args = build_parser(prog).parse_args(argv)
    if args.compare and args.engine is not None:
        raise BadInput("--compare runs both engines: drop --engine")
    args.engine = args.engine or DEFAULT_ENGINE
    params = gait_params(args)
    validate = getattr(sys.modules.get("mjgait.cli.render_options"), "validate_render_args", None)
    if validate is not None:
        msg = validate(args)  # the rendering options' values, suffixes and paths
        if msg:
            raise BadInput(msg)
    check_outputs({f"--{o}": getattr(args, o, None) for o in OUTPUT_OPTIONS})
    return args, params


def _run(args: argparse.Namespace, params: WalkerParams, *, prog: str) -> int:
    from mjgait.gait.continuation import find_gait

    engines = ENGINE_NAMES if args.compare else (args.engine,)
    gaits = {name: find_gait(params, engine=name) for name in engines}
    ghost = None
    if getattr(args, "ghost", False):  # the analytic gait drawn beside the MuJoCo one
        ghost = gaits.get("analytic") or find_gait(params, engine="analytic")
    results = {name: gait_json(g) for name, g in gaits.items()}
    table_out = sys.stderr if args.json == "-" else sys.stdout
    print(format_table(results), file=table_out)
    if args.json is not None:
        from mjgait.infra.outputs import write_json

        payload = dict(results, difference=json_safe(gait_difference(results["analytic"], results["mujoco"]))) \
            if args.compare else results[engines[0]]
        write_json(args.json, payload)
    handle = getattr(sys.modules.get("mjgait.cli.render_options"), "handle_render_args", None)
    main_gait = gaits["mujoco"] if args.compare else gaits[engines[-1]]
    if handle is not None:
        if main_gait.periodic:
            handle(args, main_gait, compare_gait=gaits.get("analytic") if args.compare else None,
                   ghost_gait=ghost if ghost is not None and ghost.periodic else None, prog=prog)
        else:
            _say_skipped(args, main_gait, prog)
    return 0 if all(g.periodic for g in gaits.values()) else 1


def _say_skipped(args: argparse.Namespace, gait: Any, prog: str) -> None:
    """One line on stderr for the outputs that need a periodic gait (videos, figures, export)."""
    from mjgait.cli.common import say

    asked = [f"--{o}" for o in OUTPUT_OPTIONS[1:] if getattr(args, o, None) is not None]
    asked += ["--view"] if getattr(args, "view", False) else []
    if asked:
        say(prog, f"{', '.join(asked)}: not written: the {gait.engine} gait is not periodic ({gait.status})")


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.run"))
