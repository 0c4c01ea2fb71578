"""Playback of a periodic gait: frame times to walker coordinates, the caption, the colours.

A periodic gait is one step repeated: step ``k`` is the step of ``gait.step``
with the legs swapped when ``k`` is odd and shifted forward by ``k`` step lengths.
Physical legs are numbered 0 and 1; leg 0 is the stance leg of step 0.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjgait.viz.common import require_step

RENDERERS = ("mujoco", "stick")
#: leg colours by role (RGBA, 0-1): stance blue, swing orange; the ghost translucent green. One
#: meaning everywhere (the videos, the viewer and the explorer's page, which reads these): the
#: colour says the leg's role, so the legs swap colours at each heel strike. By role rather than
#: by physical leg because the subject, the swing knee's flexion (ΔKFS), belongs to the swing
#: phase: the leg to watch is the one in swing, and one legend holds in every frame.
STANCE_RGBA = (0.16, 0.42, 0.85, 1.0)
SWING_RGBA = (0.95, 0.50, 0.10, 1.0)
GHOST_RGBA = (0.20, 0.80, 0.35, 0.35)
#: the ghost's outline: line radius (m) and depth (m, in front of the walker's near leg)
GHOST_OUTLINE_R, GHOST_OUTLINE_Y = 0.006, -0.3
GHOST_OUTLINE_RGBA = (0.05, 0.55, 0.15, 0.9)
BACKGROUND_RGB = (0.93, 0.93, 0.93)
#: floor distance marks (m): a tick every FLOOR_TICK_M, a longer one with its distance every FLOOR_LABEL_M
FLOOR_TICK_M, FLOOR_LABEL_M = 0.25, 0.5


def floor_label(x_m: float) -> str:
    """The text of the floor mark at ``x_m``: ``0 m``, ``0.5 m``, ``-1 m``."""
    return f"{round(x_m, 2):g} m".replace("-0 m", "0 m")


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
    return require_step(gait, "play back")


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


def _draw_caption_pil(img: np.ndarray, text: str, legend, flash: str | None) -> np.ndarray:
    """:func:`_draw_caption` drawn with PIL on a copy of the whole frame."""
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


@functools.lru_cache(maxsize=16)
def _caption_layer(H: int, W: int, text: str, legend: tuple, flash: str | None):
    """The caption as a per-pixel affine map of the frame, ``out = off + img * gain / 255``, on
    the rows it touches (``r0:r1``): every step of the drawing (translucent boxes, anti-aliased
    text) blends a fixed colour into the pixel, so the whole is affine in the pixel's value;
    ``off`` is the caption drawn on black and ``off + gain`` the caption drawn on white."""
    black = _draw_caption_pil(np.zeros((H, W, 3), np.uint8), text, legend, flash).astype(np.int16)
    white = _draw_caption_pil(np.full((H, W, 3), 255, np.uint8), text, legend, flash).astype(np.int16)
    gain = white - black
    rows = np.nonzero((black != 0).any(axis=(1, 2)) | (gain != 255).any(axis=(1, 2)))[0]
    r0, r1 = (int(rows[0]), int(rows[-1]) + 1) if len(rows) else (0, 0)
    return r0, r1, black[r0:r1].astype(np.uint16), np.clip(gain[r0:r1], 0, 255).astype(np.uint16)


def _draw_caption(img: np.ndarray, text: str, legend: list[tuple[str, tuple]],
                  flash: str | None = None) -> np.ndarray:
    """Draw the caption (top), the colour legend (second line) and an event flash (top right,
    when ``flash``) on an (H, W, 3) uint8 frame; returns a new frame, ``img`` is unchanged.

    The drawing is made once per frame size, text and flash (:func:`_caption_layer`) and
    applied to each frame's top rows with integer arithmetic: within 2 levels of drawing it
    with PIL on every frame, at a tenth of the cost (about 0.1 against 1.3 ms at 640x480)."""
    H, W = img.shape[:2]
    r0, r1, off, gain = _caption_layer(H, W, text, tuple(legend), flash)
    out = np.array(img, dtype=np.uint8, order="C")
    band = out[r0:r1].astype(np.uint16)
    band *= gain
    band += 127
    band //= 255
    band += off
    np.minimum(band, 255, out=band)
    out[r0:r1] = band
    return out
