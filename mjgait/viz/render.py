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

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

if "mujoco" not in sys.modules and sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Iterator  # noqa: E402

from mjgait.infra.outputs import atomic_path  # noqa: E402
from mjgait.viz.overlay import ViewerControls, frame_events, view_texts, viewer_eye  # noqa: E402
from mjgait.viz.playback import (  # noqa: E402,F401  (re-exported: the public API of videos)
    GHOST_OUTLINE_RGBA,
    GHOST_RGBA,
    RENDERERS,
    STANCE_RGBA,
    SWING_RGBA,
    Playback,
    _draw_caption,
    _legend_items,
    _sample,
    _step_of,
    aligned,
    caption,
    caption_values,
    n_frames,
    playback,
)
from mjgait.viz.scene import (  # noqa: E402,F401
    QUALITIES,
    GLUnavailableError,
    _MujocoRenderer,
    _scn_decorate,
    _side_camera,
    _WalkerView,
    acquire_renderer,
    check_quality,
    close_renderers,
    probe_gl,
    release_renderer,
)
from mjgait.viz.stick import _StickRenderer  # noqa: E402
from mjgait.walker.geometry import segment_points  # noqa: E402

__all__ = [
    "frames", "iter_frames", "render_video", "write_video", "caption", "caption_values", "playback",
    "Playback", "GLUnavailableError", "probe_gl", "view", "STANCE_RGBA", "SWING_RGBA", "GHOST_RGBA",
    "RENDERERS", "QUALITIES", "close_renderers",
]


# --- frames and video ----------------------------------------------------------------------


def _check(steps, fps, speed, size, renderer, quality="fast") -> tuple[int, int]:
    if renderer not in RENDERERS:
        raise ValueError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
    check_quality(quality)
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
                progress: bool = True, quality: str = "fast") -> Iterator[np.ndarray]:
    """The frames of :func:`frames` one at a time ((H, W, 3) uint8 each, a new array each), as
    they are rendered."""
    W, H = _check(steps, fps, speed, size, renderer, quality)
    pb = playback(gait, steps=int(steps), fps=fps, speed=speed)
    gq = aligned(ghost, pb) if ghost is not None else None
    ghost_params = ghost.params if ghost is not None else None
    if renderer == "stick":
        x_all = pb.q[:, 0] if gq is None else np.concatenate([pb.q[:, 0], gq[:, 0]])
        r = _StickRenderer(gait.params, (W, H), (float(x_all.min()), float(x_all.max())), ghost_params)
        draw = lambda i: r.render(pb.q[i], None if gq is None else gq[i])  # noqa: E731
    else:
        r = acquire_renderer(gait.params, (W, H), ghost_params, quality=quality)
        # the points of every frame in one vectorised call (per frame it was 0.7 ms of 50)
        pts = segment_points(pb.q, gait.params)
        gpts = segment_points(gq, ghost_params) if gq is not None else None

        def draw(i: int) -> np.ndarray:
            return r.render(pb.q[i], int(pb.stance_leg[i]), None if gq is None else gq[i],
                            pts={k: v[i] for k, v in pts.items()},
                            ghost_pts=None if gpts is None else {k: v[i] for k, v in gpts.items()})
    text = caption(gait)
    legend = _legend_items(getattr(gait, "engine", "?"), getattr(ghost, "engine", "ghost") if ghost else None)
    flashes = frame_events(gait, pb, fps=fps, speed=speed)
    todo: Any = range(len(pb.t))
    if progress:  # tqdm.auto only for a bar: in a notebook without ipywidgets its import warns
        from tqdm.auto import tqdm

        todo = tqdm(todo, desc=f"rendering ({renderer})", unit="frame", leave=False)
    try:
        for i in todo:
            yield _draw_caption(draw(i), text, legend, flashes[i])
    finally:
        if renderer == "stick":
            r.close()
        else:
            release_renderer(r)


def frames(gait: Any, *, steps: int = 4, fps: float = 30, size: tuple[int, int] = (640, 480),
           speed: float = 1.0, ghost: Any | None = None, renderer: str = "mujoco",
           progress: bool = True, quality: str = "fast") -> np.ndarray:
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
    quality : ``"fast"`` or ``"high"`` (``renderer="mujoco"`` only): ``"high"`` adds 4x
        anti-aliasing and the model's finer tessellation, about twice as slow on a software
        renderer (:data:`mjgait.viz.scene.QUALITIES`).

    Returns
    -------
    (N, H, W, 3) uint8 array, N = round(steps * step_time * fps / speed).
    """
    W, H = _check(steps, fps, speed, size, renderer, quality)
    n = n_frames(gait, steps=int(steps), fps=fps, speed=speed)
    out = np.empty((n, H, W, 3), dtype=np.uint8)
    for i, fr in enumerate(iter_frames(gait, steps=steps, fps=fps, size=size, speed=speed, ghost=ghost,
                                       renderer=renderer, progress=progress, quality=quality)):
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


#: x264 preset of the MP4 videos (see :func:`_h264_options`)
H264_PRESET = "veryfast"


def _h264_options(shape: tuple[int, int]) -> dict[str, Any]:
    """Encoder options of mediapy's writer for an H.264 video of ``shape`` (H, W): mediapy's own
    quantiser (qp 20 up to 640x480, 28 above) at x264's ``veryfast`` preset, which encoded the
    walker's frames in half the CPU time of the default ``medium`` (5.4 against 10 ms a frame
    at 640x480) for a file 3 % larger; a fixed qp keeps the picture quality the same."""
    return {"qp": 20 if shape[0] * shape[1] <= 640 * 480 else 28, "ffmpeg_args": ["-preset", H264_PRESET]}


def write_video(path: str | os.PathLike, frames: np.ndarray, *, fps: float) -> Path:
    """Write (N, H, W, 3) uint8 frames as an H.264 MP4 (or a GIF, by the suffix) with mediapy."""
    import mediapy

    path = _prepare_writer(path)
    fr = np.asarray(frames)
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            mediapy.write_video(str(tmp), fr, fps=fps, codec="gif")
        else:
            fr = _even(fr)
            mediapy.write_video(str(tmp), fr, fps=fps, codec="h264", **_h264_options(fr.shape[1:3]))
    return path


#: frames waiting for the writer thread of :func:`render_video` (0: write in the rendering thread)
WRITE_AHEAD = 2


def _write_all(writer: Any, frames: Iterator[np.ndarray], ahead: int) -> int:
    """``writer.add_image`` every frame of ``frames``, in a second thread when ``ahead`` > 0:
    a frame of 640x480 is 0.9 MB through a 64 kB pipe, so writing it waits for ffmpeg to read
    it, and the thread lets the next frame render meanwhile. An error on either side stops
    both and is raised here. Returns the number of frames written."""
    if ahead <= 0:
        n = 0
        for fr in frames:
            writer.add_image(_even(fr))
            n += 1
        return n
    import queue
    import threading

    todo: queue.Queue = queue.Queue(maxsize=ahead)
    failed: list[BaseException] = []
    written = [0]

    def run() -> None:
        while (fr := todo.get()) is not None:
            if not failed:
                try:
                    writer.add_image(fr)
                    written[0] += 1
                except BaseException as err:  # handed to the rendering thread, raised there
                    failed.append(err)

    th = threading.Thread(target=run, name="mjgait-video-writer", daemon=True)
    th.start()
    try:
        for fr in frames:
            if failed:
                break
            todo.put(_even(fr))
    finally:
        todo.put(None)  # the writer takes everything before it, so this never blocks for long
        th.join()
    if failed:
        raise failed[0]
    return written[0]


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
                  kw.get("renderer", "mujoco"), kw.get("quality", "fast"))
    with atomic_path(path) as tmp:  # an interrupted render leaves no broken video behind
        shape = (H + H % 2, W + W % 2)
        with mediapy.VideoWriter(str(tmp), shape, fps=fps, codec="h264", **_h264_options(shape)) as w:
            return _write_all(w, iter_frames(gait, fps=fps, **kw), WRITE_AHEAD)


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
            "session, under a virtual X server (xvfb-run -a python -m mjgait.cli.run ... --view), or "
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
