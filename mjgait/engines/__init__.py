"""The two engines of the walker, side by side, each with the same shape.

* :mod:`mjgait.engines.base`: the :class:`~mjgait.engines.base.Engine` protocol both
  engines satisfy and the options they share (:class:`~mjgait.engines.base.EngineOptions`);
* :mod:`mjgait.engines.registry`: engines by name (``"analytic"``, ``"mujoco"``);
* :mod:`mjgait.engines.analytic`: the exact hybrid model (dynamics, integrator, engine);
* :mod:`mjgait.engines.mujoco`: the MuJoCo model (model, controller, engine).
"""
