"""Test-wide settings."""

import os

# MuJoCo picks its OpenGL backend at import: render off-screen through EGL (Mesa's
# software renderer on a machine without a GPU) unless the caller chose otherwise.
os.environ.setdefault("MUJOCO_GL", "egl")
