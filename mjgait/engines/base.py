"""What every engine is: the step-map protocol and the options both engines share."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from mjgait.params import WalkerParams
from mjgait.walker.results import StepResult

__all__ = ["Engine", "EngineName", "ENGINE_NAMES", "EngineOptions"]

#: the engines' names
EngineName = Literal["analytic", "mujoco"]
ENGINE_NAMES: tuple[str, ...] = ("analytic", "mujoco")


@dataclass(frozen=True)
class EngineOptions:
    """Model options that both engines apply in the same way.

    heel_margin_m: the heel-strike guard's margin (m): the swing sole must be this far
        ahead of the hip (see :func:`mjgait.walker.sole.heel_strike_allowed`).
    t_max_s: a step that has not reached heel strike by then fails (``no_heel_strike``).
    fall_fraction: the hip below this fraction of the straight leg length is a fall.
    """

    heel_margin_m: float = 0.10
    t_max_s: float = 4.0
    fall_fraction: float = 0.5


class Engine(Protocol):
    """A step map of the walker: from the reduced section state ``v`` (3,) just after a heel
    strike to the one just after the next, legs swapped (see :mod:`mjgait.walker.section`)."""

    name: str
    #: the Newton residual tolerance the step map supports (its smoothness)
    newton_tol: float

    def step(self, v: np.ndarray, params: WalkerParams, *, record: bool = True,
             pushoff_angle_rad: float | None = None) -> StepResult: ...

    # Optional: ``step_many(vs, params, **step_options) -> list[StepResult]`` maps several states
    # (no record) and may run them in parallel; the Floquet Jacobian uses it where an engine has it
    # (see mjgait.gait.shooting.floquet). Results must equal ``[step(v, params, record=False) ...]``.
