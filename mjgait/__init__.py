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


# mediapy is pointed at imageio-ffmpeg's binary by full path when the system has no ffmpeg;
# PATH is left alone (mjgait.viz.ffmpeg says why).
from mjgait.viz.ffmpeg import wire_mediapy as _wire_mediapy  # noqa: E402

_wire_mediapy()

__all__ = ["WalkerParams", "ParamError", "find_gait", "PeriodicGait", "__version__"]
from mjgait._version import __version__  # noqa: E402

#: the public names, imported on first use: ``import mjgait`` stays light (a command's own
#: modules then import numpy and numba where Ctrl-C is one line, see mjgait.cli)
_LAZY = {"PeriodicGait": "mjgait.gait.periodic", "find_gait": "mjgait.gait.continuation",
         "ParamError": "mjgait.walker.params", "WalkerParams": "mjgait.walker.params"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mjgait' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
