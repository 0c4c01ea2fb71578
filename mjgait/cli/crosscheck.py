"""``mjgait crosscheck``: the whole-region cross-check of the analytic and MuJoCo engines.

    mjgait crosscheck --out DIR [--grids] [--workers N] [--only crouch pushoff hip]

Runs the crouch, push-off and hip sweeps (with ``--grids`` also ``pushoff_x_crouch`` and
``hip_x_crouch`` at every second row and column) with both engines into ``DIR/<study>_<engine>``
(resumed where a run is already there), compares them at every point both solved and writes
``DIR/agreement.md``, ``DIR/agreement.csv`` (the worst point of each measure; each branch's edge
by kind and located value) and ``DIR/points.csv`` (every compared point):
:func:`mjgait.studies.experiments.crosscheck.run_crosscheck`.
Exit 0 when every measure, one-step error and edge is within its limit, 1 otherwise, 2 bad input, 3 I/O failure,
4 an internal error, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys

from mjgait.cli.common import Parser, add_out, add_workers, check_outputs, default_workers, prog_name, run_command
from mjgait.studies.experiments.crosscheck import run_crosscheck
from mjgait.studies.experiments.crosscheck_steps import STEP_LIMIT

__all__ = ["main", "run_crosscheck"]


def _limits(lims: dict[str, float]) -> str:
    from mjgait.studies.experiments.crosscheck import UNITS

    return ", ".join(f"{v:g} {UNITS[k]}" for k, v in lims.items())


def _parser(prog: str | None) -> Parser:
    from mjgait.studies.experiments import crosscheck as cc

    ap = Parser(prog=prog_name("mjgait.cli.crosscheck", prog), description=(
        "Run the crouch, push-off and hip sweeps with both engines and compare them at every common point "
        "(ΔKFS, PKFS 0.05 deg; clearance 0.05 mm; speed 0.2 %; largest |Floquet multiplier| 0.02) and at each "
        f"branch's edge (the same kind, located values within {_limits(cc.LOCATED_LIMITS)}; an edge bisected "
        f"instead of located: within {_limits(cc.EDGE_LIMITS)}), and the MuJoCo step map at each analytic fixed "
        f"point (one-step error within {STEP_LIMIT:g} rad, rad/s; shown with the amplification 1/(1 - lambda)). "
        "Writes agreement.md/.csv and points.csv into --out."))
    add_out(ap, "output folder (the studies' runs are resumed from it)", required=True)
    ap.add_argument("--grids", action="store_true",
                    help="also pushoff_x_crouch and hip_x_crouch at every second row and column (long)")
    ap.add_argument("--only", nargs="*", choices=cc.SWEEPS, default=None, help="only these sweeps")
    add_workers(ap)
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    return ap


def _check(argv: list[str] | None, prog: str | None) -> argparse.Namespace:
    a = _parser(prog).parse_args(argv)
    check_outputs({}, {"--out": a.out})  # a file there is bad input (2), not an I/O failure
    return a


def _crosscheck(a: argparse.Namespace) -> int:
    res = run_crosscheck(a.out, studies=a.only if a.only else None, grids=a.grids,
                         workers=a.workers or default_workers(), progress=not a.no_progress)
    print(res["markdown"])
    ok = all(p["pass"] and p.get("step_pass", True) for p in res["points"]) and all(e["pass"] for e in res["edges"])
    return 0 if ok else 1


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 every measure and edge within its limit, 1 not, 2 bad input, 3 I/O failure,
    4 internal error, 130 interrupted."""
    return run_command(prog_name("mjgait.cli.crosscheck", prog), lambda: _check(argv, prog), _crosscheck,
                       interrupted="interrupted; rerun to resume")


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.crosscheck"))
