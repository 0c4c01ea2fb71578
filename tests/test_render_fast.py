"""The fast path of the videos: the caption drawn once and applied as a cached layer.

Speed itself is measured by the benchmark (``mjgait.bench.bench_render``), not here: these
tests check that each shortcut draws what the slow way drew.
"""

from __future__ import annotations

import numpy as np
import pytest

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
