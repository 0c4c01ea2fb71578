"""The fast path of the MuJoCo videos: the floor drawn as a box, the caption as a cached layer,
renderers kept between videos, the writer thread of render_video and the quality option.

Speed itself is measured by the benchmark (``mjgait.cli.bench.bench_render``), not here: these
tests check that each shortcut draws what the slow way drew.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from test_render import _walker_pixels, read_mp4


@pytest.fixture(scope="module")
def gl():
    code = "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")))
    if r.returncode != 0:
        pytest.skip(f"no off-screen OpenGL context: {(r.stderr.strip().splitlines() or ['?'])[-1]}")


@pytest.fixture(scope="module")
def gait(synthetic_gait):
    return synthetic_gait(0.0)


# --- caption -------------------------------------------------------------------------------


@pytest.mark.parametrize("flash", [None, "heel strike + toe-off"])
def test_cached_caption_equals_drawing_it_with_pil(flash):
    """The caption applied as a cached affine layer is the PIL drawing of it, to 2 grey levels:
    PIL rounds each of its two blends of a pixel (translucent box, then anti-aliased glyph) to an
    integer, and the layer, measured on black and white frames, rounds once more."""
    from mjgait.viz.playback import _draw_caption, _draw_caption_pil, _legend_items

    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    text = "crouch 22.5°   push-off 40.0 N s   ΔKFS 12.3°   speed 0.85 m/s"
    legend = _legend_items("analytic", "mujoco")
    fast = _draw_caption(img, text, legend, flash)
    slow = _draw_caption_pil(img, text, legend, flash)
    d = np.abs(fast.astype(int) - slow)
    assert d.max() <= 2, d.max()
    assert (d[60:] == 0).all()  # below the caption the frame is untouched
    assert np.abs(slow.astype(int) - img)[:20].mean() > 20  # and there is a caption to compare
    before = img.copy()
    _draw_caption(img, text, legend, flash)
    assert (img == before).all()  # a new frame: the input is left as it was


# --- the floor as a box --------------------------------------------------------------------


def test_floor_box_draws_what_the_infinite_plane_drew(gl, gait):
    """The same frames with MuJoCo's infinite floor plane and with the box that replaces it:
    the checker stays on the ground, with its horizon, whichever whole number of texture
    periods the box moved by (hip x 0, 0.73, 1.4 and -2.6 m: the box moves by 0, 1, 1, -3 m).
    The two are drawn as different triangles, so a pixel on a square's edge may round the
    other way (measured: 1 grey level at most away from the walker); a checker shifted by half
    a period or a lower horizon changes a third of the frame by 40 levels or more."""
    from mjgait.viz.render import playback
    from mjgait.viz.scene import _MujocoRenderer

    pb = playback(gait, steps=1, fps=4)
    box = _MujocoRenderer(gait.params, (320, 240))
    plane = _MujocoRenderer(gait.params, (320, 240), floor_as_box=False)
    try:
        for i, dx in zip((0, 1, 2, 3), (0.0, 0.73, 1.4, -2.6), strict=True):
            q = pb.q[i % len(pb.t)].copy()
            q[0] += dx
            a = box.render(q, 0, None).astype(int)
            b = plane.render(q, 0, None).astype(int)
            d = np.abs(a - b).max(axis=2)
            assert d.mean() < 0.5, (dx, d.mean())
            assert (d > 2).mean() < 0.005, (dx, (d > 2).mean())
    finally:
        box.close()
        plane.close()


# --- renderers kept between videos ---------------------------------------------------------


def test_kept_renderer_draws_the_same_frames(gl, gait, synthetic_gait):
    """A second video of the same walker takes the renderer the first one left, and draws the
    same frames bit for bit, also after a video with a ghost and one of another size."""
    from mjgait.viz import scene
    from mjgait.viz.render import close_renderers, frames

    close_renderers()
    kw = dict(steps=1, fps=4, size=(96, 72), progress=False)
    first = frames(gait, **kw)
    assert len(scene._POOL) == 1
    kept = scene._POOL[0][1]
    frames(gait, ghost=synthetic_gait(22.5), **kw)
    frames(gait, **{**kw, "size": (64, 48)})
    assert any(r is kept for _, r in scene._POOL)
    again = frames(gait, **kw)
    assert (again == first).all()
    close_renderers()
    assert scene._POOL == []
    assert (frames(gait, **kw) == first).all()  # a new renderer, the same frames


def test_a_renderer_in_use_is_not_handed_out_and_other_threads_keep_none(gl, gait):
    """Two videos at once get two renderers. A video rendered in another thread closes its
    renderer there: its GL context stays current in that thread, where no other thread could
    use or close it (EGL_BAD_ACCESS)."""
    import threading

    from mjgait.viz import scene
    from mjgait.viz.render import frames

    scene.close_renderers()
    a = scene.acquire_renderer(gait.params, (64, 48))
    b = scene.acquire_renderer(gait.params, (64, 48))
    assert a is not b
    scene.release_renderer(a)
    scene.release_renderer(b)
    c = scene.acquire_renderer(gait.params, (64, 48))
    assert c is b  # the most recently used
    scene.release_renderer(c)
    scene.close_renderers()
    out = []
    th = threading.Thread(target=lambda: out.append(frames(gait, steps=1, fps=4, size=(64, 48), progress=False)))
    th.start()
    th.join()
    assert len(out) == 1 and scene._POOL == []
    assert (out[0] == frames(gait, steps=1, fps=4, size=(64, 48), progress=False)).all()
    scene.close_renderers()


def test_iter_frames_yields_a_new_array_each_frame(gl, gait):
    from mjgait.viz.render import frames, iter_frames

    kw = dict(steps=1, fps=4, size=(96, 72), progress=False)
    kept = list(iter_frames(gait, **kw))
    assert len({id(f) for f in kept}) == len(kept)
    assert (np.stack(kept) == frames(gait, **kw)).all()


# --- render_video: the writer thread -------------------------------------------------------


def test_render_video_writes_every_frame_in_order(gl, tmp_path, gait):
    """The MP4 of render_video holds the frames of frames(), in order: each decoded frame is
    nearest its own source frame (H.264 at qp 20 is lossy, but by far less than the change
    from one frame to the next), with the mean error below 8 grey levels as for write_video."""
    from mjgait.viz.render import frames, render_video

    kw = dict(steps=1, fps=8, size=(160, 120), progress=False)
    src = frames(gait, **kw).astype(int)
    n = render_video(tmp_path / "v.mp4", gait, **kw)
    back, fps, _ = read_mp4(tmp_path / "v.mp4")
    assert n == len(src) == len(back) and fps == pytest.approx(8)
    err = np.array([[np.abs(b.astype(int) - s).mean() for s in src] for b in back])
    assert (err.argmin(axis=1) == np.arange(n)).all()
    assert err.diagonal().mean() < 8


def test_writer_error_is_raised_and_leaves_no_file(tmp_path, gait, monkeypatch):
    """An encoder that fails part way (here on the third frame, in the writer thread) fails
    render_video with its error, and no partial video is left behind."""
    import mediapy

    from mjgait.viz import render

    calls = []

    def add_image(self, image):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("encoder died")

    monkeypatch.setattr(mediapy.VideoWriter, "add_image", add_image)
    with pytest.raises(RuntimeError, match="encoder died"):
        render.render_video(tmp_path / "v.mp4", gait, steps=1, fps=8, size=(64, 48), renderer="stick",
                            progress=False)
    assert list(tmp_path.iterdir()) == []
    assert len(calls) == 3  # nothing more was written after the error


# --- quality -------------------------------------------------------------------------------


def test_unknown_quality_is_refused(gait):
    from mjgait.viz.render import frames

    with pytest.raises(ValueError, match="quality"):
        frames(gait, steps=1, fps=4, size=(64, 48), quality="best", progress=False)


def test_high_quality_draws_the_same_walker_with_smoother_edges(gl, gait):
    """``quality="high"`` (4x multisampling, finer tessellation) shows the same walker, its edges
    blended with the grey background: pixels of a leg colour washed out by grey (saturation 15
    to 60), which a frame without multisampling has none of (measured: 0 against about 10 % of
    the walker's pixels at 160x120)."""
    from mjgait.viz.render import frames

    def blended(img):
        f = img.astype(int)
        s = f.max(axis=2) - f.min(axis=2)
        return int(((s > 15) & (s <= 60)).sum())

    kw = dict(steps=1, fps=2, size=(160, 120), progress=False)
    fast, high = frames(gait, **kw)[0], frames(gait, quality="high", **kw)[0]
    mf, mh = _walker_pixels(fast), _walker_pixels(high)
    assert (mf & mh).sum() > 0.8 * mf.sum()
    assert blended(fast) <= 0.01 * mf.sum() < 0.05 * mf.sum() < blended(high), (blended(fast), blended(high))
