"""The report's section "Where and why stable walking ends": each located edge of the sweeps, its kind, value,
critical Floquet multiplier and meaning; the grids' boundaries; the two-step gait past a period doubling."""

from __future__ import annotations

from typing import Any

from mjgait.studies.machinery.figures import EDGE_LABELS

__all__ = ["edges_section"]


def _num(x: Any, nd: int = 5) -> str:
    return "-" if x is None else f"{float(x):.{nd}f}"


def limp_jobs(name: str, study: Any, edges: list[dict[str, Any]], engine: str) -> list[tuple[str, Any, dict, str]]:
    """The two-step gaits the section describes for one study: ``(name, study, edge, engine)`` per period
    doubling of a sweep (not a grid, not a held-target study) whose gait is known; :func:`limp_lines` of each
    can run in a worker process while other studies are still running."""
    if study.kind == "grid" or study.targets is not None:
        return []
    return [(name, study, e, engine) for e in edges if e.get("kind") == "period_doubling" and e.get("fixed_point")]


def limp_key(name: str, edge: dict[str, Any]) -> tuple[str, str]:
    """The key of one two-step gait's lines: the study and the branch of its period doubling."""
    return name, str(edge.get("branch"))


def limp_lines(job: tuple[str, Any, dict, str]) -> list[str]:
    """The lines of one job of :func:`limp_jobs` (a picklable function of one argument, for the worker pool)."""
    _, study, edge, engine = job
    return _limp_lines(study, edge, engine)


def _limp_lines(study: Any, edge: dict[str, Any], engine: str) -> list[str]:
    """The two-step gait past a period doubling of a sweep (found by branch switching)."""
    import numpy as np

    from mjgait.gait.bifurcation import Edge
    from mjgait.gait.edges import EdgeRecord
    from mjgait.gait.limp import period_two
    from mjgait.walker.params import WalkerParams

    p = WalkerParams(**{**study.base, edge["param"]: edge["value"]})
    flip = EdgeRecord(Edge("period_doubling", edge["value"], edge["multiplier"], "", np.asarray(edge["fixed_point"]),
                           edge["tol"]), edge["param"], edge["branch"], engine)
    try:
        limp = period_two(p, flip, engine=engine, samples=3, max_points=80)
    except ValueError as e:
        return [f"Past the period doubling at {edge['param']} = {edge['value']:.5f}: no two-step gait ({e}).", ""]
    if not limp.found:
        return [f"Past the period doubling at {edge['param']} = {edge['value']:.5f}: no two-step gait found "
                f"({limp.reason}).", ""]
    rng = limp.stable_range
    row = limp.rows[-1]
    steps = row["steps"]
    out = [f"Past the period doubling at {edge['param']} = {edge['value']:.5f} a two-step gait (a limp) branches "
           f"off on the {'upper' if limp.side > 0 else 'lower'} side; "
           + (f"it is stable from {rng[0]:.4f} to {rng[1]:.4f} (at its branch points), " if rng else "it is unstable, ")
           + f"its branch ends: {limp.end}."]
    if len(steps) == 2:
        a, b = steps
        out.append(f"At {row['p']:.4f} its steps are {a['step_length_m']:.4f} and {b['step_length_m']:.4f} m long "
                   f"with ΔKFS {a['delta_kfs_deg']:.2f} and {b['delta_kfs_deg']:.2f} deg.")
    nxt = [e for e in limp.edges if e.kind != "border"]
    if nxt:
        out.append(f"The two-step gait itself ends in a {nxt[0].kind.replace('_', ' ')} at {nxt[0].value:.5f}.")
    return out + [""]


def edges_section(names: list[str], studies: dict[str, Any], results: dict[str, dict[str, Any]], *,
                  engine: str = "analytic", limp: bool = True,
                  limps: dict[tuple[str, str], list[str]] | None = None) -> list[str]:
    """Markdown lines: one row per located edge of the one-parameter sweeps, a line per grid, and the two-step
    gait past each period doubling of a sweep (``limp``; ``limps``: lines already made by :func:`limp_lines`,
    by :func:`limp_key`, the others are made here)."""
    L = ["## Where and why stable walking ends", "",
         "Each edge is located by continuation of the periodic gait and classified: LP a fold (a stable and an "
         "unstable gait merge and vanish, a Floquet multiplier at +1), PD a period doubling (a multiplier at "
         "-1), NS a Neimark-Sacker (a complex pair on the unit circle), B a border of the hybrid model.", "",
         "| study | branch | kind | value | critical multiplier | constraint | what it means |",
         "|---|---|---|---|---|---|---|"]
    limp_out: list[str] = []
    grids: list[str] = []
    for n in names:
        st, edges = studies[n], results[n].get("edges", [])
        if st.kind == "grid":
            found = [e for e in edges if e.get("edge") is not None and e.get("param") == st.axis.param]
            kinds: dict[str, int] = {}
            for e in found:
                kinds[e.get("kind") or "bisected"] = kinds.get(e.get("kind") or "bisected", 0) + 1
            text = ", ".join(f"{c} {k.replace('_', ' ')}" for k, c in sorted(kinds.items()))
            grids.append(f"- {n}: the stable region's edge in `{st.axis.param}` at {len(found)} row values: "
                         f"{text or 'none'} (`{n}/boundary.csv`, drawn on the figure).")
            continue
        for e in edges:
            if not e.get("kind"):
                continue
            L.append(f"| {n} | {e['branch']} | {EDGE_LABELS.get(e['kind'], '?')} ({e['kind'].replace('_', ' ')}) | "
                     f"`{e['param']}` = {_num(e['value'])} | {_num(e.get('multiplier'), 6)} | "
                     f"{e.get('constraint') or '-'} | {e.get('meaning', '')} |")
    if limp:
        for n in names:
            for job in limp_jobs(n, studies[n], results[n].get("edges", []), engine):
                made = (limps or {}).get(limp_key(n, job[2]))
                limp_out += made if made is not None else limp_lines(job)
    L.append("")
    if grids:
        L += ["The grids' boundaries (each row branch's located edge):", "", *grids, ""]
    return L + limp_out
