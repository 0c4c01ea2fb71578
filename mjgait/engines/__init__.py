"""The two engines of the walker, side by side, each with the same shape.

* :mod:`mjgait.engines.base`: the :class:`~mjgait.engines.base.Engine` protocol both
  engines satisfy, what an engine can do (:class:`~mjgait.engines.base.EngineCapabilities`)
  and the options they share (:class:`~mjgait.engines.base.EngineOptions`);
* :mod:`mjgait.engines.registry`: engines by name (``"analytic"``, ``"mujoco"``) and their
  capabilities, read without making them;
* :mod:`mjgait.engines.automaton`: one step as a hybrid automaton (modes, guards, one reset per
  event, the leg swap) and its named margins, the vocabulary both engines' steps share;
* :mod:`mjgait.engines.analytic`: the exact hybrid model (dynamics, integrator, step, engine);
* :mod:`mjgait.engines.mujoco`: the MuJoCo model (model, controller, step, engine).
"""
