"""Command line of the studies: run one study file (continuation sweep, grid or swing experiment).

    python -m mjgait.sweep sweeps/crouch.toml [--engine analytic|mujoco] [--out DIR]
                           [--workers N] [--dask ADDRESS] [--resume]

The machinery lives in :mod:`mjgait.studies` (:mod:`~mjgait.studies.runner` the
driver, :mod:`~mjgait.studies.branches` the continuation, :mod:`~mjgait.studies.points`
and :mod:`~mjgait.studies.targets` one point, :mod:`~mjgait.studies.journal`,
:mod:`~mjgait.studies.executors`, :mod:`~mjgait.studies.tables`); ``run_study``,
``read_results`` and ``make_backend`` are re-exported here for old callers.
"""

from __future__ import annotations

import argparse
import os
import sys

from mjgait.studies.executors import make_backend
from mjgait.studies.files import StudyError, load_study
from mjgait.studies.points import DEFAULT_SOLVER
from mjgait.studies.runner import SweepOutcome, run_study
from mjgait.studies.tables import csv_columns, read_results
from mjgait.walker.results import Status

__all__ = ["SweepOutcome", "csv_columns", "main", "make_backend", "read_results", "run_study"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mjgait.sweep", description=(
        "Run one study file (sweeps/*.toml): continuation of periodic gaits from the nominal gait, "
        "range edges by bisection, results CSV + JSON. Resumable."))
    ap.add_argument("study", help="study file, e.g. sweeps/crouch.toml")
    ap.add_argument("--engine", choices=("analytic", "mujoco"), default="analytic",
                    help="simulation engine (default analytic)")
    ap.add_argument("--out", default=None, help="output folder (default sweep_out/<study name>)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help="local worker processes, >= 1 (1: run in this process; default: min(2, cores))")
    ap.add_argument("--dask", metavar="ADDRESS", default=None,
                    help="dask.distributed scheduler address, e.g. tcp://host:8786 (overrides --workers)")
    ap.add_argument("--resume", action="store_true", help="continue from the journal in --out")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--solver", default=DEFAULT_SOLVER, help=argparse.SUPPRESS)
    ap.add_argument("--plot", action="store_true", help="also write the study's figure(s) into --out")
    return ap


def main(argv: list[str] | None = None) -> int:
    """CLI entry point. Exit codes: 0 done, 1 no stable start gait, 2 bad input, 130 interrupted."""
    args = _parser().parse_args(argv)
    if args.workers < 1:
        print("error: --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        study = load_study(args.study)
        if study.kind == "swing":
            from mjgait.studies.swing import run_swing_study

            res = run_swing_study(study, engine=args.engine, out_dir=args.out)
            print(f"{study.name}: wrote {res['out_dir']}")
            return 0
        outcome = run_study(study, engine=args.engine, out_dir=args.out, workers=args.workers, dask=args.dask,
                            resume=args.resume, solver=args.solver, progress=not args.no_progress)
    except StudyError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if outcome.interrupted:
        print(f"interrupted: {len(outcome.records)} finished points are in "
              f"{outcome.out_dir / 'points.jsonl'}; "
              "rerun with --resume", file=sys.stderr)
        return 130
    by = {}
    for r in outcome.records:
        by[r["status"]] = by.get(r["status"], 0) + 1
    counts = ", ".join(f"{k} {v}" for k, v in sorted(by.items()))
    print(f"{study.name}: {len(outcome.records)} points ({counts}) "
          f"in {outcome.wall_s:.1f} s -> {outcome.csv_path}")
    for e in outcome.edges:
        if e.get("edge") is not None:
            print(f"  edge {e['branch']}: {e['param']} = {e['edge']:g} (first failed {e['first_failed']:g}: "
                  f"{e['reason']})")
    if args.plot:
        from mjgait.studies.figures import plot_study

        for p in plot_study(outcome.csv_path, study, out_dir=outcome.out_dir):
            print(f"  figure {p}")
    start = [r for r in outcome.records if r["meta"]["branch"] == "start"]
    return 0 if start and start[0]["status"] == Status.OK else 1


if __name__ == "__main__":
    sys.exit(main())
