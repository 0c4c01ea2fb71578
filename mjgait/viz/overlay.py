"""Overlays of the walker's videos and viewer: event flashes, the viewer's keys and its text.

:func:`frame_events` gives the caption flash of each video frame (knee strike, the
stance foot's toe pivot, heel strike with the trailing leg's toe-off);
:class:`ViewerControls` holds the interactive viewer's state as its keys
(:data:`VIEW_KEYS`) change it; :func:`view_texts` is the viewer's overlay.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["EVENT_LABELS", "EVENT_FLASH_S", "frame_events", "VIEW_KEYS", "ViewerControls", "view_texts",
           "viewer_eye"]


#: gait events marked in videos as they happen: event name -> caption flash
EVENT_LABELS = {"knee_strike": "knee strike", "toe": "stance toe pivot", "heel_strike": "heel strike + toe-off"}
#: how long (s of video) an event's flash stays on
EVENT_FLASH_S = 0.4


def frame_events(gait: Any, pb: Any, *, fps: float, speed: float) -> list[str | None]:
    """The event flash of each frame of ``pb`` (an EVENT_LABELS text, or None).

    An event at step time ``tau`` of step ``k`` happens at ``k * T + tau``; its flash
    shows on the frames of the next ``EVENT_FLASH_S`` seconds of video (``speed`` times
    as much simulated time). The heel strike that ends step ``k`` is also the trailing
    leg's toe-off that starts step ``k + 1``.
    """
    step = gait.step
    T = step.step_time_s
    steps = int(pb.step_index.max()) + 1 if len(pb.t) else 0
    times = sorted((k * T + min(tau, T), EVENT_LABELS[name]) for k in range(steps)
                   for name, tau in step.events if name in EVENT_LABELS)
    window = EVENT_FLASH_S * speed
    out: list[str | None] = []
    for t in pb.t:
        hit = [label for te, label in times if 0.0 <= t - te < window]
        out.append(hit[-1] if hit else None)
    return out


#: keys of the interactive viewer (GLFW key codes) and what they do
VIEW_KEYS = (("space", "pause / play"), ("right arrow", "one frame (1/30 s) forward while paused"),
             ("up / down arrow", "faster / slower (x2, x0.5)"), ("enter", "ghost on / off"))
_KEY_SPACE, _KEY_ENTER, _KEY_RIGHT, _KEY_DOWN, _KEY_UP = 32, 257, 262, 264, 265


class ViewerControls:
    """State of the interactive viewer, changed by its keys (:data:`VIEW_KEYS`) from the viewer thread."""

    FRAME_S = 1.0 / 30.0

    def __init__(self, *, speed: float = 1.0, ghost: bool = True) -> None:
        self.paused, self.speed, self.ghost, self.pending_s = False, float(speed), ghost, 0.0

    def key(self, keycode: int) -> None:
        if keycode == _KEY_SPACE:
            self.paused = not self.paused
        elif keycode == _KEY_RIGHT:
            self.paused, self.pending_s = True, self.pending_s + self.FRAME_S
        elif keycode == _KEY_UP:
            self.speed = min(8.0, self.speed * 2.0)
        elif keycode == _KEY_DOWN:
            self.speed = max(1.0 / 32.0, self.speed * 0.5)
        elif keycode == _KEY_ENTER:
            self.ghost = not self.ghost

    def advance(self, wall_dt: float) -> float:
        """Simulated seconds to add for ``wall_dt`` of wall time (the single steps included)."""
        dt, self.pending_s = self.pending_s, 0.0
        return dt + (0.0 if self.paused else wall_dt * self.speed)


def view_texts(gait: Any, ctl: ViewerControls, k: int, phase: float, flash: str | None, has_ghost: bool):
    """The viewer's overlay: phase (top left), measures (bottom left), keys (bottom right)."""
    import mujoco

    F, G = mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos
    pct = 50.0 * phase if k % 2 == 0 else 50.0 + 50.0 * phase
    state = "paused" if ctl.paused else f"x{ctl.speed:g}"
    top = (f"step {k + 1}\nleg 0: {'stance' if k % 2 == 0 else 'swing'}, {pct:.0f} % of its cycle\n"
           f"{state}   ghost {'on' if ctl.ghost and has_ghost else 'off'}" + (f"\n{flash}" if flash else ""))
    from mjgait.viz.playback import caption_values

    v = caption_values(gait)
    m = gait.measures
    meas = (f"engine {getattr(gait, 'engine', '?')}\ncrouch {v['crouch_deg']:.1f} deg\n"
            f"push-off {v['pushoff_Ns']:.1f} N s\nspeed {v['speed_m_s']:.3f} m/s\n"
            f"dKFS {v['delta_kfs_deg']:.2f} deg\nPKFS at {m.get('peak_knee_flexion_pct', float('nan')):.1f} %")
    keys = "\n".join(f"{a}: {b}" for a, b in VIEW_KEYS)
    return [(F, G.mjGRID_TOPLEFT, top, None), (F, G.mjGRID_BOTTOMLEFT, meas, None),
            (F, G.mjGRID_BOTTOMRIGHT, keys, None)]


def viewer_eye(cam) -> np.ndarray:
    """Position of a free MjvCamera's eye (m): lookat minus distance along the view direction."""
    az, el = math.radians(cam.azimuth), math.radians(cam.elevation)
    fwd = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return np.array(cam.lookat) - cam.distance * fwd
