"""What every engine is: the step-map protocol and the options both engines share."""

from __future__ import annotations

import multiprocessing
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable, ClassVar, Literal, Protocol, Sequence, TypeVar

import numpy as np

from mjgait.walker.params import WalkerParams
from mjgait.walker.results import StepResult

__all__ = ["Engine", "EngineName", "ENGINE_NAMES", "EngineCapabilities", "EngineOptions", "RECORD_FREE",
           "RECORD_EXACT", "RECORD_DIFFERS", "map_threads", "parallel_threads"]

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


#: recording modes (:attr:`EngineCapabilities.recording`): a recorded step is the unrecorded one bit
#: for bit and costs nothing more ("free"), is the same but costs more ("exact"), or may differ
RECORD_FREE, RECORD_EXACT, RECORD_DIFFERS = "free", "exact", "differs"


@dataclass(frozen=True)
class EngineCapabilities:
    """What an engine's step map can do: the solver, the walk and the studies ask here, never
    an engine's name.

    newton_tol: the Newton residual the step map supports (its smoothness).
    floquet_at_residual: :func:`mjgait.gait.solve.solve_gait` forms the Floquet Jacobian at the
        first Newton iterate of this residual (None: the solver's default,
        ``mjgait.gait.solve.FLOQUET_AT_RESIDUAL``).
    recording: :data:`RECORD_FREE`, :data:`RECORD_EXACT` or :data:`RECORD_DIFFERS` (see there):
        whether the solver may keep a recorded Newton map as the gait's step.
    step_many: the engine has ``step_many(vs, params, **step_options) -> list[StepResult]``, the
        unrecorded maps of several states (maybe in parallel), equal to the serial ones.
    shared_step_maps: the engine has ``share_step_maps(folder)``, a context in which its steps
        come from and go to a folder that the processes of a sweep share.
    step_options: the keyword options of ``step`` beyond ``record`` (e.g. ``pushoff_angle_rad``,
        ``floor_m``, ``start``, ``swing_floor_contact``, ``pushoff_duration_s``).
    floquet_one_sided: where the gait search starts with a Jacobian estimate, Newton maps each iterate
        together with its forward differences and the Floquet Jacobian is one-sided unless the map's
        smoothness is in doubt (:mod:`mjgait.gait.onesided`): for a map whose cost is what a gait costs.
    seeded_by: the engine whose periodic gait (fixed point and Jacobian) starts this engine's
        gait search at the same parameters (:func:`mjgait.gait.continuation.find_gait`); None:
        the engine continues from its own nominal gait.
    knee_stop_rules: the swing knee's stop rules (``WalkerParams.knee_stop``) the step map
        implements (:mod:`mjgait.engines.contact_rules`).
    smooth_map: the step map is smooth to round-off between the borders it reports (no contact
        switching inside a step that a margin does not name), so branch continuation may take
        forward differences at its nodes (:class:`mjgait.gait.arclength.MapProblem` ``smooth``).
    """

    newton_tol: float
    floquet_at_residual: float | None = None
    recording: str = RECORD_DIFFERS
    step_many: bool = False
    shared_step_maps: bool = False
    step_options: frozenset[str] = frozenset()
    floquet_one_sided: bool = False
    seeded_by: str | None = None
    knee_stop_rules: frozenset[str] = frozenset({"lock"})
    smooth_map: bool = False

    def supports(self, option: str) -> bool:
        """Whether ``step`` takes the keyword option ``option``."""
        return option in self.step_options


class Engine(Protocol):
    """A step map of the walker: from the reduced section state ``v`` (3,) just after a heel
    strike to the one just after the next, legs swapped (see :mod:`mjgait.walker.section`).

    What it can do beyond ``step`` is declared in :attr:`capabilities` (a class attribute, so
    that it can be read without making the engine: :func:`mjgait.engines.registry.engine_capabilities`).
    """

    name: str
    capabilities: ClassVar[EngineCapabilities]
    #: ``capabilities.newton_tol``
    newton_tol: float

    def step(self, v: np.ndarray, params: WalkerParams, *, record: bool = True, **step_options) -> StepResult: ...

    def initial_guess(self, params: WalkerParams) -> np.ndarray: ...


_T = TypeVar("_T")
_R = TypeVar("_R")
_POOL: ThreadPoolExecutor | None = None
_POOL_PID = 0  # the process that made _POOL (a forked child has its object but not its threads)
_POOL_LOCK = threading.Lock()


def parallel_threads(*, interactive: bool = False) -> int:
    """Threads an engine may use for independent step maps (e.g. the Floquet perturbations).

    ``MJGAIT_THREADS`` (an integer) sets it; otherwise the cores this process may run on, at
    most 2, but 1 inside a worker process (a sweep's local pool or a Dask worker already keeps
    every core busy with one process each) and 1 on a one-core machine. ``interactive``: a worker
    process that answers one request at a time while a user waits (the explorer's) counts the cores
    as a main process does: its maps are the only work most of the time.
    """
    env = os.environ.get("MJGAIT_THREADS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            return 1
    if multiprocessing.parent_process() is not None and not interactive:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, min(2, cores))


def map_threads(fn: Callable[[_T], _R], items: Sequence[_T], threads: int | None = None) -> list[_R]:
    """``[fn(x) for x in items]``, on ``threads`` threads (default :func:`parallel_threads`) where that
    is more than 1.

    ``fn`` must be thread-safe and release the GIL for most of its work (compiled code with
    ``nogil``) to gain anything; the results are in the order of ``items`` and are the same as
    the serial ones (each call is independent)."""
    n = parallel_threads() if threads is None else max(1, int(threads))
    if n < 2 or len(items) < 2:
        return [fn(x) for x in items]
    global _POOL, _POOL_PID
    with _POOL_LOCK:
        if _POOL is None or _POOL_PID != os.getpid() or _POOL._max_workers != n:  # noqa: SLF001
            _POOL = ThreadPoolExecutor(max_workers=n, thread_name_prefix="mjgait-map")
            _POOL_PID = os.getpid()
        pool = _POOL
    return list(pool.map(fn, items))
