"""``mjgait paper``: run every study of the paper and write a Markdown report with its figures.

    mjgait paper --out DIR [--engine analytic|mujoco] [--workers N] [--only NAME ...]

The report itself is built by :func:`mjgait.studies.report.paper.run_paper`.
"""

from __future__ import annotations

import argparse
import sys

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
)

__all__ = ["main"]


def _parser(prog: str | None) -> Parser:
    ap = Parser(prog=prog_name("mjgait.cli.paper", prog), description=(
        "Run every study of the paper (sweeps/*.toml) and write a Markdown report with PNG figures."))
    add_out(ap, "output folder", required=True)
    add_engine(ap, default="analytic", help="engine for the periodic gaits (default analytic)")
    add_workers(ap)
    ap.add_argument("--only", nargs="*", default=None, metavar="STUDY", help="run only these studies (names)")
    ap.add_argument("--resume", action="store_true", help="continue interrupted studies from their journals")
    ap.add_argument("--overwrite", action="store_true", help="replace the journals of an earlier run in --out")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--no-beyond", action="store_true",
                    help="skip the walk studies and the report's 'Beyond the paper' section")
    ap.add_argument("--classic", action="store_true",
                    help="also the classic passive walkers' slope studies (simplest, compass) and the report's "
                         "'Classic walkers' section (both engines; minutes)")
    return ap


def _check(argv: list[str] | None, prog: str | None) -> argparse.Namespace:
    args = _parser(prog).parse_args(argv)
    if args.only is not None and not args.only:
        raise BadInput("--only needs at least one study name (see 'mjgait studies')")
    check_outputs({}, {"--out": args.out})
    return args


def _paper(args: argparse.Namespace) -> int:
    from mjgait.studies.machinery.executors import InfrastructureError
    from mjgait.studies.report.paper import run_paper

    try:
        rep = run_paper(args.out, engine=args.engine, workers=args.workers or default_workers(), only=args.only,
                        resume=args.resume, progress=not args.no_progress, overwrite=args.overwrite,
                        beyond=not args.no_beyond, classic=args.classic)
    except InfrastructureError as e:
        raise InfrastructureError(f"{e}; rerun with --resume") from None
    print(f"wrote {rep}")
    return 0


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """CLI entry point. Exit codes: 0 done, 2 bad input, 3 infrastructure or I/O failure, 4 internal error,
    130 interrupted."""
    return run_command(prog_name("mjgait.cli.paper", prog), lambda: _check(argv, prog), _paper,
                       interrupted="interrupted; rerun with --resume")


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.paper"))
