"""Command line: find the periodic gait at one parameter set and report its measures.

    mjgait run [--engine mujoco|analytic] [--crouch DEG] [--pushoff NS]
               [--hip-k NM_PER_RAD] [--json PATH|-] [--compare] [render options]
               [--period 1|2 [--period-param FIELD]]

(also ``python -m mjgait.run``). Exit codes: 0 a periodic gait was found; 1 none was found
(the JSON then says ``periodic: false`` and the classified ``status``); 2 bad input (one line
on stderr, before any simulation); 3 an output could not be written (one line); 4 an internal
error; 130 interrupted. The JSON object is :func:`mjgait.gait.record.gait_json`.

``--period 2`` asks for the two-step gait (a limp) that takes over past a period doubling: it is
continued in one parameter from the nominal walker
(:func:`mjgait.gait.limp.solve_period_two`); the JSON object is :func:`period_two_json`.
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
from mjgait.gait.record import dotted, gait_difference, gait_json, json_safe
from mjgait.walker.params import GAIT_PARAMS, WalkerParams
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
    p.add_argument("--period", type=int, choices=(1, 2), default=1,
                   help="1: the symmetric gait (default); 2: the two-step gait past a period doubling, continued "
                        "from the nominal walker in the one parameter that differs from it (see --period-param)")
    p.add_argument("--period-param", choices=GAIT_PARAMS, default=None, metavar="FIELD",
                   help=f"with --period 2: the parameter to continue in from its nominal value "
                        f"({', '.join(GAIT_PARAMS)}; default: the one of --crouch/--pushoff/--hip-k that differs "
                        "from the nominal walker)")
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
    w = max(len(label) for _, label, _, _ in _ROWS) + 2  # the longest label and two spaces: columns never touch
    head = f"{'measure':<{w}}{'unit':<9}" + "".join(f"{n:>14}" for n in names)
    if len(names) == 2:
        head += f"{'difference':>14}"
    lines += [head, "-" * len(head)]
    for key, label, unit, fmt in _ROWS:
        vals = [dotted(results[n], key) for n in names]
        row = f"{label:<{w}}{unit:<9}" + "".join(f"{_fmt(fmt, x):>14}" for x in vals)
        if len(names) == 2:
            d = None if None in vals else vals[1] - vals[0]
            row += f"{_fmt(fmt, d):>14}"
        lines.append(row)
    for label, fn in (("status", lambda r: r["status"]), ("stable", lambda r: "yes" if r["stable"] else "no"),
                      ("Floquet |multipliers|", lambda r: " ".join(f"{a:.3f}" for a in r["floquet_abs"]) or "-"),
                      ("solve time (s)", lambda r: f"{r['solve_time_s']:.2f}")):
        lines.append(f"{label:<{w + 9}}" + "".join(f"{fn(results[n]):>{max(14, len(fn(results[n])) + 2)}}"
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
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    if args.compare and args.engine is not None:
        raise BadInput("--compare runs both engines: drop --engine")
    args.engine = args.engine or DEFAULT_ENGINE
    params = gait_params(args)
    if args.period == 2:
        _check_period_two(parser, args, params)
        check_outputs({"--json": args.json})
        return args, params
    if args.period_param is not None:
        raise BadInput("--period-param needs --period 2")
    validate = getattr(sys.modules.get("mjgait.cli.render_options"), "validate_render_args", None)
    if validate is not None:
        msg = validate(args)  # the rendering options' values, suffixes and paths
        if msg:
            raise BadInput(msg)
    check_outputs({f"--{o}": getattr(args, o, None) for o in OUTPUT_OPTIONS})
    return args, params


def _run(args: argparse.Namespace, params: WalkerParams, *, prog: str) -> int:
    from mjgait.gait.continuation import find_gait

    if args.period == 2:
        return _run_period_two(args, params, prog=prog)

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


# --- --period 2: the two-step gait ----------------------------------------------------------------------------

#: (measure key, label, unit, format) of each step in the two-step table
_STEP_ROWS = [
    ("step_length_m", "step length", "m", "{:.4f}"),
    ("step_time_s", "step time", "s", "{:.4f}"),
    ("delta_kfs_deg", "swing knee flexion (dKFS)", "deg", "{:.2f}"),
    ("speed_m_s", "speed", "m/s", "{:.4f}"),
    ("foot_clearance_mm", "foot clearance (60-90 %)", "mm", "{:.2f}"),
]


def period_param(args: argparse.Namespace, params: WalkerParams) -> str:
    """The parameter the two-step gait is continued in: ``--period-param``, else the one gait parameter that
    differs from the nominal walker's (BadInput when none or several do)."""
    if args.period_param is not None:
        return args.period_param
    nominal = WalkerParams()
    differ = [k for k in GAIT_PARAMS if getattr(params, k) != getattr(nominal, k)]
    if len(differ) == 1:
        return differ[0]
    if not differ:
        raise BadInput("--period 2: every parameter is at its nominal value; set the one to vary "
                       "(e.g. --pushoff 105) or name it with --period-param pushoff_Ns")
    names = f"{', '.join(differ[:-1])} and {differ[-1]}"
    raise BadInput(f"--period 2: {names} differ from the nominal walker; say which parameter to vary, "
                   f"e.g. --period-param {differ[-1]}")


def _check_period_two(parser: argparse.ArgumentParser, args: argparse.Namespace, params: WalkerParams) -> None:
    """--period 2 takes neither --compare nor any rendering option (they need a one-step gait)."""
    if args.compare:
        raise BadInput("--compare is not supported with --period 2 (one engine at a time)")
    rendering = next((g for g in parser._action_groups if g.title and g.title.startswith("rendering")), None)
    given = [a.option_strings[0] for a in (rendering._group_actions if rendering else [])
             if getattr(args, a.dest, a.default) != a.default]
    if given:
        raise BadInput(f"{', '.join(given)}: not supported with --period 2")
    args.period_field = period_param(args, params)


def period_two_json(res: dict[str, Any], params: WalkerParams, field_name: str, engine: str) -> dict[str, Any]:
    """The JSON object of ``--period 2``: ``period``, ``found``, ``stable``, ``flip`` (the period-doubling edge
    record, None when none was found), ``steps`` (two measure dicts), the asymmetry ``step_length_m_diff`` and
    ``delta_kfs_deg_diff``, ``params``, ``engine``, the continued ``param`` and ``reason`` (empty when found)."""
    found = bool(res.get("found"))
    return json_safe({
        "period": 2, "found": found, "stable": bool(res.get("stable", False)), "flip": res.get("flip"),
        "steps": res.get("steps", []) if found else [],
        "step_length_m_diff": res.get("step_length_m_diff"), "delta_kfs_deg_diff": res.get("delta_kfs_deg_diff"),
        "multipliers": res.get("multipliers"), "fixed_point": res.get("fixed_point"),
        "params": {k: getattr(params, k) for k in GAIT_PARAMS}, "param": field_name, "engine": engine,
        "reason": "" if found else res.get("reason", ""), "mjgait_version": _version(),
    })


def _version() -> str:
    from mjgait._version import __version__

    return __version__


def format_period_two(obj: dict[str, Any]) -> str:
    """The two-step gait's table: both steps' measures side by side, their difference, stability, the flip."""
    pr = obj["params"]
    lines = [f"crouch {pr['crouch_deg']:g} deg, push-off {pr['pushoff_Ns']:g} N s, "
             f"hip spring {pr['hip_k_Nm_per_rad']:g} N m/rad ({obj['engine']} engine)"]
    flip = obj.get("flip")
    if flip:
        what = "two-step gait continued in {p} past the period doubling" if obj["found"] else "period doubling"
        lines.append(f"{what.format(p=obj['param'])} at {obj['param']} = {flip['value']:.5f}")
    head = f"{'measure':<30}{'unit':<9}{'step 1':>14}{'step 2':>14}{'difference':>14}"
    lines += [head, "-" * len(head)]
    steps = obj["steps"] + [{}] * (2 - len(obj["steps"]))
    for key, label, unit, fmt in _STEP_ROWS:
        a, b = steps[0].get(key), steps[1].get(key)
        d = None if a is None or b is None else b - a
        lines.append(f"{label:<30}{unit:<9}{_fmt(fmt, a):>14}{_fmt(fmt, b):>14}{_fmt(fmt, d):>14}")
    lines.append(f"{'two-step gait found':<39}{'yes' if obj['found'] else 'no':>14}")
    lines.append(f"{'stable':<39}{'yes' if obj['stable'] else 'no':>14}")
    mult = " ".join(f"{abs(complex(*m)):.3f}" for m in obj.get("multipliers") or []) or "-"
    lines.append(f"{'Floquet |multipliers| (2 steps)':<39}{mult:>{max(14, len(mult) + 2)}}")
    if obj["found"]:
        lines.append(f"asymmetry: step length {1e3 * (obj['step_length_m_diff'] or 0.0):.2f} mm, "
                     f"dKFS {obj['delta_kfs_deg_diff'] or 0.0:.2f} deg")
    return "\n".join(lines)


def _run_period_two(args: argparse.Namespace, params: WalkerParams, *, prog: str) -> int:
    """Solve the two-step gait (:func:`mjgait.gait.limp.solve_period_two`), print its table, write the JSON;
    exit 0 found, 1 not (the reason on one line on stderr)."""
    from mjgait.cli.common import say
    from mjgait.gait.limp import solve_period_two

    res = solve_period_two(params, args.period_field, engine=args.engine)
    obj = period_two_json(res, params, args.period_field, args.engine)
    print(format_period_two(obj), file=sys.stderr if args.json == "-" else sys.stdout)
    if args.json is not None:
        from mjgait.infra.outputs import write_json

        write_json(args.json, obj)
    if not obj["found"]:
        say(prog, f"no two-step gait: {obj['reason']}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.run"))
