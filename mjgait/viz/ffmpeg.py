"""Which ffmpeg mediapy runs: the system's if there is one, else the binary imageio-ffmpeg ships.

mediapy calls the program named by its own setting (``mediapy.set_ffmpeg``), looked up on PATH.
On a machine without a system ffmpeg that lookup fails, so mjgait tells mediapy the full path of
imageio-ffmpeg's binary. It never edits PATH and never runs a binary from a shared folder: a
program on PATH or a fixed temporary path could be planted there by another user.

Importing mediapy costs about two seconds (it imports matplotlib.pyplot), so ``import mjgait``
does not import it: :func:`point_mediapy_at_ffmpeg` runs now if mediapy is already imported, and
otherwise once, right after the first ``import mediapy`` of the process (a finder on
``sys.meta_path`` that waits for that one name and then takes itself off).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import shutil
import sys
from typing import Any

__all__ = ["bundled_ffmpeg", "point_mediapy_at_ffmpeg", "wire_mediapy"]


def bundled_ffmpeg() -> str | None:
    """Absolute path of imageio-ffmpeg's ffmpeg binary, or None without imageio-ffmpeg."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:  # imageio-ffmpeg without a binary for this platform
        return None


def point_mediapy_at_ffmpeg(mediapy: Any) -> None:
    """Tell mediapy the bundled binary's full path, unless a system ffmpeg is on PATH."""
    if shutil.which("ffmpeg") is not None:
        return
    exe = bundled_ffmpeg()
    if exe is not None:
        mediapy.set_ffmpeg(exe)


class _AfterMediapyImport(importlib.abc.MetaPathFinder):
    """Finds nothing itself; for ``mediapy`` it wraps the real loader to configure the module."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname != "mediapy":
            return None
        _unhook()
        spec = None
        for finder in sys.meta_path:  # the finders that would have run without this one
            find = getattr(finder, "find_spec", None)
            spec = find(fullname, path, target) if find is not None else None
            if spec is not None:
                break
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        loader = spec.loader
        run = loader.exec_module

        def exec_module(module: Any) -> None:
            run(module)
            point_mediapy_at_ffmpeg(module)

        loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def _unhook() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _AfterMediapyImport)]


def wire_mediapy() -> None:
    """Configure mediapy now if it is imported, else right after it is (see the module docstring)."""
    if "mediapy" in sys.modules:
        point_mediapy_at_ffmpeg(sys.modules["mediapy"])
    elif not any(isinstance(f, _AfterMediapyImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterMediapyImport())
