"""``mjgait paper``: run every study of the paper and write a Markdown report with its figures.

    mjgait paper --out DIR [--engine analytic|mujoco] [--workers N] [--only NAME ...]

The report itself is built by :func:`mjgait.studies.report.paper.run_paper`.
"""

from __future__ import annotations

import argparse
import os
import sys

from mjgait.studies.machinery.files import StudyError
from mjgait.studies.report.paper import run_paper

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """CLI entry point. Exit codes: 0 done, 2 bad input, 3 infrastructure or I/O failure, 130 interrupted."""
    from mjgait.infra.outputs import EXIT_EPILOG
    from mjgait.studies.machinery.executors import MAX_WORKERS, InfrastructureError

    ap = argparse.ArgumentParser(prog="python -m mjgait.cli.paper", epilog=EXIT_EPILOG, description=(
        "Run every study of the paper (sweeps/*.toml) and write a Markdown report with PNG figures."))
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--engine", choices=("analytic", "mujoco"), default="analytic",
                    help="engine for the periodic gaits (default analytic)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help=f"worker processes, 1..{MAX_WORKERS}")
    ap.add_argument("--only", nargs="*", default=None, metavar="STUDY", help="run only these studies (names)")
    ap.add_argument("--resume", action="store_true", help="continue interrupted studies from their journals")
    ap.add_argument("--overwrite", action="store_true", help="replace the journals of an earlier run in --out")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--no-beyond", action="store_true",
                    help="skip the walk studies and the report's 'Beyond the paper' section")
    args = ap.parse_args(argv)
    if not 1 <= args.workers <= MAX_WORKERS:
        print(f"mjgait.cli.paper: error: --workers must be in 1..{MAX_WORKERS}", file=sys.stderr)
        return 2
    try:
        rep = run_paper(args.out, engine=args.engine, workers=args.workers, only=args.only,
                        resume=args.resume, progress=not args.no_progress, overwrite=args.overwrite,
                        beyond=not args.no_beyond)
    except StudyError as e:
        print(f"mjgait.cli.paper: error: {e}", file=sys.stderr)
        return 2
    except InfrastructureError as e:
        print(f"mjgait.cli.paper: error: infrastructure failure: {e}; rerun with --resume", file=sys.stderr)
        return 3
    except OSError as e:
        print(f"mjgait.cli.paper: error: I/O failure: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("interrupted; rerun with --resume", file=sys.stderr)
        return 130
    print(f"wrote {rep}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
