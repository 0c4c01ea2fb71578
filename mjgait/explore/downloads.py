"""The explorer's downloads: the gait cycle (CSV, OpenSim ``.mot``), the OpenSim model, a short video.

Each is written by the package's own writer (:func:`mjgait.viz.export.export_cycle`,
:func:`mjgait.viz.opensim_model.write_osim`, :func:`mjgait.viz.render.render_video`) into a
temporary folder and handed to the page as bytes. The page's figures are saved by plotly.js
in the browser (PNG and SVG), so they need nothing here.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["KINDS", "file_name", "cycle_bytes", "osim_bytes", "gait_video", "VIDEO"]

#: download name -> (suffix, media type)
KINDS = {
    "cycle.csv": (".csv", "text/csv"),
    "cycle.mot": (".mot", "text/plain"),
    "walker.osim": (".osim", "application/xml"),
    "gait.mp4": (".mp4", "video/mp4"),
}
#: the video: two steps (one gait cycle) at 25 frames/s, 480x360: about 30 frames, a second or
#: two of rendering in a worker, short enough to wait for on the page
VIDEO = {"steps": 2, "fps": 25, "size": (480, 360)}


def file_name(kind: str, crouch_deg: float, pushoff_Ns: float, hip_k_Nm_per_rad: float) -> str:
    """``mjgait_crouch22.5_pushoff40_hipk0_cycle.csv``: what the browser saves the download as."""
    stem, suffix = kind.rsplit(".", 1)
    return f"mjgait_crouch{crouch_deg:g}_pushoff{pushoff_Ns:g}_hipk{hip_k_Nm_per_rad:g}_{stem}.{suffix}"


def _written(write, suffix: str) -> bytes:
    with tempfile.TemporaryDirectory(prefix="mjgait-explore-") as d:
        path = Path(d) / f"out{suffix}"
        write(path)
        return path.read_bytes()


def cycle_bytes(gait: Any, suffix: str) -> bytes:
    """One gait cycle of ``gait`` (101 points) as CSV or ``.mot`` (``suffix``), by export_cycle."""
    from mjgait.viz.export import export_cycle

    return _written(lambda p: export_cycle(gait, p), suffix)


def osim_bytes(params: Any) -> bytes:
    """The OpenSim model of the walker ``params`` (the ``.mot``'s coordinates), by write_osim."""
    from mjgait.viz.opensim_model import write_osim

    return _written(lambda p: write_osim(params, p, name="mjgait_walker"), ".osim")


def gait_video(crouch_deg: float, pushoff_Ns: float, hip_k_Nm_per_rad: float, renderer: str = "mujoco"
               ) -> dict[str, Any]:
    """An MP4 of the analytic gait at one point (a worker's job): ``{"mp4": bytes, "renderer",
    "time_s"}``. ``renderer="mujoco"`` falls back to the stick figure where there is no OpenGL."""
    from mjgait.gait.continuation import find_gait
    from mjgait.viz.render import GLUnavailableError, render_video
    from mjgait.walker.params import WalkerParams

    t0 = time.perf_counter()
    g = find_gait(WalkerParams(crouch_deg=crouch_deg, pushoff_Ns=pushoff_Ns, hip_k_Nm_per_rad=hip_k_Nm_per_rad),
                  engine="analytic")
    if not g.periodic:
        raise ValueError(f"no periodic gait to film here ({g.status})")

    def write(path: Path, how: str) -> None:
        render_video(path, g, renderer=how, progress=False, **VIDEO)

    try:
        data = _written(lambda p: write(p, renderer), ".mp4")
    except GLUnavailableError:
        renderer = "stick"
        data = _written(lambda p: write(p, renderer), ".mp4")
    return {"mp4": data, "renderer": renderer, "time_s": time.perf_counter() - t0}
