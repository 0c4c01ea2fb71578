"""Whole-region cross-check of the two engines: the crouch, push-off and hip sweeps
(and optionally both grids at every second row and column) with the analytic and the MuJoCo
engine, compared at every point both solved to a periodic gait.

Limits (:data:`LIMITS`): ΔKFS and PKFS within 0.05°, clearance within 0.05 mm, speed within
0.2 %, the largest |Floquet multiplier| within 0.02.

Edges (one per sweep branch, from ``results.json``) are compared by kind and located value: each
engine's edge located by continuation carries its ``kind`` (fold, period doubling, Neimark–Sacker,
border); two kinds that differ fail, and two located values must agree within
:data:`LOCATED_LIMITS` (0.05° of crouch, 0.25 N s of push-off, 0.02 N m/rad of stiffness: located
to 1e-8 in each engine, the difference between the engines is that of the two models). Where an
engine's edge was bisected instead (no kind: the continuation did not locate it, or the study's
solver bisects), the values are compared with the bisection rule :data:`EDGE_LIMITS` (0.2°,
1 N s, 0.1 N m/rad: above each study's bisection tolerance, 0.1°, 0.5 N s, 0.05 N m/rad) and the
record says ``bisected``. A branch with an edge in one engine and none in the other fails.

:func:`compare_rows` and :func:`compare_edges` work on the rows and edges the studies write
(:func:`mjgait.studies.machinery.tables.read_results`, ``results.json``); :func:`agreement_tables`
makes the Markdown and CSV of the worst point per measure and of every edge.

Beside the fixed-point differences, :func:`run_crosscheck` judges the MuJoCo step map itself at each analytic
fixed point, with the amplification ``1/(1 − λ)`` that turns its error into the fixed-point difference
(:mod:`mjgait.studies.experiments.crosscheck_steps`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path
from typing import Any

from mjgait.engines.base import ENGINE_NAMES

__all__ = ["SWEEPS", "GRIDS", "LIMITS", "EDGE_LIMITS", "LOCATED_LIMITS", "edge_pair", "thinned", "run_pair",
           "compare_rows", "compare_edges", "agreement_tables", "points_csv", "run_crosscheck"]

SWEEPS = ("crouch", "pushoff", "hip")
GRIDS = ("pushoff_x_crouch", "hip_x_crouch")
PARAMS = ("crouch_deg", "pushoff_Ns", "hip_k_Nm_per_rad")

#: measure -> (limit, "abs" or "rel", unit)
LIMITS: dict[str, tuple[float, str, str]] = {
    "delta_kfs_deg": (0.05, "abs", "deg"),
    "peak_knee_flexion_deg": (0.05, "abs", "deg"),
    "foot_clearance_mm": (0.05, "abs", "mm"),
    "speed_m_s": (2e-3, "rel", "relative"),
    "floquet_max": (0.02, "abs", "-"),
}
#: the limits of a bisected edge (the old bracket rule): above each study's bisection tolerance
EDGE_LIMITS = {"crouch_deg": 0.2, "pushoff_Ns": 1.0, "hip_k_Nm_per_rad": 0.1}
#: the limits of two located edges of the same kind (the engines differ by 0.009°, 0.0006 N s, 0.007 N m/rad)
LOCATED_LIMITS = {"crouch_deg": 0.05, "pushoff_Ns": 0.25, "hip_k_Nm_per_rad": 0.02}
#: each parameter's unit in the tables
UNITS = {"crouch_deg": "deg", "pushoff_Ns": "N s", "hip_k_Nm_per_rad": "N m/rad"}
_PERIODIC = ("ok", "unstable")


def thinned(study):
    """The grid study at every second row and column (steps doubled, the same start values)."""
    ax = dataclasses.replace(study.axis, step=2 * study.axis.step)
    rows = dataclasses.replace(study.rows, step=2 * study.rows.step)
    return dataclasses.replace(study, axis=ax, rows=rows, name=f"{study.name}_every2")


def run_pair(study, out: Path, *, workers: int = 1, resume: bool = True, progress: bool = False
             ) -> dict[str, tuple[list[dict], list[dict]]]:
    """Run ``study`` with both engines into ``out/<name>_<engine>``; {engine: (rows, edges)}.
    A finished or interrupted run of the same study there is resumed, not repeated."""
    from mjgait.studies.experiments.paired import run_one

    return {eng: run_one(study, out, eng, workers=workers, resume=resume, progress=progress) for eng in ENGINE_NAMES}


def _num(r: dict, k: str) -> float:
    if k == "floquet_max":  # read_results gives a list "floquet_abs"; the raw CSV floquet_abs_1..3
        raw = r.get("floquet_abs")
        if not isinstance(raw, (list, tuple)):
            raw = [r.get(f"floquet_abs_{i}") for i in (1, 2, 3)]
        vals = [float(v) for v in raw if v not in (None, "") and not math.isnan(float(v))]
        return max(vals) if vals else math.nan
    v = r.get(k)
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _key(r: dict) -> tuple[float, ...]:
    return tuple(round(float(r[p]), 9) for p in PARAMS)


def compare_rows(rows_a: list[dict], rows_m: list[dict], study_name: str) -> list[dict[str, Any]]:
    """One record per point periodic in both engines (grid points and bisection points alike):
    the parameters, each measure's difference (MuJoCo − analytic; speed relative) and ``pass``."""
    by_m = {_key(r): r for r in rows_m if r.get("status") in _PERIODIC}
    out = []
    for ra in rows_a:
        if ra.get("status") not in _PERIODIC or _key(ra) not in by_m:
            continue
        rm = by_m[_key(ra)]
        rec: dict[str, Any] = {"study": study_name, **{p: float(ra[p]) for p in PARAMS},
                               "status_analytic": ra["status"], "status_mujoco": rm["status"]}
        ok = True
        for k, (lim, mode, _) in LIMITS.items():
            a, m = _num(ra, k), _num(rm, k)
            d = (m / a - 1.0) if mode == "rel" else (m - a)
            rec[f"{k}.analytic"], rec[f"{k}.mujoco"], rec[f"{k}.diff"] = a, m, d
            ok &= abs(d) <= lim
        rec["pass"] = bool(ok)
        out.append(rec)
    return out


def _edge_value(e: dict | None) -> float | None:
    if e is None:
        return None
    v = e.get("value", e.get("edge")) if e.get("kind") else e.get("edge")
    return None if v is None else float(v)


def _kind(e: dict | None) -> str:
    """``fold``, ``period_doubling``, ``neimark_sacker``, ``border``; ``bisected`` for an edge without a kind;
    ``none`` when the branch has no edge (stable to the end of the range, or no stable point)."""
    if e is None or _edge_value(e) is None:
        return "none"
    return str(e["kind"]) if e.get("kind") else "bisected"


def edge_pair(ea: dict | None, em: dict | None, param: str) -> dict[str, Any]:
    """One branch's edges in both engines compared: ``kind.analytic``/``kind.mujoco`` (:func:`_kind`), the
    ``constraint`` of each border, ``edge.analytic``/``edge.mujoco`` (the located or bisected value),
    ``diff`` (MuJoCo − analytic), ``basis`` (``located``: both located, kinds and :data:`LOCATED_LIMITS`;
    ``bisected``: either bisected, :data:`EDGE_LIMITS`; ``none``: neither has an edge), ``limit``, ``pass`` and
    ``why`` (the failure in words, empty when it passes)."""
    ka, km = _kind(ea), _kind(em)
    a, m = _edge_value(ea), _edge_value(em)
    d = None if a is None or m is None else m - a
    rec: dict[str, Any] = {"param": param, "kind.analytic": ka, "kind.mujoco": km,
                           "constraint.analytic": (ea or {}).get("constraint") or "",
                           "constraint.mujoco": (em or {}).get("constraint") or "",
                           "edge.analytic": a, "edge.mujoco": m, "diff": d}
    if ka == km == "none":
        return {**rec, "basis": "none", "limit": None, "pass": True, "why": ""}
    if "none" in (ka, km):
        who = "MuJoCo" if km == "none" else "analytic"
        return {**rec, "basis": "located" if "bisected" not in (ka, km) else "bisected",
                "limit": None, "pass": False, "why": f"no edge in the {who} engine"}
    basis = "bisected" if "bisected" in (ka, km) else "located"
    lim = (EDGE_LIMITS if basis == "bisected" else LOCATED_LIMITS)[param]
    why = ""
    if basis == "located" and ka != km:
        why = f"kinds differ: {ka} (analytic) vs {km} (MuJoCo)"
    elif abs(d) > lim:
        why = f"{'bisected' if basis == 'bisected' else 'located'} values differ by {d:+.4g} (limit {lim:g})"
    return {**rec, "basis": basis, "limit": lim, "pass": not why, "why": why}


def compare_edges(edges_a: list[dict], edges_m: list[dict], study_name: str, row_param: str | None = None
                  ) -> list[dict[str, Any]]:
    """The branches' edges of both engines (matched by branch; a branch of either engine is compared), each
    by :func:`edge_pair`, with ``study`` and ``branch``."""
    by_a = {e["branch"]: e for e in edges_a}
    by_m = {e["branch"]: e for e in edges_m}
    out = []
    for br in dict.fromkeys([*by_a, *by_m]):
        ea, em = by_a.get(br), by_m.get(br)
        out.append({"study": study_name, "branch": br, **edge_pair(ea, em, (ea or em)["param"])})
    return out


def _kind_text(e: dict, engine: str) -> str:
    """An edge's kind in the table: ``period doubling``, ``border (heel_impulse_tensile)``, ``bisected``, ``—``."""
    k = e[f"kind.{engine}"]
    if k == "none":
        return "—"
    c = e.get(f"constraint.{engine}") or ""
    return k.replace("_", " ") + (f" ({c})" if c else "")


def _pt(r: dict) -> str:
    return f"crouch {r['crouch_deg']:g}°, push-off {r['pushoff_Ns']:g} N s, k {r['hip_k_Nm_per_rad']:g} N m/rad"


def agreement_tables(points: list[dict], edges: list[dict]) -> tuple[str, str]:
    """(Markdown, CSV) of the agreement: per study and measure the number of common points, the
    worst |difference|, where, the limit and whether every point is within it; then the edges."""
    rows = []
    for st in dict.fromkeys(p["study"] for p in points):
        pts = [p for p in points if p["study"] == st]
        for k, (lim, _mode, unit) in LIMITS.items():
            valid = [p for p in pts if not math.isnan(p[f"{k}.diff"])]
            if not valid:
                continue
            w = max(valid, key=lambda p: abs(p[f"{k}.diff"]))
            n_bad = sum(abs(p[f"{k}.diff"]) > lim for p in valid)
            rows.append({"study": st, "measure": k, "n": len(valid), "worst_diff": w[f"{k}.diff"],
                         "limit": lim, "unit": unit, "worst_at": _pt(w), "analytic": w[f"{k}.analytic"],
                         "mujoco": w[f"{k}.mujoco"], "n_outside": n_bad, "pass": n_bad == 0})
    md = ["| study | measure | common points | worst MuJoCo − analytic | at | analytic | MuJoCo | limit | "
          "outside | within |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        wd = f"{100 * r['worst_diff']:+.3f} %" if r["unit"] == "relative" else f"{r['worst_diff']:+.4f} {r['unit']}"
        lim = f"{100 * r['limit']:g} %" if r["unit"] == "relative" else f"{r['limit']:g} {r['unit']}"
        md.append(f"| {r['study']} | `{r['measure']}` | {r['n']} | {wd} | {r['worst_at']} | {r['analytic']:.5g} | "
                  f"{r['mujoco']:.5g} | {lim} | {r['n_outside']} | {'yes' if r['pass'] else '**no**'} |")
    md += ["", "| study | branch | kind (analytic) | kind (MuJoCo) | analytic | MuJoCo | MuJoCo − analytic | "
           "limit | within |", "|---|---|---|---|---|---|---|---|---|"]

    def f(x: float | None, fmt: str = ".7g") -> str:
        return "—" if x is None else format(x, fmt)

    for e in edges:
        lim = "—" if e["limit"] is None else f"{e['limit']:g} {UNITS.get(e['param'], '')}".strip()
        ok = "yes" if e["pass"] else f"**no**: {e['why']}"
        md.append(f"| {e['study']} | {e['branch']} | {_kind_text(e, 'analytic')} | {_kind_text(e, 'mujoco')} | "
                  f"{f(e['edge.analytic'])} | {f(e['edge.mujoco'])} | {f(e['diff'], '+.4g')} | {lim} | {ok} |")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = ["study", "measure", "n", "worst_diff", "limit", "unit", "worst_at", "analytic", "mujoco", "n_outside",
            "pass"]
    w.writerow(cols)
    for r in rows:
        w.writerow([r[c] for c in cols])
    for e in edges:
        w.writerow([e["study"], f"edge {e['branch']}", 1, e["diff"], e["limit"], e["param"],
                    f"{e['kind.analytic']} vs {e['kind.mujoco']} ({e['basis']})", e["edge.analytic"],
                    e["edge.mujoco"], 0 if e["pass"] else 1, e["pass"]])
    return "\n".join(md) + "\n", buf.getvalue()


def points_csv(points: list[dict]) -> str:
    """Every compared point, one row each."""
    if not points:
        return ""
    cols = list(points[0])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for p in points:
        w.writerow([f"{p[c]:.9g}" if isinstance(p[c], float) else p[c] for c in cols])
    return buf.getvalue()


def run_crosscheck(out: str | Path, *, studies=None, grids: bool = False, workers: int = 1,
                   progress: bool = False) -> dict:
    """Run (:func:`run_pair`) and compare the sweeps ``studies`` (default :data:`SWEEPS`; with
    ``grids`` also :data:`GRIDS`, thinned) in ``out``, write ``agreement.md``, ``agreement.csv``
    and ``points.csv`` there (each point with its one-step error, amplification and ``verdict``:
    :func:`~mjgait.studies.experiments.crosscheck_steps.add_step_errors`); returns {"points", "edges",
    "markdown", "csv"}."""
    from mjgait.infra.outputs import write_text
    from mjgait.studies.experiments.crosscheck_steps import add_step_errors, step_error_table
    from mjgait.studies.machinery.catalog import find_study

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(studies or SWEEPS) + (list(GRIDS) if grids else [])
    points, edges = [], []
    sts = [find_study(n) for n in names]
    sts = [thinned(st) if st.kind == "grid" else st for st in sts]
    from mjgait.studies.experiments.paired import run_pairs

    for st, res in zip(sts, run_pairs(sts, out, workers=workers, progress=progress), strict=True):
        (ra, ea), (rm, em) = res["analytic"], res["mujoco"]
        pts = compare_rows(ra, rm, st.name)
        add_step_errors(pts, ra, rm, st)  # the MuJoCo step map at each analytic fixed point
        points += pts
        edges += compare_edges(ea, em, st.name)
        print(f"crosscheck: {st.name}: {sum(p['study'] == st.name for p in points)} common points", flush=True)
    md, text = agreement_tables(points, edges)
    md += "\n" + step_error_table(points)
    write_text(out / "agreement.md", md)
    write_text(out / "agreement.csv", text)
    write_text(out / "points.csv", points_csv(points))
    return {"points": points, "edges": edges, "markdown": md, "csv": text}
