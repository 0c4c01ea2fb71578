"""Figures of a periodic gait: stick figures through one step (paper Fig. 2d/e) and
thigh, knee and shank angles over the gait cycle (paper Fig. 3).

Clinical conventions: % gait cycle on x (0 = initial contact IC of the leg,
50 = its toe-off TO, 100 = its next IC), flexion positive (the thigh angle from
the vertical is the clinical hip angle of this walker, whose point-mass trunk
stays upright), panels ordered proximal to distal (thigh, knee, shank).

Both functions take PeriodicGait-like objects (``.step``, ``.measures``,
``.params``, ``.engine``), write the PNG and return the path. matplotlib only,
through the Agg canvas (no display needed).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mjgait.gait.measures import cycle_angles
from mjgait.infra.outputs import atomic_path
from mjgait.viz.common import require_step
from mjgait.walker.geometry import segment_points

__all__ = ["stick_figure", "angle_plot", "stick_snapshots"]

STANCE_COLOR = (0.16, 0.42, 0.85)
SWING_COLOR = (0.95, 0.50, 0.10)
COMPARE_STYLE = {"ls": "--", "lw": 1.6}


def _figure(w_in: float, h_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w_in, h_in), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: str | os.PathLike) -> Path:
    """Save as PNG, SVG or PDF by the suffix, through a temporary file renamed into place."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".").lower() or None)
    return path


def _label(gait: Any) -> str:
    return f"{gait.engine}, crouch {gait.params.crouch_deg:g}°"


# --- stick figures (Fig. 2d/e) -------------------------------------------------------


def stick_snapshots(gait: Any) -> list[tuple[float, str]]:
    """Instants (s from the start of the step) and names of the stick figures of one step.

    Start of the step (just after heel strike, trailing leg leaving the floor), toe
    pivot of the stance foot (when it happens), peak swing knee flexion, mid-step,
    knee strike, and the end of the step (just before the next heel strike).
    """
    step = require_step(gait, "draw stick figures")
    T = float(step.step_time_s)
    knee = step.q[:, 4] - step.q[:, 5]
    t0 = float(step.t[0])
    snaps = [(0.0, "heel strike / TO"), (float(step.t[int(np.argmax(knee))]) - t0, "peak knee flexion"),
             (0.5 * T, "mid-step")]
    if step.t_toe_pivot_s is not None and np.isfinite(step.t_toe_pivot_s):
        snaps.append((float(step.t_toe_pivot_s), "toe pivot"))
    if step.t_knee_strike_s is not None and np.isfinite(step.t_knee_strike_s):
        snaps.append((float(step.t_knee_strike_s), "knee strike"))
    snaps.append((T, "before heel strike"))
    snaps.sort()
    # drop snapshots closer than 4 % of the step to the previous one
    out = [snaps[0]]
    for s in snaps[1:]:
        if s[0] - out[-1][0] > 0.04 * T:
            out.append(s)
        elif s[1] != "mid-step" and out[-1][1] == "mid-step":
            out[-1] = s
    return out


def _draw_walker(ax, pts: dict, dx: float, lw: float = 2.4) -> None:
    for role, col, z in (("sw", SWING_COLOR, 2), ("st", STANCE_COLOR, 3)):
        chain = np.array([pts["hip"], pts[f"knee_{role}"], pts[f"ankle_{role}"]])
        ax.plot(chain[:, 0] + dx, chain[:, 1], color=col, lw=lw, solid_capstyle="round", zorder=z)
        foot = np.vstack([pts[f"ankle_{role}"][None], pts[f"sole_{role}"], pts[f"ankle_{role}"][None]])
        ax.fill(foot[:, 0] + dx, foot[:, 1], color=col, lw=0, zorder=z)
        for j in ("knee", "ankle"):
            ax.plot(pts[f"{j}_{role}"][0] + dx, pts[f"{j}_{role}"][1], "o", color=col, ms=3, zorder=z)
    ax.plot(pts["hip"][0] + dx, pts["hip"][1], "o", color="0.15", ms=8, zorder=4)


def stick_figure(gaits: Any | Sequence[Any], path: str | os.PathLike, *,
                 labels: Sequence[str] | None = None, spacing_m: float = 0.75) -> Path:
    """Stick figures through one step, one row per gait (e.g. upright and crouch, like Fig. 2d/e).

    Each figure is drawn at its instant of :func:`stick_snapshots`, its hip placed
    ``spacing_m`` after the previous one (the walker's own progression is removed so the
    figures do not overlap). Stance leg blue, swing leg orange; the label under each
    figure is the instant in % of the swing leg's gait cycle (50 % = its toe-off).
    """
    gaits = list(gaits) if isinstance(gaits, (list, tuple)) else [gaits]
    labels = list(labels) if labels is not None else [_label(g) for g in gaits]
    rows = [stick_snapshots(g) for g in gaits]
    ncol = max(len(r) for r in rows)
    fig = _figure(1.25 * ncol + 0.6, 2.3 * len(gaits) + 0.2)
    axes = fig.subplots(len(gaits), 1, squeeze=False)[:, 0]
    for ax, g, snaps, lab in zip(axes, gaits, rows, labels, strict=True):
        step = g.step
        T = float(step.step_time_s)
        t = step.t - step.t[0]
        for i, (ti, name) in enumerate(snaps):
            q = np.array([np.interp(ti, t, step.q[:, j]) for j in range(6)])
            pts = segment_points(q, g.params)
            dx = i * spacing_m - q[0]
            _draw_walker(ax, pts, dx)
            ax.text(i * spacing_m, -0.07, f"{name}\n{50 + 50 * ti / T:.0f} %", ha="center", va="top",
                    fontsize=7)
        ax.axhline(0.0, color="0.3", lw=1.0, zorder=1)
        ax.set_xlim(-0.75, (ncol - 1) * spacing_m + 0.65)
        ax.set_ylim(-0.25, 1.1)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(f"{lab}: one step (stance leg blue, swing leg orange)", fontsize=9, loc="left")
    return _save(fig, path)


# --- angles over the gait cycle (Fig. 3) --------------------------------------------


def _measure(gait: Any, key: str, fallback: float) -> float:
    try:
        v = float(gait.measures[key])
    except (KeyError, TypeError, ValueError):
        return fallback
    return v if np.isfinite(v) else fallback


def angle_plot(gait: Any, path: str | os.PathLike, *, compare: Any | None = None,
               labels: Sequence[str] | None = None) -> Path:
    """Thigh, knee and shank angles (deg) over 0-100 % of the gait cycle, like the paper's Fig. 3.

    IC (0 and 100 %) and TO (50 %) are vertical lines; PKFS (peak knee flexion in
    swing, ``measures["peak_knee_flexion_deg"]`` at ``measures["peak_knee_flexion_pct"]``)
    is marked and ΔKFS (``measures["delta_kfs_deg"]``) drawn as an arrow from the crouch
    angle up to PKFS. ``compare`` overlays a second gait (dashed), e.g. the other engine.
    """
    gaits = [gait] + ([compare] if compare is not None else [])
    labels = list(labels) if labels is not None else [_label(g) for g in gaits]
    fig = _figure(6.0, 7.0)
    axes = fig.subplots(3, 1, sharex=True)
    panels = (("thigh_deg", "Thigh angle (deg)\n≈ hip flexion"),
              ("knee_deg", "Knee flexion (deg)"),
              ("shank_deg", "Shank angle (deg)"))
    for k, g in enumerate(gaits):
        ca = cycle_angles(require_step(g, "plot the gait cycle"), n=201)
        style = {"lw": 2.0} if k == 0 else COMPARE_STYLE
        color = "0.1" if k == 0 else (0.80, 0.15, 0.15)
        for ax, (key, _) in zip(axes, panels, strict=True):
            ax.plot(ca["pct"], ca[key], color=color, label=labels[k], **style)
        # PKFS and ΔKFS from the gait's measures
        knee = ca["knee_deg"]
        sw = ca["pct"] >= 50
        i = int(np.argmax(np.where(sw, knee, -np.inf)))
        pk = _measure(g, "peak_knee_flexion_deg", float(knee[i]))
        pk_pct = _measure(g, "peak_knee_flexion_pct", float(ca["pct"][i]))
        dk = _measure(g, "delta_kfs_deg", pk - g.params.crouch_deg)
        ax = axes[1]
        ax.plot([pk_pct], [pk], "o", color=color, ms=6, zorder=5)
        ax.annotate("", xy=(pk_pct, pk), xytext=(pk_pct, pk - dk),
                    arrowprops={"arrowstyle": "<->", "color": color, "lw": 1.2})
        ax.plot([pk_pct - 6, pk_pct + 2], [pk - dk, pk - dk], color=color, lw=0.8, ls=":")
        ax.text(pk_pct + 5, pk - 9 * k, f"PKFS {pk:.1f}°  ΔKFS {dk:.1f}°", fontsize=8, color=color,
                va="top")
        ks = _measure(g, "knee_strike_pct", float("nan"))
        if np.isfinite(ks):
            ax.plot([ks], [np.interp(ks, ca["pct"], knee)], "v", color=color, ms=5)
    for ax, (_, ylabel) in zip(axes, panels, strict=True):
        ax.set_ylabel(ylabel)
        ax.axhline(0, color="0.7", lw=0.6)
        ax.grid(alpha=0.25)
        for x in (0, 50, 100):
            ax.axvline(x, color="0.35", lw=1.0, ls="--")
    top = axes[0].secondary_xaxis("top")
    top.set_xticks([0, 50, 100], ["IC", "TO", "IC"])
    top.tick_params(labelsize=8, length=0)
    axes[0].set_title("Segment and joint angles over the gait cycle (▼ knee strike)", fontsize=10)
    axes[0].legend(fontsize=8, loc="lower left")
    axes[-1].set_xlabel("% gait cycle")
    axes[-1].set_xlim(0, 100)
    axes[-1].set_xticks(np.arange(0, 101, 10))
    return _save(fig, path)
