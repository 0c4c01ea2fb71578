"""Figures: stick figures through one step (Fig. 2d/e) and angles over the gait cycle (Fig. 3)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def gaits(synthetic_gait):
    return synthetic_gait(0.0), synthetic_gait(22.5, dkfs_deg=12.0, engine="mujoco")


def _read_png(path):
    import matplotlib.image as mpimg

    return mpimg.imread(str(path))


def test_stick_figure_written_and_drawn(tmp_path, gaits):
    from mjgait.viz.plots import stick_figure

    out = stick_figure(list(gaits), tmp_path / "sub" / "stick.png")
    img = _read_png(out)
    assert img.shape[0] > 200 and img.shape[1] > 400
    # both leg colours are present (stance blue, swing orange): some pixels within 0.1 of each
    rgb = img[..., :3]
    for col in ((0.16, 0.42, 0.85), (0.95, 0.50, 0.10)):
        assert (np.abs(rgb - col).max(axis=-1) < 0.1).sum() > 100


def test_stick_snapshots_cover_the_step(gaits):
    from mjgait.viz.plots import stick_snapshots

    g = gaits[0]
    snaps = stick_snapshots(g)
    times = [t for t, _ in snaps]
    assert times[0] == 0.0 and times[-1] == pytest.approx(g.step.step_time_s)
    assert all(b > a for a, b in zip(times[:-1], times[1:], strict=True))
    assert any(name == "knee strike" for _, name in snaps)


def test_angle_plot_written_with_compare(tmp_path, gaits):
    from mjgait.viz.plots import angle_plot

    out = angle_plot(gaits[0], tmp_path / "angles.png", compare=gaits[1])
    img = _read_png(out)
    assert img.shape[0] > img.shape[1] > 300  # three stacked panels
    # the compare curve is drawn in red
    red = (img[..., 0] > 0.7) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    assert red.sum() > 200


def test_angle_plot_marks_pkfs_from_measures(tmp_path, gaits, monkeypatch):
    """The PKFS/ΔKFS label prints the gait's measures (to 0.1 deg)."""
    import matplotlib.axes

    from mjgait.viz.plots import angle_plot

    texts = []
    orig = matplotlib.axes.Axes.text

    def spy(self, x, y, s, *a, **k):
        texts.append(s)
        return orig(self, x, y, s, *a, **k)

    monkeypatch.setattr(matplotlib.axes.Axes, "text", spy)
    g = gaits[1]
    angle_plot(g, tmp_path / "a.png")
    m = g.measures
    want = f"PKFS {m['peak_knee_flexion_deg']:.1f}°  ΔKFS {m['delta_kfs_deg']:.1f}°"
    assert want in texts
