"""Rendering options of ``mjgait run``: videos, figures, export, OpenSim model, interactive viewer.

:mod:`mjgait.cli.run` calls, in this order::

    add_render_args(parser)                  # while building the parser
    msg = validate_render_args(args)         # before any simulation; a one-line error or None
    handle_render_args(args, gait, compare_gait=None, ghost_gait=None, prog="mjgait run")   # after the gait is found

``handle_render_args`` writes the outputs and reports each on stderr (stdout
stays for the measures table and ``--json -``). A rendering failure that the
user must fix (no OpenGL context: :class:`mjgait.viz.render.GLUnavailableError`)
reaches :func:`mjgait.cli.common.run_command`: one line, exit 3.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any

# MuJoCo fixes its OpenGL backend when it is first imported: choose EGL (head-less) unless
# the user set MUJOCO_GL, before the engines import mujoco (see mjgait.viz.render)
if "mujoco" not in sys.modules and sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")

__all__ = ["add_render_args", "validate_render_args", "handle_render_args", "parse_size"]

VIDEO_SUFFIXES = (".mp4", ".gif")
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
EXPORT_SUFFIXES = (".csv", ".mot")
OSIM_SUFFIXES = (".osim",)
MAX_SIZE = 3840  # pixels per side
MAX_STEPS = 200
MAX_FPS = 240.0
#: a step's duration bound for sizing a video before the gait is solved (s; the studied gaits take ~1 s)
MAX_STEP_TIME_S = 2.0
#: frames x pixels of one video at most (about 2 min of 1080p at 30 fps)
MAX_VIDEO_PIXELS = 8e9


def add_render_args(parser: argparse.ArgumentParser) -> None:
    """Add the rendering options to ``parser`` (values are checked by :func:`validate_render_args`)."""
    g = parser.add_argument_group("rendering (video, figures, export)")
    g.add_argument("--render", metavar="OUT.mp4", default=None,
                   help="write an H.264 video of the periodic gait (.mp4; .gif also works)")
    g.add_argument("--steps", type=int, default=4, metavar="N",
                   help=f"steps in the video, 1 <= N <= {MAX_STEPS} (default 4; a step is half a gait cycle)")
    g.add_argument("--fps", type=float, default=30.0, metavar="FPS",
                   help=f"video frames per second, 0 < FPS <= {MAX_FPS:g} (default 30)")
    g.add_argument("--size", default="640x480", metavar="WxH",
                   help=f"video size in pixels, 16..{MAX_SIZE} each (default 640x480)")
    g.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="playback speed, 1 = real time, 0.25 = four times slower (0 < X <= 100; default 1)")
    g.add_argument("--ghost", action="store_true",
                   help="draw the other engine's gait (the analytic one under --engine mujoco) as a "
                        "translucent second walker, in step")
    g.add_argument("--renderer", choices=("mujoco", "stick"), default="mujoco",
                   help="mujoco: MuJoCo off-screen through OpenGL (EGL, honours MUJOCO_GL); "
                        "stick: matplotlib stick figures, no OpenGL needed (default mujoco)")
    g.add_argument("--quality", choices=("fast", "high"), default="fast",
                   help="MuJoCo video look: fast (default; no anti-aliasing, coarser tessellation, "
                        "~80 frames/s at 640x480 on 2 CPU cores) or high (4x anti-aliasing, ~40 frames/s)")
    g.add_argument("--stick", metavar="FILE.png|.svg|.pdf", default=None,
                   help="stick figures through one step, like the paper's Fig. 2d/e")
    g.add_argument("--plot", metavar="FILE.png|.svg|.pdf", default=None,
                   help="thigh, knee and shank angles over the gait cycle, like the paper's Fig. 3 "
                        "(both engines with --compare)")
    g.add_argument("--export", metavar="FILE.csv|FILE.mot", default=None,
                   help="one gait cycle's hip, knee, thigh and shank angles at 101 points (0-100 %%), "
                        "as CSV or an OpenSim .mot motion file")
    g.add_argument("--osim", metavar="FILE.osim", default=None,
                   help="the walker (its parameters) as an OpenSim model whose coordinates are the "
                        ".mot columns of --export")
    g.add_argument("--view", action="store_true",
                   help="play the gait in a loop in MuJoCo's interactive viewer (needs a display); keys: "
                        "space pause/play, right arrow one frame forward, up/down arrow faster/slower, "
                        "enter ghost on/off; an overlay shows the phase and the measures")


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); ValueError with the allowed form otherwise."""
    parts = str(text).lower().replace("×", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ValueError(f"--size must be WxH in pixels, e.g. 640x480, got {text!r}")
    w, h = (int(p) for p in parts)
    if not (16 <= w <= MAX_SIZE and 16 <= h <= MAX_SIZE):
        raise ValueError(f"--size {w}x{h} is out of range: each side must be 16..{MAX_SIZE} pixels")
    return w, h


def _path_problem(opt: str, path: str, suffixes: tuple[str, ...]) -> str | None:
    ext = os.path.splitext(path)[1].lower()
    if ext not in suffixes:
        return f"{opt}: {path!r} must end in {' or '.join(suffixes)}"
    from mjgait.infra.outputs import probe_output

    return probe_output(path, opt)  # opens a file beside it for writing: /proc/x.png fails here


def validate_render_args(args: argparse.Namespace) -> str | None:
    """A one-line error message for the first bad rendering option, or None.

    Checked before any simulation: ``--size``, ``--fps``, ``--speed``, ``--steps`` ranges,
    the output paths (suffix, existing writable directory), and, when ``--render`` uses
    the MuJoCo renderer, that an OpenGL context can be made (the message names the fix);
    ``--view`` needs a display.
    """
    try:
        parse_size(args.size)
    except ValueError as e:
        return str(e)
    if not (math.isfinite(args.fps) and 0 < args.fps <= MAX_FPS):
        return f"--fps must be in (0, {MAX_FPS:g}] frames/s, got {args.fps:g}"
    if not (math.isfinite(args.speed) and 0 < args.speed <= 100):
        return f"--speed must be in (0, 100] (1 = real time), got {args.speed:g}"
    if not 1 <= args.steps <= MAX_STEPS:
        return f"--steps must be in 1..{MAX_STEPS}, got {args.steps}"
    if args.render is not None:
        w, h = parse_size(args.size)
        frames = args.steps * MAX_STEP_TIME_S * args.fps / args.speed
        if frames * w * h > MAX_VIDEO_PIXELS:
            return (f"--render: up to {frames:.0f} frames of {w}x{h} = {frames * w * h:.3g} pixels, more than "
                    f"{MAX_VIDEO_PIXELS:.3g}: fewer --steps, a lower --fps, a higher --speed or a smaller --size")
    for opt, path, suffixes in (("--render", args.render, VIDEO_SUFFIXES),
                                ("--stick", args.stick, FIGURE_SUFFIXES),
                                ("--plot", args.plot, FIGURE_SUFFIXES),
                                ("--export", args.export, EXPORT_SUFFIXES),
                                ("--osim", getattr(args, "osim", None), OSIM_SUFFIXES)):
        if path is not None:
            msg = _path_problem(opt, path, suffixes)
            if msg:
                return msg
    if args.view and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return ("--view needs a display (DISPLAY is unset): run it in a desktop session or under "
                "xvfb-run -a, or write a video with --render OUT.mp4")
    if args.render is not None and args.renderer == "mujoco":
        from mjgait.viz.render import probe_gl

        msg = probe_gl()
        if msg:
            return msg
    return None


def _say(prog: str, msg: str) -> None:
    print(f"{prog}: {msg}", file=sys.stderr, flush=True)


def _ghost_for(gait: Any, compare_gait: Any | None, ghost_gait: Any | None, prog: str) -> Any | None:
    """The ghost: given, else the compare gait of the other engine, else solved here."""
    if ghost_gait is not None:
        return ghost_gait
    if compare_gait is not None and compare_gait.engine != gait.engine:
        return compare_gait
    from mjgait.gait.continuation import find_gait

    other = "analytic" if gait.engine != "analytic" else "mujoco"
    _say(prog, f"--ghost: finding the {other} gait")
    g = find_gait(gait.params, engine=other)
    if not g.periodic:
        _say(prog, f"--ghost: no periodic {other} gait ({g.status}: {g.reason}); rendering without a ghost")
        return None
    return g


def handle_render_args(args: argparse.Namespace, gait: Any, *, compare_gait: Any | None = None,
                       ghost_gait: Any | None = None, prog: str = "mjgait run") -> None:
    """Write the requested outputs for the periodic ``gait``.

    ``compare_gait`` (``--compare``: the other engine's gait) is overlaid in ``--plot``,
    drawn as a second row in ``--stick``, and used as the ghost. ``ghost_gait`` overrides
    the ghost; without either, ``--ghost`` solves the other engine's gait here. ``prog`` starts
    each line said on stderr.
    """
    from mjgait.viz import render

    wants_ghost = args.ghost and (args.render is not None or args.view)
    ghost = _ghost_for(gait, compare_gait, ghost_gait, prog) if wants_ghost else None
    if args.render is not None:
        t0 = time.perf_counter()
        size = parse_size(args.size)
        n = render.render_video(args.render, gait, steps=args.steps, fps=args.fps, size=size,
                                speed=args.speed, ghost=ghost, renderer=args.renderer,
                                quality=getattr(args, "quality", "fast"))
        _say(prog, f"wrote {args.render} ({n} frames, {n / args.fps:.2f} s, {size[0]}x{size[1]}, "
             f"{args.renderer}{', ghost ' + ghost.engine if ghost is not None else ''}) "
             f"in {time.perf_counter() - t0:.1f} s")
    if args.stick is not None:
        from mjgait.viz.plots import stick_figure

        gaits = [gait] + ([compare_gait] if compare_gait is not None else [])
        stick_figure(gaits, args.stick)
        _say(prog, f"wrote {args.stick}")
    if args.plot is not None:
        from mjgait.viz.plots import angle_plot

        angle_plot(gait, args.plot, compare=compare_gait)
        _say(prog, f"wrote {args.plot}")
    if args.export is not None:
        from mjgait.viz.export import export_cycle

        export_cycle(gait, args.export)
        _say(prog, f"wrote {args.export} (101 rows, one gait cycle)")
    if getattr(args, "osim", None) is not None:
        from mjgait.viz.opensim_model import write_osim

        write_osim(gait.params, args.osim)
        _say(prog, f"wrote {args.osim} (OpenSim model, 7 bodies, coordinates as the .mot columns)")
    if args.view:
        render.view(gait, ghost=ghost, speed=args.speed)
