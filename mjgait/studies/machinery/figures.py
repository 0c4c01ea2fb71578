"""Figures of the studies in the paper's layout (matplotlib, Agg; no pyplot state).

* :func:`plot_single_sweep`: Figs 4, 6, 8, three panels: (a) ΔKFS and foot
  clearance, (b) speed, step frequency and step length, (c) the energy split;
* :func:`plot_knee_families`: Fig 5, knee angle over the gait cycle for
  increasing crouch, push-off and hip stiffness;
* :func:`plot_contours`: Figs 7, 9, contour maps of ΔKFS and clearance over a
  2-D grid, the region without a stable periodic gait drawn as such.

Inputs are rows as read by :func:`mjgait.studies.machinery.tables.read_results` (dicts keyed by
the CSV columns). Only points with ``status == "ok"`` are plotted as gaits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mjgait.infra.outputs import save_figure
from mjgait.walker.results import Status

__all__ = ["LABELS", "new_figure", "plot_single_sweep", "plot_knee_families", "plot_contours", "plot_study",
           "contour_levels", "FIGURE_FORMATS"]

#: figure formats (by file suffix) that matplotlib writes here
FIGURE_FORMATS = ("png", "svg", "pdf")

#: axis labels with units, by parameter or measure key
LABELS = {
    "crouch_deg": "crouch angle (deg)",
    "pushoff_Ns": "push-off impulse (N s)",
    "hip_k_Nm_per_rad": "hip spring stiffness (N m/rad)",
    "slope_deg": "slope, downhill (deg)",
    "delta_kfs_deg": "ΔKFS (deg)",
    "foot_clearance_mm": "foot clearance (mm)",
    "speed_m_s": "speed (m/s)",
    "step_frequency_steps_s": "step frequency (steps/s)",
    "step_length_m": "step length (m)",
}


def new_figure(w: float, h: float) -> Any:
    """A matplotlib Figure of ``w`` x ``h`` inches at 110 dpi, constrained layout (no pyplot state):
    every study figure's canvas; :func:`mjgait.infra.outputs.save_figure` writes it."""
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), dpi=110, layout="constrained")


def _ok_sorted(rows: Sequence[dict[str, Any]], param: str) -> list[dict[str, Any]]:
    ok = [r for r in rows if r.get("status") == "ok"]
    return sorted(ok, key=lambda r: r[param])


def _col(rows: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([float(r.get(key, math.nan)) for r in rows])


#: the labels continuation tools give each kind of edge (AUTO, MatCont): limit point, period doubling,
#: Neimark-Sacker; "B" for a border of the hybrid model; "?" for a bisected edge of unknown kind
EDGE_LABELS = {"fold": "LP", "period_doubling": "PD", "neimark_sacker": "NS", "border": "B"}


def _edge_marks(edges: Sequence[Any]) -> list[tuple[float, str]]:
    """(value, label) of each edge: a results.json edge record, or a bare value (a bisected edge)."""
    out = []
    for e in edges:
        if isinstance(e, dict):
            if e.get("edge") is not None:
                out.append((float(e["edge"]), EDGE_LABELS.get(e.get("kind", ""), "?")))
        else:
            out.append((float(e), "?"))
    return out


def _draw_edge_marks(a: Any, marks: Sequence[tuple[float, str]]) -> None:
    """Each edge of :func:`_edge_marks` as a dashed vertical line labelled at the top of the axes ``a``."""
    for value, label in marks:
        a.axvline(value, color="0.5", lw=0.8, ls="--")
        a.annotate(label, (value, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -10),
                   textcoords="offset points", fontsize=7, color="0.3")


def plot_single_sweep(rows: Sequence[dict[str, Any]], param: str, out_path: str | Path, *, title: str = "",
                      edges: Sequence[Any] = ()) -> Path:
    """Figs 4/6/8 from one sweep's rows: stable gaits solid, unstable ones (where the sweep solved them, past a
    period doubling) dashed; ``edges`` (results.json edge records, or values in units of ``param``) drawn as
    dashed lines labelled by kind (LP fold, PD period doubling, NS Neimark-Sacker, B border)."""
    ok = _ok_sorted(rows, param)
    x = _col(ok, param)
    fig = new_figure(12.0, 3.6)
    axs = fig.subplots(1, 3)
    a = axs[0]
    a.plot(x, _col(ok, "delta_kfs_deg"), "k-", marker=".", label="ΔKFS")
    un = sorted((r for r in rows if r.get("status") == Status.UNSTABLE), key=lambda r: r[param])
    if un:
        a.plot(_col(un, param), _col(un, "delta_kfs_deg"), "k--", marker="x", ms=3, lw=0.8, label="ΔKFS, unstable")
    a.set_ylabel(LABELS["delta_kfs_deg"])
    b = a.twinx()
    b.plot(x, _col(ok, "foot_clearance_mm"), color="tab:blue", ls="--", marker=".", label="clearance")
    b.axhline(0.0, color="tab:blue", lw=0.6, ls=":")
    b.set_ylabel(LABELS["foot_clearance_mm"], color="tab:blue")
    a.legend(handles=a.get_lines() + b.get_lines()[:1], loc="best", fontsize=8)
    a.set_title("(a) knee flexion in swing and clearance", fontsize=9)
    a = axs[1]
    for k, st in (("speed_m_s", "k-"), ("step_frequency_steps_s", "b--"), ("step_length_m", "r-.")):
        a.plot(x, _col(ok, k), st, label=LABELS[k])
    a.legend(fontsize=8)
    a.set_title("(b) speed, step frequency, step length", fontsize=9)
    a = axs[2]
    for k, st, lab in (("energy_J.pushoff", "k-", "push-off total"),
                       ("energy_J.pushoff_swing_leg", "b--", "push-off to swing leg"),
                       ("energy_J.pushoff_body", "b:", "push-off to rest of body"),
                       ("energy_J.heel_strike_loss", "r--", "heel-strike loss"),
                       ("energy_J.knee_strike_loss", "r:", "knee-strike loss")):
        a.plot(x, _col(ok, k), st, label=lab)
    a.set_ylabel("energy per step (J)")
    a.legend(fontsize=7)
    a.set_title("(c) energy", fontsize=9)
    marks = _edge_marks(edges)
    for a in axs:
        a.set_xlabel(LABELS.get(param, param))
        _draw_edge_marks(a, marks)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, out_path)


def plot_slope_bifurcation(rows: Sequence[dict[str, Any]], param: str, out_path: str | Path, *, title: str = "",
                           edges: Sequence[Any] = ()) -> Path:
    """The bifurcation diagram of a slope sweep, as the classic walkers' papers draw it: the stance angle at
    heel strike (the section's stance shank angle, rad) and the step period (s) against the slope, stable
    gaits solid, unstable ones dashed, the located edges marked by kind."""
    ok = _ok_sorted(rows, param)
    un = sorted((r for r in rows if r.get("status") == Status.UNSTABLE), key=lambda r: r[param])
    fig = new_figure(8.0, 3.4)
    axs = fig.subplots(1, 2)
    for a, key, label in ((axs[0], "fixed_point.shank_st_rad", "stance angle at heel strike (rad)"),
                          (axs[1], "step_period_s", "step period (s)")):
        for part, style, name in ((ok, "k-", "stable"), (un, "k--", "unstable")):
            if not part:
                continue
            y = (1.0 / _col(part, "step_frequency_steps_s") if key == "step_period_s" else _col(part, key))
            a.plot(_col(part, param), y, style, marker="." if part is ok else "x", ms=3, label=name)
        a.set_ylabel(label)
        a.set_xlabel(LABELS.get(param, param))
        a.legend(fontsize=8)
        _draw_edge_marks(a, _edge_marks(edges))
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, out_path)


def plot_knee_families(families: Sequence[tuple[str, Sequence[tuple[str, np.ndarray, np.ndarray]]]],
                       out_path: str | Path, *, title: str = "") -> Path:
    """Fig 5: one panel per family ``(panel title, [(label, pct (n,), knee_deg (n,)), ...])``."""
    fig = new_figure(4.0 * max(1, len(families)), 3.6)
    axs = np.atleast_1d(fig.subplots(1, max(1, len(families))))
    for a, (ptitle, curves) in zip(axs, families, strict=False):
        n = max(1, len(curves))
        for i, (lab, pct, knee) in enumerate(curves):
            a.plot(pct, knee, color=(0.15 + 0.7 * i / max(1, n - 1), 0.2, 0.8 - 0.6 * i / max(1, n - 1)),
                   label=lab)
        a.axvline(50.0, color="0.6", lw=0.6, ls=":")
        a.set_xlabel("gait cycle (%)")
        a.set_ylabel("knee flexion (deg)")
        a.set_xlim(0, 100)
        a.set_title(ptitle, fontsize=9)
        a.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, out_path)


def grid_arrays(rows: Sequence[dict[str, Any]], row_param: str, axis_param: str, key: str
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x (nx,), y (ny,), Z (ny, nx) with NaN where no stable gait, ok mask (ny, nx)) of the grid points."""
    grid = [r for r in rows if r.get("role", "grid") == "grid"]
    xs = np.array(sorted({float(r[axis_param]) for r in grid}))
    ys = np.array(sorted({float(r[row_param]) for r in grid}))
    Z = np.full((len(ys), len(xs)), np.nan)
    ok = np.zeros(Z.shape, dtype=bool)
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    for r in grid:
        i, j = iy[float(r[row_param])], ix[float(r[axis_param])]
        if r.get("status") == "ok":
            ok[i, j] = True
            Z[i, j] = float(r[key])
    return xs, ys, Z, ok


def contour_levels(values: np.ndarray, *, symmetric: bool = False, n: int = 14) -> np.ndarray:
    """About ``n`` contour levels at round values (multiples of 1, 2, 2.5 or 5 times a power of
    ten) covering ``values``; ``symmetric``: centred on 0 (for signed quantities such as clearance)."""
    from matplotlib.ticker import MaxNLocator

    lo, hi = float(np.min(values)), float(np.max(values))
    if symmetric:
        m = max(abs(lo), abs(hi)) or 1.0
        lo, hi = -m, m
    if hi - lo < 1e-12:
        lo, hi = lo - 0.5, hi + 0.5
    levels = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    # keep only what is needed to cover [lo, hi]
    first = max(0, int(np.searchsorted(levels, lo, side="right")) - 1)
    last = min(len(levels), int(np.searchsorted(levels, hi, side="left")) + 1)
    return levels[first:last]


def _boundary(a: Any, edges: Sequence[dict[str, Any]], row_param: str) -> None:
    """The stable region's boundary over a grid map: each row branch's located edge, joined per direction,
    marked by kind."""
    for sign, ls in (("+", "-"), ("-", "--")):
        pts = sorted((float(e[row_param]), float(e["edge"]), e.get("kind", "")) for e in edges
                     if e.get("branch", "").endswith(sign) and e.get("edge") is not None and row_param in e
                     and e.get("param") != row_param)
        if not pts:
            continue
        ys, xs, kinds = zip(*pts, strict=True)
        a.plot(xs, ys, color="k", ls=ls, lw=1.2)
        for kind, mk in (("fold", "o"), ("period_doubling", "s"), ("neimark_sacker", "D"), ("border", "^")):
            sel = [(x, y) for x, y, k in pts if k == kind]
            if sel:
                a.plot(*zip(*sel, strict=True), ls="none", marker=mk, ms=3, color="k",
                       label=f"{EDGE_LABELS[kind]} ({kind.replace('_', ' ')})")


def plot_contours(rows: Sequence[dict[str, Any]], row_param: str, axis_param: str, out_path: str | Path, *,
                  title: str = "", edges: Sequence[dict[str, Any]] = ()) -> Path:
    """Figs 7/9: filled contours of ΔKFS and clearance; no-stable-gait cells hatched grey; the located edges
    of the row branches (``edges``: results.json edge records) drawn as the boundary of the stable region."""
    fig = new_figure(10.0, 4.0)
    axs = fig.subplots(1, 2)
    for a, key, cmap, ptitle in ((axs[0], "delta_kfs_deg", "viridis", "(a) ΔKFS (deg)"),
                                 (axs[1], "foot_clearance_mm", "coolwarm_r", "(b) foot clearance (mm)")):
        xs, ys, Z, ok = grid_arrays(rows, row_param, axis_param, key)
        if len(xs) < 2 or len(ys) < 2:
            a.text(0.5, 0.5, "grid too small", transform=a.transAxes, ha="center")
            continue
        # the failed region: every grid cell without a stable periodic gait
        a.contourf(xs, ys, (~ok).astype(float), levels=[0.5, 1.5], colors=["0.85"], hatches=["//"])
        finite = Z[np.isfinite(Z)]
        if finite.size:
            levels = contour_levels(finite, symmetric=key == "foot_clearance_mm")
            cs = a.contourf(xs, ys, np.ma.masked_invalid(Z), levels=levels, cmap=cmap)
            fig.colorbar(cs, ax=a)
            cl = a.contour(xs, ys, np.ma.masked_invalid(Z), levels=levels[::2], colors="k", linewidths=0.4)
            a.clabel(cl, fontsize=6, fmt="%g")
            if key == "foot_clearance_mm" and finite.min() < 0 < finite.max():
                a.contour(xs, ys, np.ma.masked_invalid(Z), levels=[0.0], colors="k", linewidths=1.4)
        if edges:
            _boundary(a, edges, row_param)
            handles = [h for h in a.get_lines() if not h.get_label().startswith("_")]
            if handles:
                a.legend(handles=handles, fontsize=6, loc="lower left")
        a.set_xlabel(LABELS.get(axis_param, axis_param))
        a.set_ylabel(LABELS.get(row_param, row_param))
        a.set_title(ptitle + "  (hatched: no stable gait)", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, out_path)


def plot_study(csv_path: str | Path, study: Any, *, out_dir: str | Path | None = None,
               fmt: str = "png") -> list[Path]:
    """The figure(s) of one study from its ``results.csv``, as ``fmt`` (png, svg or pdf); returns the paths."""
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FIGURE_FORMATS)}, got {fmt!r}")
    from mjgait.studies.machinery.tables import read_results

    rows = read_results(csv_path)
    out = Path(out_dir) if out_dir is not None else Path(csv_path).parent
    fig = f"fig{study.figure}_" if study.figure else ""
    import json

    edges: list[dict[str, Any]] = []
    meta = Path(csv_path).with_name("results.json")
    if meta.exists():
        edges = [e for e in json.loads(meta.read_text()).get("edges", []) if e.get("edge") is not None]
    if study.kind == "grid":
        return [plot_contours(rows, study.rows.param, study.axis.param, out / f"{fig}{study.name}.{fmt}",
                              title=study.title, edges=edges)]
    paths = [plot_single_sweep(rows, study.axis.param, out / f"{fig}{study.name}.{fmt}", title=study.title,
                               edges=edges)]
    if study.axis.param == "slope_deg":  # the classic walkers: their papers' bifurcation diagram beside
        paths.append(plot_slope_bifurcation(rows, study.axis.param, out / f"{study.name}_bifurcation.{fmt}",
                                            title=study.title, edges=edges))
    return paths
