"""Command line: find the periodic gait at one parameter set and report its measures.

    python -m mjgait.cli.run [--engine mujoco|analytic] [--crouch DEG] [--pushoff NS]
                         [--hip-k NM_PER_RAD] [--json PATH|-] [--compare] [render options]

Exit codes: 0 a periodic gait was found; 1 none was found (the JSON then says
``periodic: false`` and the classified ``status``); 2 bad input (one line on
stderr, before any simulation); 3 an output could not be written (one line);
130 interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from typing import Any, Sequence

from mjgait._version import __version__
from mjgait.gait.record import gait_record, json_safe
from mjgait.infra.outputs import EXIT_EPILOG, probe_output, same_file, write_json
from mjgait.walker.params import GAIT_PARAMS, ParamError, WalkerParams
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, SECTION_NAMES

__all__ = ["main", "gait_json", "ENGINES", "DEFAULT_ENGINE"]

ENGINES = ("mujoco", "analytic")
DEFAULT_ENGINE = "mujoco"


class _BadInput(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (and exit 2) instead of usage + message."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _BadInput(message)


def _finite_float(name: str):
    def conv(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number, got {text!r}")
        return x

    return conv


#: (option, WalkerParams field, metavar, what it is): help and checks from the field's metadata
_GAIT_OPTIONS = (("--crouch", "crouch_deg", "DEG", "stance knee flexion (crouch) angle"),
                 ("--pushoff", "pushoff_Ns", "NS", "push-off impulse"),
                 ("--hip-k", "hip_k_Nm_per_rad", "NM_PER_RAD", "hip spring stiffness"))
_FIELDS = {f.name: f for f in dataclasses.fields(WalkerParams)}
_DEFAULTS = WalkerParams().to_dict()


def param_range_text(name: str, symbol: str = "x") -> str:
    """``"0 <= DEG < 60 deg"``: the allowed range of a WalkerParams field, from its metadata."""
    md = _FIELDS[name].metadata
    lo, hi, lo_open, hi_open = md["range"]
    unit = md.get("unit", "")
    text = f"{lo:g} {'<' if lo_open else '<='} {symbol} {'<' if hi_open else '<='} {hi:g}"
    return f"{text} {unit}".rstrip()


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m mjgait.cli.run", description=(
        "Find the periodic gait of the passive-knee walker and print its outcome measures."),
        epilog=EXIT_EPILOG)
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help=f"simulation engine (default {DEFAULT_ENGINE}); 'analytic' is the exact hybrid model; "
                        "not with --compare")
    for flag, name, metavar, what in _GAIT_OPTIONS:
        p.add_argument(flag, type=_finite_float(flag), default=_DEFAULTS[name], metavar=metavar,
                       help=f"{what}, {param_range_text(name, metavar)} (default {_DEFAULTS[name]:g})")
    p.add_argument("--json", metavar="PATH|-", default=None,
                   help="write the results as one JSON object to PATH, or to stdout with '-'")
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


def gait_json(gait) -> dict[str, Any]:
    """The results object of one gait: the outcome measures (README, "The model") plus engine, params,
    status, the fixed point by name (``fixed_point``: section coordinate -> value) and the
    package version...

    Built from :func:`mjgait.gait.record.gait_record` (the solver's own status, not
    reclassified; ``energy_J`` nested; ``fixed_point`` the last Newton iterate even
    when it did not converge).
    """
    rec = gait_record(gait, classify=False)
    out: dict[str, Any] = {k: rec[k] for k in MEASURE_KEYS}
    out["energy_J"] = {k: rec[f"energy_J.{k}"] for k in ENERGY_KEYS}
    out["floquet_abs"] = rec["floquet_abs"]
    out.update({
        "engine": gait.engine,
        "params": {k: getattr(gait.params, k) for k in GAIT_PARAMS},
        "periodic": rec["periodic"],
        "stable": rec["stable"],
        "status": rec["status"],
        "reason": rec["reason"],
        "fixed_point": None if gait.fixed_point is None else dict(zip(SECTION_NAMES, gait.fixed_point, strict=True)),
        "residual": gait.residual,
        "knee_locked_by_impact": rec["knee_locked_by_impact"],
        "pushoff_direction_deg": rec["pushoff_direction_deg"],
        "solve_time_s": gait.solve_time_s,
        "mjgait_version": __version__,
    })
    return json_safe(out)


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


def _difference(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k in MEASURE_KEYS:
        out[k] = None if a.get(k) is None or b.get(k) is None else b[k] - a[k]
    out["energy_J"] = {k: (None if a["energy_J"].get(k) is None or b["energy_J"].get(k) is None
                           else b["energy_J"][k] - a["energy_J"][k]) for k in ENERGY_KEYS}
    return out


def _error(code: int, msg: str) -> int:
    print(f"mjgait.cli.run: error: {msg}", file=sys.stderr)
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Exit codes: 0 periodic gait(s) found, 1 none, 2 bad input, 3 I/O failure, 130 interrupted."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.compare and args.engine is not None:
            raise _BadInput("--compare runs both engines: drop --engine")
        args.engine = args.engine or DEFAULT_ENGINE
        params = WalkerParams(crouch_deg=args.crouch, pushoff_Ns=args.pushoff, hip_k_Nm_per_rad=args.hip_k)
        if args.json is not None:
            msg = probe_output(args.json, "--json")
            if msg:
                raise _BadInput(msg)
        for opt in ("render", "stick", "plot", "export"):
            if same_file(args.json, getattr(args, opt, None)):
                raise _BadInput(f"--json and --{opt} name the same file {args.json!r}")
        validate = getattr(sys.modules.get("mjgait.cli.render_options"), "validate_render_args", None)
        if validate is not None:
            msg = validate(args)
            if msg:
                raise _BadInput(msg)
    except (_BadInput, ParamError) as e:
        return _error(2, str(e))
    try:
        return _run(args, params)
    except OSError as e:
        return _error(3, f"cannot write output: {e}")
    except KeyboardInterrupt:
        return _error(130, "interrupted")


def _run(args: argparse.Namespace, params: WalkerParams) -> int:
    from mjgait.gait.continuation import find_gait

    engines = ("analytic", "mujoco") if args.compare else (args.engine,)
    gaits = {name: find_gait(params, engine=name) for name in engines}
    ghost = None
    if getattr(args, "ghost", False):  # the analytic gait drawn beside the MuJoCo one
        ghost = gaits.get("analytic") or find_gait(params, engine="analytic")
    results = {name: gait_json(g) for name, g in gaits.items()}
    table_out = sys.stderr if args.json == "-" else sys.stdout
    print(format_table(results), file=table_out)
    if args.json is not None:
        payload = dict(results, difference=json_safe(_difference(results["analytic"], results["mujoco"]))) \
            if args.compare else results[engines[0]]
        write_json(args.json, payload)
    handle = getattr(sys.modules.get("mjgait.cli.render_options"), "handle_render_args", None)
    main_gait = gaits[engines[-1]] if not args.compare else gaits["mujoco"]
    if handle is not None and main_gait.periodic:
        handle(args, main_gait, compare_gait=gaits.get("analytic") if args.compare else None,
               ghost_gait=ghost if ghost is not None and ghost.periodic else None)
    return 0 if all(g.periodic for g in gaits.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
