"""Command line of the studies: run one study file (continuation sweep, grid or swing experiment).

    mjgait sweep STUDY [--engine analytic|mujoco] [--out DIR] [--workers N] [--dask ADDRESS] [--resume]

(also ``python -m mjgait.cli.sweep``). The machinery lives in :mod:`mjgait.studies`
(:mod:`~mjgait.studies.machinery.runner` the driver, :mod:`~mjgait.studies.machinery.branches` the
continuation, :mod:`~mjgait.studies.machinery.points` and :mod:`~mjgait.studies.machinery.targets` one
point, :mod:`~mjgait.studies.machinery.journal`, :mod:`~mjgait.studies.machinery.executors`,
:mod:`~mjgait.studies.machinery.tables`); ``run_study``, ``read_results`` and ``make_backend`` are
re-exported here for old callers.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from typing import Any

from mjgait.cli.common import (
    BadInput,
    Parser,
    add_engine,
    add_out,
    add_workers,
    check_outputs,
    default_workers,
    prog_name,
    run_command,
    say,
)
from mjgait.studies.machinery.catalog import find_study
from mjgait.studies.machinery.executors import InfrastructureError, make_backend
from mjgait.studies.machinery.figures import FIGURE_FORMATS
from mjgait.studies.machinery.points import DEFAULT_SOLVER
from mjgait.studies.machinery.runner import SweepOutcome, run_study
from mjgait.studies.machinery.tables import csv_columns, read_results
from mjgait.walker.results import Status

__all__ = ["SweepOutcome", "csv_columns", "main", "make_backend", "read_results", "run_study"]

_DASK_ADDRESS = re.compile(r"^(tcp|tls|ucx|ws|wss|inproc)://\S+$|^[A-Za-z0-9.\-\[\]:]+:\d+$")


def _parser(prog: str | None = None) -> argparse.ArgumentParser:
    ap = Parser(prog=prog_name("mjgait.cli.sweep", prog), description=(
        "Run one study file (sweeps/*.toml): continuation of periodic gaits from the nominal gait, "
        "range edges by bisection, results CSV + JSON. Resumable. Swing studies (kind 'swing') run in "
        "this process with the analytic model; --engine mujoco, --workers, --dask and --resume do not "
        "apply to them and are refused. Walk studies (kind 'walk') name their engines; --resume reuses "
        "a finished run of the same study."))
    ap.add_argument("study", help="a shipped study's name (see 'mjgait studies'), e.g. crouch, or a study file")
    add_engine(ap, default=None, help="simulation engine (default analytic)")
    add_out(ap, "output folder (default sweep_out/<study name>)")
    add_workers(ap)
    ap.add_argument("--dask", metavar="ADDRESS", default=None,
                    help="dask.distributed scheduler address, e.g. tcp://host:8786 (overrides --workers)")
    ap.add_argument("--resume", action="store_true", help="continue from the journal in --out")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the journal of an earlier run in --out (without it, such a folder is refused)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--solver", default=DEFAULT_SOLVER, help=argparse.SUPPRESS)
    ap.add_argument("--plot", action=argparse.BooleanOptionalAction, default=True,
                    help="write the study's figure(s) into --out (a sweep or grid; the default; --no-plot to skip)")
    ap.add_argument("--figure-format", choices=FIGURE_FORMATS, default="png",
                    help="format of the figures (default png)")
    return ap


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """CLI entry point. Exit codes: 0 done, 1 no stable start gait, 2 bad input, 3 infrastructure or I/O
    failure, 4 internal error, 130 interrupted."""
    name = prog_name("mjgait.cli.sweep", prog)
    return run_command(name, lambda: _check(argv, prog), lambda c: _sweep(*c, prog=name))


def _check(argv: list[str] | None, prog: str | None) -> tuple[argparse.Namespace, Any]:
    args = _parser(prog).parse_args(argv)
    if args.dask is not None and not _DASK_ADDRESS.match(args.dask):
        raise BadInput(f"--dask must be a scheduler address such as tcp://host:8786, got {args.dask!r}")
    check_outputs({}, {"--out": args.out})
    study = find_study(args.study)
    if study.kind == "swing":
        given = [o for o, v in (("--engine mujoco", args.engine == "mujoco"), ("--workers", args.workers),
                                ("--dask", args.dask), ("--resume", args.resume)) if v]
        if given:
            raise BadInput(f"{study.source}: a swing study runs here with the analytic model; "
                           f"{', '.join(given)} do not apply to it")
    if study.kind == "walk":  # walk studies name their engines in [walk]
        given = [o for o, v in (("--engine", args.engine), ("--dask", args.dask)) if v]
        if given:
            raise BadInput(f"{study.source}: a walk study names its engines in [walk] and runs on local "
                           f"workers; {', '.join(given)} do not apply to it")
    return args, study


def _sweep(args: argparse.Namespace, study: Any, *, prog: str) -> int:
    engine = args.engine or "analytic"
    workers = args.workers if args.workers is not None else default_workers()
    if study.kind == "swing":
        from mjgait.studies.experiments.swing import run_swing_study

        res = run_swing_study(study, engine=engine, out_dir=args.out)
        print(f"{study.name}: wrote {res['out_dir']}")
        return 0
    if study.kind == "walk":
        from mjgait.studies.experiments.walks import run_walk_study

        res = run_walk_study(study, out_dir=args.out, workers=workers, reuse=args.resume,
                             fmt=args.figure_format, progress=not args.no_progress)
        print(f"{study.name}: {len(res['rows'])} rows in {res['wall_s']:.1f} s -> {res['figure']}")
        print(f"  {json.dumps(res['summary'])[:400]}")
        return 0
    try:
        outcome = run_study(study, engine=engine, out_dir=args.out, workers=workers, dask=args.dask,
                            resume=args.resume, solver=args.solver, progress=not args.no_progress,
                            overwrite=args.overwrite)
    except InfrastructureError as e:
        raise InfrastructureError(f"{e}; the journal keeps every finished point: rerun with --resume") from None
    return _report(outcome, study, args, prog)


def _report(outcome: SweepOutcome, study: Any, args: argparse.Namespace, prog: str) -> int:
    """Print the outcome (skipped journal lines, an interruption, the counts, the edges, figures)."""
    if outcome.skipped_lines:
        lines = ", ".join(str(n) for n, _ in outcome.skipped_lines[:10])
        say(prog, f"warning: skipped {len(outcome.skipped_lines)} journal line(s) that are not point "
                  f"records (line {lines}{', ...' if len(outcome.skipped_lines) > 10 else ''}); those points were "
                  "solved again")
    if outcome.interrupted:
        print(f"interrupted: {len(outcome.records)} finished points are in "
              f"{outcome.out_dir / 'points.jsonl'}; "
              "rerun with --resume", file=sys.stderr)
        return 130
    by: dict[str, int] = {}
    for r in outcome.records:
        by[r["status"]] = by.get(r["status"], 0) + 1
    counts = ", ".join(f"{k} {v}" for k, v in sorted(by.items()))
    print(f"{study.name}: {len(outcome.records)} points ({counts}) "
          f"in {outcome.wall_s:.1f} s -> {outcome.csv_path}")
    for e in outcome.edges:
        if e.get("edge") is not None:
            print(f"  edge {e['branch']}: {e['param']} = {e['edge']:g} (first failed {e['first_failed']:g}: "
                  f"{e['reason']})")
    if args.plot and study.kind in ("sweep", "grid") and any(r["status"] == Status.OK for r in outcome.records):
        from mjgait.studies.machinery.figures import plot_study

        for p in plot_study(outcome.csv_path, study, out_dir=outcome.out_dir, fmt=args.figure_format):
            print(f"  figure {p}")
    start = [r for r in outcome.records if r["meta"]["branch"] == "start"]
    return 0 if start and start[0]["status"] == Status.OK else 1


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.sweep"))
