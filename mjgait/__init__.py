"""mjgait: the planar passive-knee walker of "How crouch gait can dynamically induce stiff-knee gait".

Two engines, one walker: an exact hybrid model (``engine="analytic"``) and a MuJoCo
model (``engine="mujoco"``), with a shooting solver for periodic gaits, the paper's
outcome measures, its studies, and rendering::

    from mjgait import WalkerParams, find_gait
    gait = find_gait(WalkerParams(crouch_deg=22.5), engine="analytic")
    gait.measures["delta_kfs_deg"], gait.stable
"""

import os as _os
import sys as _sys

# MuJoCo fixes its OpenGL backend when first imported: render head-less through EGL
# unless the user chose a backend (MUJOCO_GL) before importing mjgait.
if _sys.platform.startswith("linux") and "mujoco" not in _sys.modules:
    _os.environ.setdefault("MUJOCO_GL", "egl")


def _wire_ffmpeg() -> None:
    """Make imageio-ffmpeg's bundled ffmpeg the ``ffmpeg`` on PATH when the system has none, so
    that ``mediapy.show_video``/``write_video`` work without a system ffmpeg.

    The binary is linked as ``ffmpeg`` into a private folder that is appended to PATH
    (cheaper than importing mediapy here); where no link can be made, mediapy is told directly.
    """
    import shutil

    if shutil.which("ffmpeg") is not None:
        return
    try:
        import imageio_ffmpeg
    except ImportError:  # video extras missing: nothing to wire
        return
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    try:
        import hashlib
        import tempfile
        from pathlib import Path

        tag = hashlib.sha1(exe.encode()).hexdigest()[:12]  # one folder per binary (per environment)
        link = Path(tempfile.gettempdir()) / f"mjgait-ffmpeg-{_os.getuid()}-{tag}" / "ffmpeg"
        link.parent.mkdir(parents=True, exist_ok=True)
        if not link.exists():
            link.symlink_to(exe)
        _os.environ["PATH"] = _os.environ.get("PATH", "") + _os.pathsep + str(link.parent)
    except OSError:
        import mediapy

        mediapy.set_ffmpeg(exe)


_wire_ffmpeg()

from mjgait.gait.periodic import PeriodicGait  # noqa: E402
from mjgait.gait.shooting import find_gait  # noqa: E402
from mjgait.params import ParamError, WalkerParams  # noqa: E402

__all__ = ["WalkerParams", "ParamError", "find_gait", "PeriodicGait", "__version__"]
from mjgait._version import __version__  # noqa: E402
