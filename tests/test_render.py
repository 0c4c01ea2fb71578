"""Video frames of a gait: playback sampling, caption, stick and MuJoCo renderers, MP4 writing.

The tests run on a synthetic, kinematically consistent gait (stance foot rolling
on its arc, a smooth swing knee bump): they check the rendering, not the physics,
and stay fast (no gait search).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mjgait.walker.params import WalkerParams

REPO = Path(__file__).resolve().parents[1]


def read_mp4(path) -> tuple[np.ndarray, float, float]:
    """(frames (N, H, W, 3) uint8, fps, container duration s) through imageio-ffmpeg.

    Not mediapy.read_video: it passes ``-vsync``, which the ffmpeg 9 binary of
    imageio-ffmpeg 0.8 no longer accepts.
    """
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    fr = np.stack([np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in gen])
    return fr, float(meta["fps"]), float(meta["duration"])


@pytest.fixture(scope="module")
def gait(synthetic_gait):
    return synthetic_gait(0.0)


@pytest.fixture(scope="module")
def crouch_gait(synthetic_gait):
    return synthetic_gait(22.5, dkfs_deg=12.0)


# --- playback sampling ------------------------------------------------------------


def test_playback_frame_count_and_periodic_shift(gait):
    from mjgait.viz.render import playback

    pb = playback(gait, steps=3, fps=30, speed=1.0)
    T, L = gait.step.step_time_s, gait.step.step_length_m
    assert len(pb.t) == round(3 * T * 30)
    # step k is the step shifted by k step lengths, legs swapped on odd steps
    i = int(np.searchsorted(pb.t, 1.5 * T))
    k = pb.step_index[i]
    assert k == 1 and pb.stance_leg[i] == 1
    tau = pb.t[i] - T
    x_ref = np.interp(tau, gait.step.t, gait.step.q[:, 0]) + L
    assert abs(pb.q[i, 0] - x_ref) < 1e-12
    # hip moves forward monotonically across step boundaries (within 1 mm)
    assert np.all(np.diff(pb.q[:, 0]) > -1e-3)


def test_playback_speed_scales_duration(gait):
    from mjgait.viz.render import playback

    n1 = len(playback(gait, steps=2, fps=20, speed=1.0).t)
    n2 = len(playback(gait, steps=2, fps=20, speed=0.5).t)
    assert abs(n2 - 2 * n1) <= 1


# --- caption ----------------------------------------------------------------------


def test_caption_numbers_equal_measures(crouch_gait):
    from mjgait.viz.render import caption

    text = caption(crouch_gait)
    m = crouch_gait.measures
    nums = {k: float(v) for k, v in re.findall(r"(crouch|push-off|ΔKFS|speed) (-?[\d.]+)", text)}
    # the caption rounds to its printed precision: 0.1 deg, 0.1 N s, 0.01 m/s
    assert nums["crouch"] == pytest.approx(crouch_gait.params.crouch_deg, abs=0.05)
    assert nums["push-off"] == pytest.approx(crouch_gait.params.pushoff_Ns, abs=0.05)
    assert nums["ΔKFS"] == pytest.approx(m["delta_kfs_deg"], abs=0.05)
    assert nums["speed"] == pytest.approx(m["speed_m_s"], abs=0.005)


# --- stick renderer (no GL) ----------------------------------------------------------


def _walker_pixels(img: np.ndarray) -> np.ndarray:
    """Mask of saturated (leg-coloured) pixels: the background, floor and text are grey."""
    f = img.astype(int)
    return (f.max(axis=2) - f.min(axis=2)) > 60


def test_stick_frames_shape_differ_and_walker_visible(gait):
    from mjgait.viz.render import frames

    fr = frames(gait, steps=1, fps=10, size=(160, 120), renderer="stick", progress=False)
    assert fr.dtype == np.uint8 and fr.shape[1:] == (120, 160, 3)
    assert len(fr) == round(gait.step.step_time_s * 10)
    diffs = [np.abs(fr[i + 1].astype(int) - fr[i]).mean() for i in range(len(fr) - 1)]
    assert min(diffs) > 0.05, diffs
    # the camera tracks the hip: leg pixels stay in the middle third of the width
    mask = _walker_pixels(fr[0])
    assert mask.sum() > 50
    cols = np.nonzero(mask.any(axis=0))[0]
    assert 160 * 0.2 < cols.mean() < 160 * 0.8


def test_stick_ghost_adds_pixels(gait, crouch_gait):
    from mjgait.viz.render import frames

    a = frames(gait, steps=1, fps=5, size=(160, 120), renderer="stick", progress=False)
    b = frames(gait, steps=1, fps=5, size=(160, 120), renderer="stick", ghost=crouch_gait, progress=False)
    assert a.shape == b.shape
    assert np.abs(a.astype(int) - b).mean() > 0.1


def test_stick_renderer_works_without_gl(tmp_path):
    """In a fresh interpreter with MUJOCO_GL set to nonsense, the stick renderer still writes an MP4."""
    out = tmp_path / "stick.mp4"
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from conftest import make_synthetic_gait as synthetic_gait\n"
        "from mjgait.viz.render import frames, write_video\n"
        "fr = frames(synthetic_gait(), steps=1, fps=8, size=(96, 64), renderer='stick', progress=False)\n"
        "write_video(%r, fr, fps=8)\n"
    ) % (str(Path(__file__).parent), str(out))
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0


def test_bad_gl_backend_error_names_the_fix():
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from conftest import make_synthetic_gait as synthetic_gait\n"
        "from mjgait.viz.render import frames, GLUnavailableError\n"
        "try:\n"
        "    frames(synthetic_gait(), steps=1, fps=5, size=(64, 48), progress=False)\n"
        "except GLUnavailableError as e:\n"
        "    print('MSG', e); sys.exit(3)\n"
    ) % str(Path(__file__).parent)
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 3, r.stdout + r.stderr
    assert "MUJOCO_GL" in r.stdout and "--renderer stick" in r.stdout


# --- MP4 ----------------------------------------------------------------------------


def test_mp4_readable_with_expected_frames_and_duration(tmp_path, gait):
    from mjgait.viz.render import frames, write_video

    fps = 10
    fr = frames(gait, steps=1, fps=fps, size=(96, 64), renderer="stick", progress=False)
    path = tmp_path / "g.mp4"
    write_video(path, fr, fps=fps)
    back, fps_back, duration = read_mp4(path)
    assert len(back) == len(fr)
    assert back.shape[1:3] == (64, 96)
    assert fps_back == pytest.approx(fps)
    # container duration = frames / fps, to one frame
    assert duration == pytest.approx(len(fr) / fps, abs=1.0 / fps)
    # H.264 is lossy: mean absolute error below 8 grey levels
    assert np.abs(back.astype(int) - fr).mean() < 8


# --- MuJoCo renderer (needs an OpenGL context) ------------------------------------


def _gl_available() -> str | None:
    """None when an off-screen GL context can be made, else the reason (tested in a subprocess)."""
    code = "import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")))
    return None if r.returncode == 0 else (r.stderr.strip().splitlines() or ["unknown"])[-1]


@pytest.fixture(scope="module")
def gl():
    why = _gl_available()
    if why:
        pytest.skip(f"no off-screen OpenGL context (install libegl1 libgl1-mesa-dri or set MUJOCO_GL): {why}")


def test_mujoco_frames_walker_visible_and_moving(gl, gait):
    from mjgait.viz.render import frames

    fr = frames(gait, steps=1, fps=6, size=(160, 120), progress=False)
    assert fr.shape[1:] == (120, 160, 3) and len(fr) == round(gait.step.step_time_s * 6)
    diffs = [np.abs(fr[i + 1].astype(int) - fr[i]).mean() for i in range(len(fr) - 1)]
    assert min(diffs) > 0.05, diffs
    for f in fr:
        mask = _walker_pixels(f)
        mask[: 120 // 8] = False  # the caption's colour legend
        assert mask.sum() > 50
        # the camera tracks the hip: the coloured legs stay in the middle of the frame and
        # span the walker's height (about 1 m of the 2.1 m the camera shows: > 30 % of the rows)
        rows, cols = np.nonzero(mask)
        assert 160 * 0.3 < cols.mean() < 160 * 0.7
        assert rows.max() - rows.min() > 0.3 * 120


def test_mujoco_ghost_changes_frames(gl, gait, crouch_gait):
    from mjgait.viz.render import frames

    a = frames(gait, steps=1, fps=3, size=(96, 72), progress=False)
    b = frames(gait, steps=1, fps=3, size=(96, 72), ghost=crouch_gait, progress=False)
    assert np.abs(a.astype(int) - b).mean() > 0.1


def test_frame_count_and_duration_in_mujoco_mp4(gl, tmp_path, gait):
    from mjgait.viz.render import frames, write_video

    fr = frames(gait, steps=1, fps=5, size=(64, 48), progress=False)
    path = tmp_path / "m.mp4"
    write_video(path, fr, fps=5)
    back, fps_back, duration = read_mp4(path)
    assert len(back) == len(fr) == round(gait.step.step_time_s * 5)
    assert fps_back == pytest.approx(5)
    assert duration == pytest.approx(len(fr) / 5, abs=1.0 / 5)


# --- command-line options ------------------------------------------------------------


def _args(*argv: str):
    import argparse

    from mjgait.cli.render_options import add_render_args

    p = argparse.ArgumentParser()
    add_render_args(p)
    return p.parse_args(list(argv))


@pytest.mark.parametrize("argv, fragment", [
    (("--size", "640by480"), "WxH"),
    (("--size", "8x8"), "out of range"),
    (("--fps", "0"), "--fps"),
    (("--fps", "nan"), "--fps"),
    (("--speed", "-1"), "--speed"),
    (("--steps", "0"), "--steps"),
    (("--render", "out.avi"), ".mp4"),
    (("--plot", "fig.jpg"), ".png"),  # PNG, SVG and PDF are figures; JPEG is not
    (("--export", "x.txt"), ".csv or .mot"),
    (("--osim", "walker.xml"), ".osim"),
    (("--osim", "/no/such/dir/w.osim"), "does not exist"),
    (("--stick", "/no/such/dir/s.png"), "does not exist"),
])
def test_validate_rejects_bad_values(argv, fragment):
    from mjgait.cli.render_options import validate_render_args

    msg = validate_render_args(_args(*argv))
    assert msg is not None and fragment in msg and "\n" not in msg


def test_validate_rejects_unwritable_path(tmp_path):
    from mjgait.cli.render_options import validate_render_args

    if os.geteuid() == 0:
        pytest.skip("root can write anywhere")
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert "not writable" in validate_render_args(_args("--plot", str(d / "a.png")))
    finally:
        d.chmod(0o700)


def test_validate_accepts_defaults_and_good_paths(tmp_path):
    from mjgait.cli.render_options import validate_render_args

    assert validate_render_args(_args()) is None
    assert validate_render_args(_args("--render", str(tmp_path / "a.mp4"), "--renderer", "stick",
                                      "--size", "320x240", "--export", str(tmp_path / "a.mot"))) is None


def test_view_without_display_fails_clearly(monkeypatch):
    from mjgait.cli.render_options import validate_render_args

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    msg = validate_render_args(_args("--view"))
    assert msg and "display" in msg and "--render" in msg


def test_handle_writes_every_output_with_stick_renderer(tmp_path, gait, crouch_gait):
    from mjgait.cli.render_options import handle_render_args

    args = _args("--render", str(tmp_path / "v.mp4"), "--renderer", "stick", "--steps", "2", "--fps", "10",
                 "--size", "120x90", "--ghost", "--stick", str(tmp_path / "s.png"),
                 "--plot", str(tmp_path / "p.png"), "--export", str(tmp_path / "e.csv"),
                 "--osim", str(tmp_path / "w.osim"))
    handle_render_args(args, gait, compare_gait=crouch_gait, ghost_gait=crouch_gait)
    for name in ("v.mp4", "s.png", "p.png", "e.csv", "w.osim"):
        assert (tmp_path / name).stat().st_size > 0, name
    fr, fps, _ = read_mp4(tmp_path / "v.mp4")
    assert len(fr) == round(2 * gait.step.step_time_s * 10) and fps == pytest.approx(10)


def test_view_plays_under_xvfb():
    """mujoco.viewer opens, plays the gait with a ghost for 2 s and closes cleanly (exit 0)."""
    import shutil

    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run not installed (Debian: apt-get install xvfb xauth)")
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from conftest import make_synthetic_gait as synthetic_gait\n"
        "from mjgait.viz.render import view\n"
        "view(synthetic_gait(), ghost=synthetic_gait(22.5), max_seconds=2)\n"
        "print('VIEW OK')\n"
    ) % str(Path(__file__).parent)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-c", code],
                       env=env, capture_output=True, text=True, timeout=90)
    assert r.returncode == 0 and "VIEW OK" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]


def test_caption_numbers_equal_json_measures_of_a_real_gait():
    """On a solved analytic gait, the caption prints the numbers of ``run``'s results JSON."""
    from mjgait.cli.run import gait_json
    from mjgait.gait.continuation import find_gait
    from mjgait.viz.render import caption

    g = find_gait(WalkerParams(crouch_deg=10.0), engine="analytic")
    assert g.periodic, g.reason
    js = gait_json(g)
    nums = {k: float(v) for k, v in re.findall(r"(crouch|push-off|ΔKFS|speed) (-?[\d.]+)", caption(g))}
    # printed precision: 0.1 deg, 0.1 N s, 0.01 m/s
    assert nums["crouch"] == pytest.approx(js["params"]["crouch_deg"], abs=0.05)
    assert nums["push-off"] == pytest.approx(js["params"]["pushoff_Ns"], abs=0.05)
    assert nums["ΔKFS"] == pytest.approx(js["delta_kfs_deg"], abs=0.05)
    assert nums["speed"] == pytest.approx(js["speed_m_s"], abs=0.005)


def test_failed_gait_is_refused_with_its_status():
    from mjgait.viz.render import frames

    bad = SimpleNamespace(step=None, periodic=False, status="fall", reason="hip below the floor",
                          params=WalkerParams(), measures={}, engine="analytic")
    with pytest.raises(ValueError, match="fall"):
        frames(bad, renderer="stick", progress=False)


def test_event_flashes_follow_the_events(synthetic_gait):
    """Knee strike, toe pivot and heel strike (+ toe-off) each flash from their time on, every step."""
    from mjgait.viz.overlay import EVENT_FLASH_S, frame_events
    from mjgait.viz.render import playback

    g = synthetic_gait()
    T = g.step.step_time_s
    g.step.events = [("knee_peak", 0.2 * T), ("knee_strike", 0.5 * T), ("toe", 0.7 * T), ("heel_strike", T)]
    pb = playback(g, steps=2, fps=20)
    ev = frame_events(g, pb, fps=20, speed=1.0)
    for k in (0, 1):
        for frac, label in ((0.5, "knee strike"), (0.7, "stance toe pivot")):
            t = (k + frac) * T
            i = int(np.searchsorted(pb.t, t))  # the first frame at or after the event
            assert ev[i] == label, (k, frac, ev[i])
            assert ev[i - 1] != label  # not before it
            j = int(np.searchsorted(pb.t, t + EVENT_FLASH_S + 0.06))
            assert j >= len(ev) or ev[j] != label  # gone after the flash
    assert ev[int(np.searchsorted(pb.t, T)) + 1] == "heel strike + toe-off"
    assert "knee peak" not in ev and None in ev


def test_legend_names_roles_and_stance_colour_follows_the_stance_leg(synthetic_gait):
    """The legend says stance leg / swing leg; in both steps the stance-coloured pixels sit over the
    stance foot's contact (the colours follow the role, so the legend is true in every frame)."""
    from mjgait.viz.render import STANCE_RGBA, _legend_items, frames, playback
    from mjgait.walker.geometry import segment_points

    assert [x[0] for x in _legend_items("mujoco", None)] == ["stance leg (mujoco)", "swing leg"]
    g = synthetic_gait()
    W, H = 320, 240
    fr = frames(g, steps=2, fps=10, size=(W, H), renderer="stick", progress=False)
    pb = playback(g, steps=2, fps=10)
    blue = np.array(STANCE_RGBA[:3]) * 255
    for i in (2, len(fr) // 2 + 2):  # the same phase of step 0 (leg 0 in stance) and step 1 (leg 1)
        mask = np.abs(fr[i].astype(float) - blue).sum(axis=2) < 60
        mask[: H // 6] = False  # the legend's swatch
        cols = np.nonzero(mask.any(axis=0))[0]
        # the camera centres hip_x + 0.1 m and shows 1.6 * W/H m: the stance ankle's x in pixels
        ankle = segment_points(pb.q[i], g.params)["ankle_st"][0]
        view_w = 1.6 * W / H
        x_px = (ankle - (pb.q[i, 0] + 0.1 - view_w / 2)) / view_w * W
        assert abs(np.median(cols) - x_px) < 0.12 * W, (i, np.median(cols), x_px)


def test_stick_ghost_outline_visible_when_it_coincides(synthetic_gait):
    """A ghost identical to the walker still shows: its outline is drawn on top."""
    from mjgait.viz.render import GHOST_OUTLINE_RGBA, frames

    g = synthetic_gait()
    fr = frames(g, steps=1, fps=5, size=(320, 240), renderer="stick", ghost=synthetic_gait(), progress=False)
    green = np.array(GHOST_OUTLINE_RGBA[:3]) * 255
    for f in fr:
        near = np.abs(f.astype(float) - green).sum(axis=2) < 90
        near[:40] = False  # the legend
        assert near.sum() > 30


def test_viewer_keys_change_the_playback():
    """Space pauses, right arrow steps one frame while paused, up/down change the speed, enter the ghost."""
    from mjgait.viz.overlay import ViewerControls

    c = ViewerControls(speed=1.0)
    assert c.advance(0.5) == pytest.approx(0.5)
    c.key(265)
    assert c.speed == 2.0 and c.advance(0.5) == pytest.approx(1.0)
    c.key(264), c.key(264)
    assert c.speed == 0.5
    c.key(32)
    assert c.paused and c.advance(0.5) == 0.0
    c.key(262), c.key(262)
    assert c.paused and c.advance(0.5) == pytest.approx(2 * c.FRAME_S) and c.advance(0.5) == 0.0
    c.key(32)
    assert not c.paused
    assert c.ghost
    c.key(257)
    assert not c.ghost
    c.key(ord("A"))  # other keys are the viewer's own
    assert (c.paused, c.speed, c.ghost) == (False, 0.5, False)


def test_view_help_documents_the_keys():
    from mjgait.cli.run import build_parser

    text = " ".join(build_parser().format_help().split())
    for key in ("space", "right arrow", "up/down arrow", "enter"):
        assert key in text, key
