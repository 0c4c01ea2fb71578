"""Legible videos: the leg behind stays visible where the legs cross, and the floor's distance
marks carry their numbers (stick figure and MuJoCo), on the synthetic gait of tests/conftest.py."""

from __future__ import annotations

import numpy as np
import pytest
from test_render_fast import gl  # noqa: F401 - the fixture that skips without an OpenGL context


def _crossed(gait) -> np.ndarray:
    """A configuration of ``gait``'s first step with the swing leg exactly over the stance leg."""
    q = gait.step.q[len(gait.step.q) // 3].copy()
    q[4:6] = q[2:4]
    return q


def _hue_pixels(img: np.ndarray, rgba, tol: float) -> int:
    """Pixels within ``tol`` (sum of channel differences, 0-255 scale) of the colour ``rgba``."""
    return int((np.abs(img.astype(float) - np.array(rgba[:3]) * 255).sum(axis=2) < tol).sum())


def _orange(img: np.ndarray) -> int:
    """Pixels of an orange hue (red well above blue, green between): the swing colour, lit or shaded."""
    f = img.astype(int)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    return int(((r - b > 60) & (g > b) & (r > g)).sum())


def test_stick_swing_leg_shows_where_it_crosses_the_stance_leg(synthetic_gait):
    """The swing leg is drawn under the stance leg; with the legs on top of each other its dashed
    centre line still shows (a 320x240 frame, measured: about 100 pixels of the swing colour with
    the line, 0 without it)."""
    from mjgait.viz.playback import SWING_RGBA
    from mjgait.viz.stick import _StickRenderer

    g = synthetic_gait()
    q = _crossed(g)
    r = _StickRenderer(g.params, (320, 240), (q[0] - 1, q[0] + 1))
    try:
        img = r.render(q, None)
        shown = _hue_pixels(img, SWING_RGBA, 60)
        r.lines["sw_through"].set_visible(False)
        hidden = _hue_pixels(r.render(q, None), SWING_RGBA, 60)
    finally:
        r.close()
    assert shown > 50 and hidden < 10, (shown, hidden)


def test_stick_floor_numbers_every_half_metre(synthetic_gait):
    from mjgait.viz.stick import _StickRenderer

    g = synthetic_gait()
    r = _StickRenderer(g.params, (320, 240), (0.0, 2.0))
    try:
        labels = {t.get_text(): t.get_position()[0] for t in r.ax.texts}
    finally:
        r.close()
    for x in (-0.5, 0.0, 0.5, 1.0, 1.5, 2.0):
        text = f"{x:g} m"
        assert text in labels and labels[text] == pytest.approx(x), text


def test_mujoco_far_leg_shows_where_it_crosses_the_near_leg(gl, synthetic_gait, monkeypatch):  # noqa: F811
    """Leg 1 is drawn behind leg 0 (the legs apart in depth); with the legs crossed exactly, the far
    leg (here in swing, orange) shows by its centre line drawn in front. The same frame without
    the line (radius 0) shows far less orange: the near leg hides the far one but for its edges
    and its foot."""
    from mjgait.viz import scene

    g = synthetic_gait()
    q = _crossed(g)
    r = scene._MujocoRenderer(g.params, (320, 240))
    try:
        with_line = _orange(r.render(q, 0, None).copy())
        monkeypatch.setattr(scene, "FAR_LINE_R", 0.0)
        without = _orange(r.render(q, 0, None).copy())
    finally:
        r.close()
    # measured at 320x240: about 400 orange pixels with the line, 180 without (the far leg's edges and
    # foot); 100 more leaves room for the renderer's rounding and still needs the line
    assert with_line > without + 100, (with_line, without)


def test_mujoco_floor_numbers_under_the_half_metre_marks(gl, synthetic_gait):  # noqa: F811
    """Each thick floor mark (every 0.5 m) has its distance written under it: dark text pixels
    within a label's half width of where the mark's near end is seen, on the rows below it."""
    from mjgait.viz import scene

    g = synthetic_gait()
    q = g.step.q[0].copy()
    q[0] = 0.0
    W, H = 640, 480
    r = scene._MujocoRenderer(g.params, (W, H))
    try:
        img = r.render(q, 0, None).copy()
        cam = r.renderer.scene.camera[0]
        xs = np.array([-0.5, 0.0, 0.5, 1.0])
        uv = scene.project(cam, np.column_stack([xs, np.full(4, scene.FLOOR_LABEL_Y), np.zeros(4)]), (W, H))
    finally:
        r.close()
    dark = (img.astype(int).max(axis=2) < 70)
    for x, (u, v) in zip(xs, uv, strict=True):
        assert 0 < u < W and 0 < v < H - 10, (x, u, v)
        box = dark[int(v) + 2:int(v) + 2 + H // 30 + 4, max(0, int(u) - 30):int(u) + 30]
        # a label of 3-6 characters at 16 px (measured: 50-90 dark pixels); the checker floor and the
        # marks end above these rows, so without the labels there are none
        assert box.sum() > 20, (x, box.sum())
