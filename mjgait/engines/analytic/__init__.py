"""The exact hybrid model of the walker (the TMT method): dynamics, integrator, engine.

:data:`CAPABILITIES` is what its step map can do (:class:`mjgait.engines.base.EngineCapabilities`),
declared here so that it can be read without loading the engine.
"""

from mjgait.engines.base import RECORD_EXACT, EngineCapabilities

__all__ = ["CAPABILITIES"]

#: the exact step map is smooth to round-off (Newton converges to 1e-11); a recorded step is the
#: unrecorded one bit for bit, at the cost of 3 right-hand sides per integration step; between its
#: events and borders nothing switches, so continuation may difference it one-sidedly (smooth_map)
CAPABILITIES = EngineCapabilities(
    newton_tol=1e-11,
    recording=RECORD_EXACT,
    step_many=True,
    step_options=frozenset({"pushoff_angle_rad", "floor_m", "start", "gravity_scale", "hip_held", "until"}),
    knee_stop_rules=frozenset({"lock", "unilateral"}),
    smooth_map=True,
)
