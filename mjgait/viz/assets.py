"""Regenerate the small images the README shows: ``python -m mjgait.viz.assets renders``.

Writes into the given folder (``make renders``):

* ``walker.png``: MuJoCo frames of the upright (0°) and the crouch (22.5°) gait side by
  side, at the instant of peak swing knee flexion, the analytic gait as a translucent ghost;
* ``stick.png``: stick figures through one step of both gaits (the paper's Fig. 2d/e);
* ``angles.png``: thigh, knee and shank angles over the gait cycle, crouch over upright (Fig. 3);
* ``walk.gif``: two steps of the crouch gait as stick figures (320x240, 12 frames/s).

Each file stays well under 500 kB (checked). Without an OpenGL context ``walker.png``
is drawn with the stick renderer and a note says so.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["main", "MAX_BYTES"]

MAX_BYTES = 500_000
CROUCH_DEG = 22.5


def _pkfs_frame_index(gait, fps: float) -> int:
    """Frame (of a one-step playback at ``fps``) nearest the peak swing knee flexion."""
    step = gait.step
    knee = step.q[:, 4] - step.q[:, 5]
    t_pk = float(step.t[int(np.argmax(knee))] - step.t[0])
    return int(round(t_pk * fps))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjgait.viz.assets", description=__doc__.split("\n")[0])
    ap.add_argument("out", nargs="?", default="renders", help="output folder (default renders)")
    ap.add_argument("--engine", choices=("mujoco", "analytic"), default="mujoco",
                    help="engine of the rendered walker (default mujoco; the ghost is the analytic gait)")
    args = ap.parse_args(argv)

    import mediapy

    from mjgait.gait.continuation import find_gait
    from mjgait.viz import render
    from mjgait.viz.plots import angle_plot, stick_figure
    from mjgait.walker.params import WalkerParams

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ana = {c: find_gait(WalkerParams(crouch_deg=c), engine="analytic") for c in (0.0, CROUCH_DEG)}
    main_g = ana if args.engine == "analytic" else {
        c: find_gait(WalkerParams(crouch_deg=c), engine=args.engine) for c in (0.0, CROUCH_DEG)}
    for c, g in list(ana.items()) + list(main_g.items()):
        if not g.periodic:
            print(f"render_assets: no periodic {g.engine} gait at crouch {c:g}: {g.status} {g.reason}",
                  file=sys.stderr)
            return 1
    written = []

    # walker.png: two MuJoCo frames side by side at peak swing knee flexion
    renderer = "mujoco" if render.probe_gl() is None else "stick"
    if renderer == "stick":
        print("render_assets: no OpenGL context; walker.png drawn with the stick renderer", file=sys.stderr)
    fps = 30
    tiles = []
    for c in (0.0, CROUCH_DEG):
        ghost = ana[c] if args.engine != "analytic" else None
        fr = render.frames(main_g[c], steps=1, fps=fps, size=(400, 360), ghost=ghost, renderer=renderer,
                           progress=False)
        tiles.append(fr[min(_pkfs_frame_index(main_g[c], fps), len(fr) - 1)])
    mediapy.write_image(str(out / "walker.png"), np.concatenate(tiles, axis=1))
    written.append(out / "walker.png")

    written.append(stick_figure([ana[0.0], ana[CROUCH_DEG]], out / "stick.png"))
    written.append(angle_plot(ana[0.0], out / "angles.png", compare=ana[CROUCH_DEG]))

    fr = render.frames(ana[CROUCH_DEG], steps=2, fps=12, size=(320, 240), renderer="stick", progress=False)
    written.append(render.write_video(out / "walk.gif", fr, fps=12))

    for p in written:
        size = p.stat().st_size
        print(f"render_assets: wrote {p} ({size / 1000:.0f} kB)")
        if size > MAX_BYTES:
            print(f"render_assets: {p} is over {MAX_BYTES // 1000} kB", file=sys.stderr)
            return 1
    print(f"render_assets: done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
