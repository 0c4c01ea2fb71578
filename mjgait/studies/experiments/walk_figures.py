"""Figures of the walk studies (:mod:`mjgait.studies.experiments.walks`), one per measure (matplotlib, Agg)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from mjgait.infra.outputs import save_figure
from mjgait.studies.machinery.figures import new_figure

__all__ = ["plot_walk_study"]


def _f(r: dict, k: str) -> float:
    v = r.get(k)
    return math.nan if v is None else float(v)


def _series(rows, x: str, y: str, **match) -> tuple[list[float], list[float]]:
    sel = sorted((r for r in rows if all(r.get(k) == v for k, v in match.items())), key=lambda r: r[x])
    return [r[x] for r in sel], [_f(r, y) for r in sel]


def plot_walk_study(study, rows: list[dict[str, Any]], out_path: str | Path) -> Path:
    """The figure of one walk study; returns its path."""
    sp = study.walk
    m = sp.measure
    if m == "trip":
        fig = new_figure(9.0, 3.4)
        a, b = fig.subplots(1, 2)
        for P in sp.pushoff_Ns:
            x, y = _series(rows, "crouch_deg", "steps_completed", pushoff_Ns=P)
            a.plot(x, y, marker="o", label=f"push-off {P:g} N s")
            x, y = _series(rows, "crouch_deg", "n_contacts", pushoff_Ns=P)
            b.plot(x, y, marker="o", label=f"{P:g} N s")
        a.axhline(sp.steps, color="0.6", lw=0.6, ls=":")
        a.set_ylabel(f"steps completed (of {sp.steps})")
        a.set_title("(a) steps completed with swing-floor contact", fontsize=9)
        b.set_ylabel("swing-floor contacts (whole walk)")
        b.set_title("(b) swing-floor contacts", fontsize=9)
        for ax in (a, b):
            ax.set_xlabel("crouch angle (deg)")
            ax.legend(fontsize=7)
    elif m == "floor_step":
        fig = new_figure(9.0, 3.4)
        axs = fig.subplots(1, 2)
        for ax, k, lab in zip(axs, ("step_down_mm", "step_up_mm"), ("(a) largest step down", "(b) largest step up"),
                              strict=True):
            for e in sp.engines:
                for P in sp.pushoff_Ns:
                    x, y = _series(rows, "crouch_deg", k, engine=e, pushoff_Ns=P)
                    ax.plot(x, y, marker="o" if e == "analytic" else "s", ls="-" if e == "analytic" else "--",
                            label=e + (f", {P:g} N s" if len(sp.pushoff_Ns) > 1 else ""))
            ax.set_xlabel("crouch angle (deg)")
            ax.set_ylabel(f"floor step survived {sp.steps} steps (mm)")
            ax.set_title(f"{lab} (bisection to {sp.tol_mm:g} mm)", fontsize=9)
            ax.legend(fontsize=7)
    elif m == "gsn":
        fig = new_figure(9.0, 3.4)
        a, b = fig.subplots(1, 2)
        for e in sp.engines:
            st = "-o" if e == "analytic" else "--s"
            a.plot(*_series(rows, "crouch_deg", "gsn", engine=e), st, label=e)
            b.plot(*_series(rows, "crouch_deg", "floquet_max", engine=e), st, label=e)
        a.set_ylabel("gait sensitivity norm (floor step)")
        a.set_title("(a) gait sensitivity norm", fontsize=9)
        b.axhline(1.0, color="0.6", lw=0.6, ls=":")
        b.set_ylabel("largest |Floquet multiplier|")
        b.set_title("(b) Floquet", fontsize=9)
        for ax in (a, b):
            ax.set_xlabel("crouch angle (deg)")
            ax.legend(fontsize=7)
    else:
        fig = new_figure(12.0, 3.4)
        axs = fig.subplots(1, 3)
        for ax, k, lab in zip(axs, ("delta_kfs_deg", "foot_clearance_mm", "speed_m_s"),
                              ("ΔKFS (deg)", "foot clearance (mm)", "speed (m/s)"), strict=True):
            for c in sp.crouch_deg:
                sel = sorted((r for r in rows if r["crouch_deg"] == c), key=lambda r: r["duration_ms"])
                x = [r["duration_ms"] for r in sel]
                line, = ax.plot(x, [_f(r, k) for r in sel], "-", label=f"crouch {c:g}°")
                xs = [r["duration_ms"] for r in sel if r["stable"]]
                ax.plot(xs, [_f(r, k) for r in sel if r["stable"]], "o", color=line.get_color())
                xu = [r["duration_ms"] for r in sel if r["periodic"] and not r["stable"]]
                ax.plot(xu, [_f(r, k) for r in sel if r["periodic"] and not r["stable"]], "x",
                        color=line.get_color())
            ax.set_xlabel("push-off duration (ms)")
            ax.set_ylabel(lab)
            ax.legend(fontsize=7, title="o stable, x unstable", title_fontsize=7)
    fig.suptitle(study.title, fontsize=10)
    return save_figure(fig, out_path)
