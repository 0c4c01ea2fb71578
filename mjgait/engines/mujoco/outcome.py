"""What one MuJoCo step found (:class:`StepOutcome`), filled by the gait controller."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mjgait.walker.results import Status

__all__ = ["StepOutcome"]


@dataclass
class StepOutcome:
    """What :meth:`GaitController.run_step` found. Times in s from the step's start.

    ``qpos_end``/``qvel_end`` (8,): the MuJoCo state at the end (``settle_steps``
    after the push-off step); ``t_end``: its time; ``t_heel_strike``: the localised
    time of the sole's floor crossing (push-off and collision start there).
    ``rec_t`` (n,), ``rec_qpos``/``rec_qvel`` (n, 8): the recorded trajectory.
    """

    status: str = Status.OK
    reason: str = ""
    events: list[tuple[str, float]] = field(default_factory=list)
    t_knee_strike: float | None = None
    t_toe: float | None = None
    t_heel_strike: float = float("nan")
    t_end: float = float("nan")
    knee_locked_by_impact: bool = False
    heel_contact_x: float = float("nan")
    qpos_end: np.ndarray | None = None
    qvel_end: np.ndarray | None = None
    qacc_end: np.ndarray | None = None
    energy_J: dict[str, float] = field(default_factory=dict)
    rec_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rec_qpos: np.ndarray = field(default_factory=lambda: np.zeros((0, 8)))
    rec_qvel: np.ndarray = field(default_factory=lambda: np.zeros((0, 8)))
    n_steps: int = 0
    n_unlocalised: int = 0
    #: the step's margins (mjgait.engines.automaton.MARGIN_KEYS)
    margins: dict[str, float] = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

