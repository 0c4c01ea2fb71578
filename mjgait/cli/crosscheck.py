"""``mjgait crosscheck``: the whole-region cross-check of the analytic and MuJoCo engines.

    mjgait crosscheck --out DIR [--grids] [--workers N] [--only crouch pushoff hip]

Runs the crouch, push-off and hip sweeps (with ``--grids`` also ``pushoff_x_crouch`` and
``hip_x_crouch`` at every second row and column) with both engines into ``DIR/<study>_<engine>``
(resumed where a run is already there), compares them at every point both solved
(:mod:`mjgait.studies.experiments.crosscheck`) and writes ``DIR/agreement.md``, ``DIR/agreement.csv`` (the
worst point of each measure, the range edges) and ``DIR/points.csv`` (every compared point).
Exit 0 when every measure and edge is within its limit, 1 otherwise, 2 bad input, 3 I/O failure.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

__all__ = ["main", "run_crosscheck"]


def run_crosscheck(out: str | Path, *, studies=None, grids: bool = False, workers: int = 1,
                   progress: bool = False) -> dict:
    """Run and compare; returns {"points", "edges", "markdown", "csv"} and writes the files."""
    from mjgait.infra.outputs import write_text
    from mjgait.studies.experiments import crosscheck as cc
    from mjgait.studies.machinery.catalog import find_study

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(studies or cc.SWEEPS) + (list(cc.GRIDS) if grids else [])
    points, edges = [], []
    for n in names:
        st = find_study(n)
        if st.kind == "grid":
            st = cc.thinned(st)
        res = cc.run_pair(st, out, workers=workers, progress=progress)
        (ra, ea), (rm, em) = res["analytic"], res["mujoco"]
        points += cc.compare_rows(ra, rm, st.name)
        edges += cc.compare_edges(ea, em, st.name)
        print(f"crosscheck: {st.name}: {sum(p['study'] == st.name for p in points)} common points", flush=True)
    md, text = cc.agreement_tables(points, edges)
    write_text(out / "agreement.md", md)
    write_text(out / "agreement.csv", text)
    write_text(out / "points.csv", cc.points_csv(points))
    return {"points": points, "edges": edges, "markdown": md, "csv": text}


def main(argv: list[str] | None = None) -> int:
    from mjgait.infra.outputs import EXIT_EPILOG
    from mjgait.studies.experiments import crosscheck as cc
    from mjgait.studies.machinery.executors import MAX_WORKERS
    from mjgait.studies.machinery.files import StudyError

    ap = argparse.ArgumentParser(prog="mjgait crosscheck", epilog=EXIT_EPILOG, description=(
        "Run the crouch, push-off and hip sweeps with both engines and compare them at every common point "
        "(ΔKFS, PKFS 0.05 deg; clearance 0.05 mm; speed 0.2 %; largest |Floquet multiplier| 0.02; range edges "
        "0.2 deg, 1 N s, 0.1 N m/rad). Writes agreement.md/.csv and points.csv into --out."))
    ap.add_argument("--out", required=True, help="output folder (the studies' runs are resumed from it)")
    ap.add_argument("--grids", action="store_true",
                    help="also pushoff_x_crouch and hip_x_crouch at every second row and column (long)")
    ap.add_argument("--only", nargs="*", choices=cc.SWEEPS, default=None, help="only these sweeps")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help=f"1..{MAX_WORKERS}")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    a = ap.parse_args(argv)
    if not 1 <= a.workers <= MAX_WORKERS:
        print(f"mjgait crosscheck: error: --workers must be in 1..{MAX_WORKERS}", file=sys.stderr)
        return 2
    try:
        res = run_crosscheck(a.out, studies=a.only if a.only else None, grids=a.grids, workers=a.workers,
                             progress=not a.no_progress)
    except StudyError as e:
        print(f"mjgait crosscheck: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"mjgait crosscheck: error: I/O failure: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("interrupted; rerun to resume", file=sys.stderr)
        return 130
    print(res["markdown"])
    ok = all(p["pass"] for p in res["points"]) and all(e["pass"] for e in res["edges"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
