"""mjgait: the planar passive-knee walker of "How crouch gait can dynamically induce stiff-knee gait".

Two engines, one walker: an exact hybrid model (``engine="analytic"``) and a MuJoCo
model (``engine="mujoco"``), with a shooting solver for periodic gaits, the paper's
outcome measures, its studies, and rendering.
"""

from .params import ParamError, WalkerParams

__all__ = ["WalkerParams", "ParamError"]
__version__ = "0.1.0"
