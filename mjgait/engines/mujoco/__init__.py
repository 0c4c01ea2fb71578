"""The walker in MuJoCo: model (MJCF built from the parameters), controller (gait events), engine.

:data:`CAPABILITIES` is what its step map can do (:class:`mjgait.engines.base.EngineCapabilities`),
declared here so that it can be read without loading MuJoCo.
"""

from mjgait.engines.base import RECORD_FREE, EngineCapabilities

__all__ = ["CAPABILITIES"]

#: The map is smooth to ~1e-10 (solver tolerance, sub-step localisation), so Newton asks for 1e-9.
#: The Floquet Jacobian is formed at the iterate of residual 1e-6: the map's noise (~1e-10) over
#: the difference step (1e-6) makes the central differences good to ~1e-4, far coarser than the
#: O(1e-6) change of the Jacobian between there and the fixed point. Recording changes neither the
#: result (bit-exact) nor the cost (~1 %). A gait search starts from the analytic gait. A map costs what
#: a gait costs, so Newton and Floquet take the one-sided path of :mod:`mjgait.gait.onesided`.
CAPABILITIES = EngineCapabilities(
    newton_tol=1e-9,
    floquet_at_residual=1e-6,
    recording=RECORD_FREE,
    step_many=True,
    shared_step_maps=True,
    step_options=frozenset({"pushoff_angle_rad", "floor_m", "start", "swing_floor_contact", "pushoff_duration_s"}),
    floquet_one_sided=True,
    seeded_by="analytic",
    knee_stop_rules=frozenset({"lock", "unilateral"}),
)
