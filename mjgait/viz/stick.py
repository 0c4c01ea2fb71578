"""Stick-figure video frames drawn with matplotlib (no OpenGL needed)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjgait.viz.playback import (
    BACKGROUND_RGB,
    FLOOR_LABEL_M,
    FLOOR_TICK_M,
    GHOST_OUTLINE_RGBA,
    GHOST_RGBA,
    STANCE_RGBA,
    SWING_RGBA,
    floor_label,
)
from mjgait.walker.geometry import segment_points

# --- stick renderer (matplotlib, no GL) ------------------------------------------------


class _StickRenderer:
    """Draws stick figures on a matplotlib Agg canvas, camera tracking the hip."""

    VIEW_HEIGHT_M = 1.6  # world height shown (m): floor at 12 % from the bottom

    def __init__(self, params, size: tuple[int, int], x_range: tuple[float, float],
                 ghost_params=None) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.params, self.ghost_params = params, ghost_params
        W, H = size
        dpi = 100
        self.fig = Figure(figsize=(W / dpi, H / dpi), dpi=dpi, facecolor=BACKGROUND_RGB)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        ax.set_facecolor(BACKGROUND_RGB)
        self.ax = ax
        self.view_w = self.VIEW_HEIGHT_M * W / H
        lw = max(1.0, H / 120)
        # floor: line, ticks every 0.25 m, the longer ones every 0.5 m with their distance
        x0, x1 = math.floor(x_range[0]) - 2, math.ceil(x_range[1]) + 2
        ax.fill_between([x0, x1], [-1, -1], [0, 0], color=(0.78, 0.78, 0.78), lw=0, zorder=0)
        ax.plot([x0, x1], [0, 0], color=(0.35, 0.35, 0.35), lw=lw, zorder=1)
        for xm in np.arange(x0, x1 + 1e-9, FLOOR_TICK_M):
            major = abs(xm / FLOOR_LABEL_M - round(xm / FLOOR_LABEL_M)) < 1e-9
            ax.plot([xm, xm], [0, -0.06 if major else -0.03], color=(0.35, 0.35, 0.35),
                    lw=lw * (1.0 if major else 0.6), zorder=1)
            if major:
                ax.text(xm, -0.075, floor_label(xm), ha="center", va="top", fontsize=max(6, H / 40),
                        color=(0.15, 0.15, 0.15), zorder=1)
        self.lines: dict[str, Any] = {}

        def leg(name: str, rgba, width: float, z: float) -> None:
            self.lines[name + "_leg"], = ax.plot([], [], color=rgba[:3], alpha=rgba[3], lw=width,
                                                solid_capstyle="round", solid_joinstyle="round", zorder=z)
            self.lines[name + "_foot"], = ax.fill([0], [0], color=rgba[:3], alpha=rgba[3], lw=0, zorder=z)

        if ghost_params is not None:
            for role in ("ghost_sw", "ghost_st"):
                leg(role, GHOST_RGBA, 2.2 * lw, 2)
            for role in ("st", "sw"):  # a thin outline above the walker, visible where they coincide
                self.lines[f"ghost_outline_{role}"], = ax.plot([], [], color=GHOST_OUTLINE_RGBA[:3],
                                                              alpha=GHOST_OUTLINE_RGBA[3], lw=0.6 * lw, zorder=6)
            self.lines["ghost_hip"], = ax.plot([], [], "o", color=GHOST_RGBA[:3], alpha=GHOST_RGBA[3],
                                               ms=5 * lw, zorder=2)
        leg("sw", SWING_RGBA, 2.2 * lw, 3)
        leg("st", STANCE_RGBA, 2.2 * lw, 4)
        # the swing leg is drawn under the stance leg; where they cross, its centre line (dashed, in
        # its colour) is drawn on top, so the leg behind stays visible
        self.lines["sw_through"], = ax.plot([], [], color=SWING_RGBA[:3], lw=0.8 * lw, ls=(0, (3, 2)),
                                            solid_capstyle="round", zorder=4.5)
        self.lines["hip"], = ax.plot([], [], "o", color=(0.2, 0.2, 0.2), ms=6 * lw, zorder=5)
        self.lines["contact"], = ax.plot([], [], "^", color=STANCE_RGBA[:3], ms=4 * lw, zorder=5)

    def _set_walker(self, prefix: str, q: np.ndarray, params) -> None:
        pts = segment_points(q, params)
        for role in ("st", "sw"):
            chain = np.array([pts["hip"], pts[f"knee_{role}"], pts[f"ankle_{role}"]])
            self.lines[f"{prefix}{role}_leg"].set_data(chain[:, 0], chain[:, 1])
            if prefix == "" and role == "sw":
                self.lines["sw_through"].set_data(chain[:, 0], chain[:, 1])
            foot = np.vstack([pts[f"ankle_{role}"][None], pts[f"sole_{role}"]])
            self.lines[f"{prefix}{role}_foot"].set_xy(foot)
        self.lines[f"{prefix}hip"].set_data([pts["hip"][0]], [pts["hip"][1]])
        if prefix == "ghost_":
            for role in ("st", "sw"):
                chain = np.vstack([pts["hip"][None], pts[f"knee_{role}"][None], pts[f"ankle_{role}"][None],
                                   pts[f"sole_{role}"], pts[f"ankle_{role}"][None]])
                self.lines[f"ghost_outline_{role}"].set_data(chain[:, 0], chain[:, 1])
        if prefix == "":
            sole = pts["sole_st"]
            c = sole[int(np.argmin(sole[:, 1]))]
            self.lines["contact"].set_data([c[0]], [min(c[1], 0.0) - 0.02])

    def render(self, q: np.ndarray, ghost_q: np.ndarray | None) -> np.ndarray:
        self._set_walker("", q, self.params)
        if ghost_q is not None:
            self._set_walker("ghost_", ghost_q, self.ghost_params)
        xc = q[0] + 0.1
        self.ax.set_xlim(xc - self.view_w / 2, xc + self.view_w / 2)
        self.ax.set_ylim(-0.12 * self.VIEW_HEIGHT_M, 0.88 * self.VIEW_HEIGHT_M)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        self.fig.clear()
