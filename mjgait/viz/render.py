"""Video frames of a periodic gait: MuJoCo off-screen rendering (EGL) or matplotlib stick figures.

A periodic gait is one step repeated: step ``k`` is the step of ``gait.step``
with the legs swapped when ``k`` is odd and shifted forward by ``k`` step lengths.
Physical legs are numbered 0 and 1; leg 0 is the stance leg of step 0.

Public API::

    frames(gait, *, steps=4, fps=30, size=(640, 480), speed=1.0, ghost=None,
           renderer="mujoco") -> np.ndarray  # (N, H, W, 3) uint8, for mediapy.show_video
    write_video(path, frames, *, fps)       # H.264 MP4 through mediapy + imageio-ffmpeg
    caption(gait) -> str                    # the text drawn on every frame

``renderer="mujoco"`` needs an OpenGL context. MuJoCo picks its GL backend from
``MUJOCO_GL`` when ``mujoco`` is first imported; this module sets
``MUJOCO_GL=egl`` if it is unset and ``mujoco`` is not imported yet (EGL works
head-less, on Mesa's software renderer where there is no GPU). ``renderer="stick"``
needs no GL and does not import mujoco.
"""

from __future__ import annotations

import functools
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

if "mujoco" not in sys.modules and sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from mjgait.viz.overlay import ViewerControls, frame_events, view_texts, viewer_eye  # noqa: E402
from mjgait.walker.geometry import segment_points  # noqa: E402

__all__ = [
    "frames", "iter_frames", "render_video", "write_video", "caption", "caption_values", "playback",
    "Playback", "GLUnavailableError", "probe_gl", "view", "STANCE_RGBA", "SWING_RGBA", "GHOST_RGBA",
    "RENDERERS",
]

RENDERERS = ("mujoco", "stick")
#: leg colours by role (RGBA, 0-1): stance blue, swing orange; the ghost translucent green.
STANCE_RGBA = (0.16, 0.42, 0.85, 1.0)
SWING_RGBA = (0.95, 0.50, 0.10, 1.0)
GHOST_RGBA = (0.20, 0.80, 0.35, 0.35)
#: the ghost's outline: line radius (m) and depth (m, in front of the walker's near leg)
GHOST_OUTLINE_R, GHOST_OUTLINE_Y = 0.006, -0.3
GHOST_OUTLINE_RGBA = (0.05, 0.55, 0.15, 0.9)
BACKGROUND_RGB = (0.93, 0.93, 0.93)


class GLUnavailableError(RuntimeError):
    """No OpenGL context could be made for MuJoCo's off-screen renderer."""


# --- playback: frame times -> coordinates -----------------------------------------------


@dataclass(frozen=True)
class Playback:
    """Coordinates of a gait sampled at video frames.

    ``t`` (N,) simulated time, s, from the start of step 0; ``q`` (N, 6) coordinates
    labelled by role in the current step (hip_x in world frame, m); ``step_index`` (N,)
    int; ``stance_leg`` (N,) 0 or 1, the physical leg in stance; ``phase`` (N,) the
    fraction of the current step in [0, 1].
    """

    t: np.ndarray
    q: np.ndarray
    step_index: np.ndarray
    stance_leg: np.ndarray
    phase: np.ndarray


def _step_of(gait: Any):
    step = getattr(gait, "step", gait)
    if step is None or getattr(gait, "periodic", True) is False:
        raise ValueError(f"no periodic gait to play back ({getattr(gait, 'status', '?')}: "
                         f"{getattr(gait, 'reason', '')})")
    if step.q.shape[0] < 2 or not np.isfinite(step.step_time_s):
        raise ValueError("the gait's step has no trajectory to play back")
    return step


def _step_length(step) -> float:
    L = float(step.step_length_m)
    return L if math.isfinite(L) else float(step.q[-1, 0] - step.q[0, 0])


def n_frames(gait: Any, *, steps: int, fps: float, speed: float) -> int:
    """Number of video frames of ``steps`` steps at ``fps`` frames/s, played ``speed`` times real time."""
    T = _step_of(gait).step_time_s
    return max(1, int(round(steps * T * fps / speed)))


def _sample(step, k: np.ndarray, phase: np.ndarray) -> np.ndarray:
    T, L = step.step_time_s, _step_length(step)
    tau = phase * T
    q = np.stack([np.interp(tau, step.t - step.t[0], step.q[:, j]) for j in range(6)], axis=1)
    q[:, 0] += k * L
    return q


def playback(gait: Any, *, steps: int = 4, fps: float = 30, speed: float = 1.0) -> Playback:
    """Sample ``steps`` steps of ``gait`` at the frames of a ``fps`` video played at ``speed``."""
    step = _step_of(gait)
    T = step.step_time_s
    n = n_frames(gait, steps=steps, fps=fps, speed=speed)
    t = np.arange(n) * speed / fps
    k = np.minimum(np.floor(t / T).astype(int), steps - 1)
    phase = np.clip(t / T - k, 0.0, 1.0)
    q = _sample(step, k, phase)
    return Playback(t=t, q=q, step_index=k, stance_leg=k % 2, phase=phase)


def aligned(ghost: Any, pb: Playback) -> np.ndarray:
    """Coordinates (N, 6) of ``ghost`` in step with ``pb``: same step index and step fraction.

    The ghost advances by its own step length per step, so a difference in step length
    between engines shows as a growing offset.
    """
    return _sample(_step_of(ghost), pb.step_index, pb.phase)


# --- caption -----------------------------------------------------------------------------


def caption_values(gait: Any) -> dict[str, float]:
    """The numbers of the caption: crouch (deg), push-off (N s), ΔKFS (deg), speed (m/s)."""
    m = gait.measures
    return {
        "crouch_deg": float(gait.params.crouch_deg),
        "pushoff_Ns": float(gait.params.pushoff_Ns),
        "delta_kfs_deg": float(m["delta_kfs_deg"]),
        "speed_m_s": float(m["speed_m_s"]),
    }


def caption(gait: Any) -> str:
    """One-line caption: ``crouch 22.5°  push-off 40.0 N s  ΔKFS 12.3°  speed 0.85 m/s``."""
    v = caption_values(gait)
    return (f"crouch {v['crouch_deg']:.1f}°   push-off {v['pushoff_Ns']:.1f} N s   "
            f"ΔKFS {v['delta_kfs_deg']:.1f}°   speed {v['speed_m_s']:.2f} m/s")


@functools.lru_cache(maxsize=8)
def _font(px: int):
    from matplotlib import font_manager
    from PIL import ImageFont

    return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), px)


def _legend_items(engine: str, ghost_engine: str | None) -> list[tuple[str, tuple]]:
    """Legend entries. The colours go with the role, not the physical leg: every renderer paints
    the leg in stance blue and the leg in swing orange in every frame, so the legs swap colours
    at each heel strike and the legend holds throughout."""
    items = [(f"stance leg ({engine})", STANCE_RGBA), ("swing leg", SWING_RGBA)]
    if ghost_engine is not None:
        items.append((f"ghost: {ghost_engine}", GHOST_RGBA[:3] + (1.0,)))
    return items


def _draw_caption(img: np.ndarray, text: str, legend: list[tuple[str, tuple]],
                  flash: str | None = None) -> np.ndarray:
    """Draw the caption (top), the colour legend (second line) and an event flash (top right,
    when ``flash``) on an (H, W, 3) uint8 frame."""
    from PIL import Image, ImageDraw

    H, W = img.shape[:2]
    px = max(8, min(H // 26, W // 46))
    font = _font(px)
    im = Image.fromarray(img)
    dr = ImageDraw.Draw(im, "RGBA")
    pad = max(2, px // 3)
    dr.rectangle([0, 0, W, 2 * px + 3 * pad], fill=(255, 255, 255, 190))
    dr.text((pad, pad), text, fill=(20, 20, 20), font=font)
    x = pad
    y = px + 2 * pad
    for label, rgba in legend:
        col = tuple(int(255 * c) for c in rgba[:3])
        dr.rectangle([x, y + px // 5, x + px, y + px], fill=col)
        x += px + pad
        dr.text((x, y), label, fill=(20, 20, 20), font=font)
        x += int(dr.textlength(label, font=font)) + 3 * pad
    if flash:
        w = int(dr.textlength(flash, font=font))
        x0 = max(x, W - w - 3 * pad)
        dr.rectangle([x0 - pad, y - pad // 2, x0 + w + pad, y + px + pad // 2], fill=(40, 40, 40, 230))
        dr.text((x0, y), flash, fill=(255, 255, 255), font=font)
    return np.asarray(im)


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
        # floor: line, minor ticks every 0.25 m, major ticks and labels every 1 m
        x0, x1 = math.floor(x_range[0]) - 2, math.ceil(x_range[1]) + 2
        ax.fill_between([x0, x1], [-1, -1], [0, 0], color=(0.78, 0.78, 0.78), lw=0, zorder=0)
        ax.plot([x0, x1], [0, 0], color=(0.35, 0.35, 0.35), lw=lw, zorder=1)
        for xm in np.arange(x0, x1 + 1e-9, 0.25):
            major = abs(xm - round(xm)) < 1e-9
            ax.plot([xm, xm], [0, -0.06 if major else -0.03], color=(0.35, 0.35, 0.35),
                    lw=lw * (1.0 if major else 0.6), zorder=1)
            if major:
                ax.text(xm, -0.08, f"{xm:.0f} m", ha="center", va="top", fontsize=max(5, H / 48),
                        color=(0.3, 0.3, 0.3), zorder=1)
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
        self.lines["hip"], = ax.plot([], [], "o", color=(0.2, 0.2, 0.2), ms=6 * lw, zorder=5)
        self.lines["contact"], = ax.plot([], [], "^", color=STANCE_RGBA[:3], ms=4 * lw, zorder=5)

    def _set_walker(self, prefix: str, q: np.ndarray, params) -> None:
        pts = segment_points(q, params)
        for role in ("st", "sw"):
            chain = np.array([pts["hip"], pts[f"knee_{role}"], pts[f"ankle_{role}"]])
            self.lines[f"{prefix}{role}_leg"].set_data(chain[:, 0], chain[:, 1])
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


# --- MuJoCo renderer ----------------------------------------------------------------------


def _gl_fix_message(err: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", "")
    return (
        f"could not create an OpenGL context for MuJoCo's off-screen renderer "
        f"(MUJOCO_GL={backend or 'unset'}; {type(err).__name__}: {err}). Fix: install the GL "
        "libraries (Debian/Ubuntu: apt-get install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri; "
        "or libosmesa6 for MUJOCO_GL=osmesa), set MUJOCO_GL=egl (head-less) or MUJOCO_GL=osmesa "
        "before Python starts, or draw without GL: --renderer stick / frames(..., renderer='stick')."
    )


THIGH_R, SHANK_R, SOLE_R, HIP_R = 0.04, 0.03, 0.012, 0.06  # visual radii, m (as walker.xml)


def _scn_add(scn, gtype: int, size, pos, rgba, mat=None):
    """Append one decor geom to an MjvScene (None when the scene is full)."""
    import mujoco

    if scn.ngeom >= scn.maxgeom:
        return None
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, gtype, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel() if mat is None else np.asarray(mat, float),
                        np.asarray(rgba, np.float32))
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scn.ngeom += 1
    return g


def _scn_capsule(scn, a2: np.ndarray, b2: np.ndarray, radius: float, rgba, y: float = 0.0) -> None:
    """A capsule between the 2-D (x, height) points a2 and b2, in the plane at depth y."""
    import mujoco

    g = _scn_add(scn, mujoco.mjtGeom.mjGEOM_CAPSULE, (radius, 0, 0), (0, 0, 0), rgba)
    if g is not None:
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, radius,
                             np.array([a2[0], y, a2[1]]), np.array([b2[0], y, b2[1]]))


def _scn_sole(scn, pts: dict, role: str, rgba, y: float) -> None:
    """The foot outline, ankle -> sole (heel to toe) -> ankle, as a chain of thin capsules."""
    sole = pts[f"sole_{role}"][::3]
    chain = np.vstack([pts[f"ankle_{role}"][None], sole, pts[f"ankle_{role}"][None]])
    for a, b in zip(chain[:-1], chain[1:], strict=True):
        _scn_capsule(scn, a, b, SOLE_R, rgba, y)


def _scn_ghost_outline(scn, gp: dict, eye: np.ndarray) -> None:
    """The ghost's legs as thin lines drawn in front of the walker, where the ghost at the
    walker's own plane (y = 0) would be seen from ``eye`` (the camera position): each point
    slides along its line of sight to the depth GHOST_OUTLINE_Y, so the outline lands on the
    ghost's true place in the image and stays visible when the ghost coincides with the walker."""
    s = (GHOST_OUTLINE_Y - eye[1]) / (0.0 - eye[1])

    def near(p2):
        x = eye + (np.array([p2[0], 0.0, p2[1]]) - eye) * s
        return np.array([x[0], x[2]]), float(x[1])

    for role in ("sw", "st"):
        chain = [gp["hip"], gp[f"knee_{role}"], gp[f"ankle_{role}"]] + list(gp[f"sole_{role}"][::4])
        chain.append(gp[f"ankle_{role}"])
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            (a2, y), (b2, _) = near(a), near(b)
            _scn_capsule(scn, a2, b2, GHOST_OUTLINE_R * s, GHOST_OUTLINE_RGBA, y)


def _scn_decorate(scn, q: np.ndarray, params, ghost_q: np.ndarray | None, ghost_params, *,
                  y_st: float = 0.0, y_sw: float = 0.0, eye: np.ndarray | None = None) -> None:
    """Add the soles, the stance marker, the floor markers, a backdrop and the ghost to ``scn``.

    ``y_st``, ``y_sw``: depth (m, + away from the camera) at which the stance and swing
    legs are drawn.
    """
    import mujoco

    G = mujoco.mjtGeom
    # the sole of each leg in its role colour, at its leg's depth
    pts = segment_points(q, params)
    _scn_sole(scn, pts, "st", STANCE_RGBA, y_st)
    _scn_sole(scn, pts, "sw", SWING_RGBA, y_sw)
    # stance marker: a flat disc of the stance colour on the floor under the contact point
    sole = pts["sole_st"]
    c = sole[int(np.argmin(sole[:, 1]))]
    _scn_add(scn, G.mjGEOM_CYLINDER, (0.08, 0.0015, 0), (c[0], y_st, 0.0015), STANCE_RGBA[:3] + (0.9,))
    # backdrop: the scene has no skybox, so a pale wall far behind the walker
    _scn_add(scn, G.mjGEOM_BOX, (40.0, 0.01, 10.0), (q[0], 8.0, 0.0), (0.80, 0.86, 0.92, 1.0))
    # distance markers across the walkway: thick every 1 m, thin every 0.25 m
    for xm in np.arange(math.floor(q[0] - 3), math.ceil(q[0] + 3) + 1e-9, 0.25):
        major = abs(xm - round(xm)) < 1e-9
        _scn_add(scn, G.mjGEOM_BOX, (0.01 if major else 0.004, 0.3, 0.0008), (xm, 0.0, 0.0008),
                 (0.1, 0.1, 0.1, 1.0) if major else (0.35, 0.35, 0.35, 1.0))
    if ghost_q is not None:
        gp = segment_points(ghost_q, ghost_params)
        y = 0.25  # behind the walker (seen from the camera), so it never hides it
        for role in ("sw", "st"):
            _scn_capsule(scn, gp["hip"], gp[f"knee_{role}"], THIGH_R, GHOST_RGBA, y)
            _scn_capsule(scn, gp[f"knee_{role}"], gp[f"ankle_{role}"], SHANK_R, GHOST_RGBA, y)
            _scn_sole(scn, gp, role, GHOST_RGBA, y)
        _scn_add(scn, G.mjGEOM_SPHERE, (HIP_R, 0, 0), (gp["hip"][0], y, gp["hip"][1]), GHOST_RGBA)
        if eye is not None:
            _scn_ghost_outline(scn, gp, np.asarray(eye, float))


class _WalkerView:
    """The walker model prepared for display: its own compiled copy of
    :class:`mjgait.engines.mujoco.model.WalkerModel` (so these visual tweaks never touch the model
    the physics uses), posed through ``coords_to_qpos``, legs coloured by role.

    The contact arc is a capsule of radius R (0.3 m) that would draw as a large disc, so
    it (and the 1 mm toe sphere) is hidden in geom group 3 and the sole is drawn instead
    by :func:`_scn_decorate`.
    """

    def __init__(self, params, offscreen_size: tuple[int, int] | None = None) -> None:
        import mujoco

        from mjgait.engines.mujoco.model import LEGS, WalkerModel

        self.params = params
        self.walker = WalkerModel(params)
        m = self.model = self.walker.model
        if offscreen_size is not None:
            m.vis.global_.offwidth = max(offscreen_size[0], int(m.vis.global_.offwidth))
            m.vis.global_.offheight = max(offscreen_size[1], int(m.vis.global_.offheight))
            # no multisampling: 4x MSAA more than doubled the CPU time of a frame on Mesa's
            # software renderer (93 against 41 ms at 640x480); H.264 hides most of the aliasing
            m.vis.quality.offsamples = 0
        self.legs = LEGS  # physical leg 0, 1 -> MuJoCo leg name
        self.geom_leg = np.full(m.ngeom, -1)
        for k, leg in enumerate(LEGS):
            ids = self.walker.ids[leg]
            for g in (ids.arc, ids.toe):
                m.geom_group[g] = 3
            self.geom_leg[np.isin(m.geom_bodyid, (ids.thigh, ids.shank, ids.foot))] = k
        m.geom_rgba[m.geom_bodyid == self.walker.pelvis] = (0.25, 0.25, 0.25, 1.0)
        self.data = mujoco.MjData(m)

    def pose(self, q: np.ndarray, stance_leg: int, *, recolor_model: bool = False) -> None:
        import mujoco

        self.data.qpos[:] = self.walker.coords_to_qpos(q, self.legs[stance_leg])
        mujoco.mj_forward(self.model, self.data)
        if recolor_model:  # the interactive viewer rebuilds its scene from the model
            for k in (0, 1):
                self.model.geom_rgba[self.geom_leg == k] = STANCE_RGBA if k == stance_leg else SWING_RGBA

    #: depth (m, + away from the camera) of each physical leg's geoms in rendered frames: the
    #: model has both legs in the plane y = 0, where the swing leg hides behind the stance leg
    #: at mid-stance; apart, the walker reads as two legs side by side (near leg 0, far leg 1)
    LEG_Y = (-0.07, 0.07)

    def recolor_scene(self, scn, stance_leg: int, *, separate_legs: bool = False) -> None:
        import mujoco

        for i in range(scn.ngeom):
            g = scn.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and 0 <= g.objid < len(self.geom_leg):
                leg = self.geom_leg[g.objid]
                if leg >= 0:
                    g.rgba[:] = STANCE_RGBA if leg == stance_leg else SWING_RGBA
                    if separate_legs:
                        g.pos[1] += self.LEG_Y[leg]


def _side_camera(cam) -> None:
    """Side view from -y (walking direction +x to the right), hip near the frame centre."""
    import mujoco

    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth = 90.0
    cam.elevation = -5.0
    cam.distance = 2.3


class _MujocoRenderer:
    """Off-screen MuJoCo rendering of the walker model, with an optional ghost and markers."""

    def __init__(self, params, size: tuple[int, int], ghost_params=None) -> None:
        try:
            import mujoco
        except Exception as err:  # an invalid MUJOCO_GL makes the import itself fail
            raise GLUnavailableError(_gl_fix_message(err)) from err
        W, H = size
        self.ghost_params = ghost_params
        self.view = _WalkerView(params, (W, H))
        try:
            self.renderer = mujoco.Renderer(self.view.model, height=H, width=W)
        except Exception as err:
            raise GLUnavailableError(_gl_fix_message(err)) from err
        self.cam = mujoco.MjvCamera()
        _side_camera(self.cam)
        self.opt = mujoco.MjvOption()
        # shadows cost about 60 % of the frame time on Mesa's software renderer (80 of
        # 140 ms at 640x480); the stance disc and the floor markers ground the walker instead
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0

    def render(self, q: np.ndarray, stance_leg: int, ghost_q: np.ndarray | None) -> np.ndarray:
        self.view.pose(q, stance_leg)
        self.cam.lookat[:] = (q[0] + 0.1, 0.0, 0.6)
        self.renderer.update_scene(self.view.data, camera=self.cam, scene_option=self.opt)
        scn = self.renderer.scene
        self.view.recolor_scene(scn, stance_leg, separate_legs=True)
        ly = self.view.LEG_Y
        eye = np.mean([np.array(scn.camera[i].pos) for i in range(2)], axis=0)
        _scn_decorate(scn, q, self.view.params, ghost_q, self.ghost_params,
                      y_st=ly[stance_leg], y_sw=ly[1 - stance_leg], eye=eye)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def probe_gl() -> str | None:
    """None when MuJoCo can make an off-screen GL context here, else the message naming the fix."""
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco/>")
        mujoco.Renderer(m, height=8, width=8).close()
    except Exception as err:
        return _gl_fix_message(err)
    return None


# --- frames and video ----------------------------------------------------------------------


def _check(steps, fps, speed, size, renderer) -> tuple[int, int]:
    if renderer not in RENDERERS:
        raise ValueError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
    if int(steps) != steps or steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    if not (fps > 0 and speed > 0):
        raise ValueError(f"fps and speed must be > 0, got fps={fps!r}, speed={speed!r}")
    W, H = (int(s) for s in size)
    if W < 16 or H < 16:
        raise ValueError(f"size must be at least 16x16 pixels, got {W}x{H}")
    return W, H


def iter_frames(gait: Any, *, steps: int = 4, fps: float = 30, size: tuple[int, int] = (640, 480),
                speed: float = 1.0, ghost: Any | None = None, renderer: str = "mujoco",
                progress: bool = True) -> Iterator[np.ndarray]:
    """The frames of :func:`frames` one at a time ((H, W, 3) uint8 each), as they are rendered."""
    W, H = _check(steps, fps, speed, size, renderer)
    pb = playback(gait, steps=int(steps), fps=fps, speed=speed)
    gq = aligned(ghost, pb) if ghost is not None else None
    ghost_params = ghost.params if ghost is not None else None
    if renderer == "stick":
        x_all = pb.q[:, 0] if gq is None else np.concatenate([pb.q[:, 0], gq[:, 0]])
        r = _StickRenderer(gait.params, (W, H), (float(x_all.min()), float(x_all.max())), ghost_params)
        draw = lambda i: r.render(pb.q[i], None if gq is None else gq[i])  # noqa: E731
    else:
        r = _MujocoRenderer(gait.params, (W, H), ghost_params)
        draw = lambda i: r.render(pb.q[i], int(pb.stance_leg[i]), None if gq is None else gq[i])  # noqa: E731
    text = caption(gait)
    legend = _legend_items(getattr(gait, "engine", "?"), getattr(ghost, "engine", "ghost") if ghost else None)
    flashes = frame_events(gait, pb, fps=fps, speed=speed)
    from tqdm.auto import tqdm

    try:
        for i in tqdm(range(len(pb.t)), desc=f"rendering ({renderer})", unit="frame",
                      disable=not progress, leave=False):
            yield _draw_caption(draw(i), text, legend, flashes[i])
    finally:
        r.close()


def frames(gait: Any, *, steps: int = 4, fps: float = 30, size: tuple[int, int] = (640, 480),
           speed: float = 1.0, ghost: Any | None = None, renderer: str = "mujoco",
           progress: bool = True) -> np.ndarray:
    """Video frames of ``steps`` steps of a periodic gait, for ``mediapy.show_video(frames, fps=fps)``.

    Parameters
    ----------
    gait : a PeriodicGait (``.step`` StepResult, ``.measures``, ``.params``, ``.engine``).
    steps : number of steps played (one step = half a gait cycle).
    fps : frames per second of the video.
    size : (width, height) in pixels.
    speed : playback speed, 1 = real time, 0.5 = slow motion.
    ghost : a second gait (e.g. the analytic gait of the same parameters) drawn translucent,
        in step with ``gait`` (same step index and fraction of the step).
    renderer : ``"mujoco"`` (off-screen OpenGL; raises :class:`GLUnavailableError` naming the
        fix when no context can be made) or ``"stick"`` (matplotlib, no GL).
    progress : show a tqdm progress bar on stderr.

    Returns
    -------
    (N, H, W, 3) uint8 array, N = round(steps * step_time * fps / speed).
    """
    W, H = _check(steps, fps, speed, size, renderer)
    n = n_frames(gait, steps=int(steps), fps=fps, speed=speed)
    out = np.empty((n, H, W, 3), dtype=np.uint8)
    for i, fr in enumerate(iter_frames(gait, steps=steps, fps=fps, size=size, speed=speed, ghost=ghost,
                                       renderer=renderer, progress=progress)):
        out[i] = fr
    return out


def _prepare_writer(path: str | os.PathLike) -> Path:
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _even(fr: np.ndarray) -> np.ndarray:
    """yuv420p needs even width and height: pad (..., H, W, 3) frames by one edge row/column."""
    h, w = fr.shape[-3], fr.shape[-2]
    if h % 2 == 0 and w % 2 == 0:
        return fr
    pad = [(0, 0)] * (fr.ndim - 3) + [(0, h % 2), (0, w % 2), (0, 0)]
    return np.pad(fr, pad, mode="edge")


def write_video(path: str | os.PathLike, frames: np.ndarray, *, fps: float) -> Path:
    """Write (N, H, W, 3) uint8 frames as an H.264 MP4 (or a GIF, by the suffix) with mediapy."""
    import mediapy

    path = _prepare_writer(path)
    fr = np.asarray(frames)
    if path.suffix.lower() == ".gif":
        mediapy.write_video(str(path), fr, fps=fps, codec="gif")
    else:
        mediapy.write_video(str(path), _even(fr), fps=fps, codec="h264")
    return path


def render_video(path: str | os.PathLike, gait: Any, *, fps: float = 30, **kw: Any) -> int:
    """Render and write a video in one pass: frames stream into ffmpeg as they are drawn, so
    the encoding runs on another core while the next frames render. ``kw`` as :func:`frames`.
    Returns the number of frames written."""
    import mediapy

    path = _prepare_writer(path)
    if path.suffix.lower() == ".gif":
        fr = frames(gait, fps=fps, **kw)
        write_video(path, fr, fps=fps)
        return len(fr)
    W, H = _check(kw.get("steps", 4), fps, kw.get("speed", 1.0), kw.get("size", (640, 480)),
                  kw.get("renderer", "mujoco"))
    n = 0
    with mediapy.VideoWriter(str(path), (H + H % 2, W + W % 2), fps=fps, codec="h264") as w:
        for fr in iter_frames(gait, fps=fps, **kw):
            w.add_image(_even(fr))
            n += 1
    return n


def view(gait: Any, *, ghost: Any | None = None, speed: float = 1.0,
         max_seconds: float | None = None, controls: ViewerControls | None = None) -> None:
    """Play the periodic gait in a loop in MuJoCo's interactive viewer (``mujoco.viewer``).

    Keys (:data:`VIEW_KEYS`): space pause/play, right arrow one frame forward, up/down
    faster/slower, enter ghost on/off. An overlay shows the step, the phase of leg 0,
    the last gait event and the measures. Blocks until the window is closed (or
    ``max_seconds`` of wall time have passed). Needs a display; raises
    :class:`GLUnavailableError` naming the fix when there is none.
    """
    import time

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise GLUnavailableError(
            "--view needs a display (DISPLAY or WAYLAND_DISPLAY is unset): run it in a desktop "
            "session, under a virtual X server (xvfb-run -a python -m mjgait.run ... --view), or "
            "write a video instead with --render OUT.mp4")
    import mujoco
    import mujoco.viewer

    step = _step_of(gait)
    T = step.step_time_s
    wv = _WalkerView(gait.params)
    pb0 = playback(gait, steps=1, fps=30, speed=1.0)
    wv.pose(pb0.q[0], 0, recolor_model=True)
    import threading

    before = set(threading.enumerate())
    ctl = controls if controls is not None else ViewerControls(speed=speed)
    n_loop = 2  # event flashes of a two-step loop (legs swap every step)
    pb_ev = playback(gait, steps=n_loop, fps=60, speed=1.0)
    flashes = frame_events(gait, pb_ev, fps=60, speed=1.0)
    try:
        handle = mujoco.viewer.launch_passive(wv.model, wv.data, show_left_ui=False, show_right_ui=False,
                                              key_callback=ctl.key)
    except Exception as err:
        raise GLUnavailableError(f"could not open MuJoCo's viewer window: {err}") from err
    with handle as v:
        _side_camera(v.cam)
        t_start = last = time.perf_counter()
        s = 0.0
        while v.is_running():
            now = time.perf_counter()
            if max_seconds is not None and now - t_start > max_seconds:
                break
            s += ctl.advance(now - last)
            last = now
            k = int(s // T)
            kk, ph = np.array([k]), np.array([s / T - k])
            q = _sample(step, kk, ph)[0]
            stance = k % 2
            with v.lock():
                wv.pose(q, stance, recolor_model=True)
                v.cam.lookat[:] = (q[0] + 0.1, 0.0, 0.6)
                scn = v.user_scn
                scn.ngeom = 0
                gq = _sample(_step_of(ghost), kk, ph)[0] if ghost is not None and ctl.ghost else None
                _scn_decorate(scn, q, gait.params, gq, ghost.params if ghost is not None else None,
                              eye=viewer_eye(v.cam))
            i_ev = min(len(flashes) - 1, int(round((s % (n_loop * T)) * 60)))
            if hasattr(v, "set_texts"):  # outside v.lock(): set_texts takes the viewer's lock itself
                v.set_texts(view_texts(gait, ctl, k, float(ph[0]), flashes[i_ev], ghost is not None))
            v.sync()
            time.sleep(1.0 / 60.0)
    # close() only asks the viewer thread to exit; leaving Python before that thread has
    # torn the window down crashed the interpreter (seen under Xvfb), so join it
    for th in set(threading.enumerate()) - before:
        th.join(timeout=10.0)
