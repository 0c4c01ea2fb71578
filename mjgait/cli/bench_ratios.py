"""The benchmark's MuJoCo ratios: the bare ``mj_step`` loop they are measured in, and samples timed each
beside a bare loop of its own (this machine's speed moves by a third within minutes, so a ratio to a bare loop
timed minutes away moved with it)."""

from __future__ import annotations

import time
from typing import Any, Callable

__all__ = ["bare_loop_timer", "timed_beside", "bench_mujoco_cycle_maps"]


def bare_loop_timer() -> Callable[[], float] | None:
    """A callable that runs the bare ``mj_step`` loop over the nominal MuJoCo step's simulated time once and
    returns its wall time (ms), the reference of the benchmark's MuJoCo ratios; None without MuJoCo."""
    try:
        from mjgait.engines.mujoco.engine import MujocoEngine  # noqa: F401
    except ImportError:
        return None
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait
    from mjgait.walker.params import WalkerParams

    p = WalkerParams()
    eng = get_engine("mujoco")
    bare = getattr(eng, "bare_step_loop", None)
    r = eng.step(find_gait(p, engine="analytic").fixed_point, p, record=False)
    if bare is None or not r.ok:
        return None

    def timer() -> float:
        t0 = time.perf_counter()
        bare(p, r.step_time_s)
        return 1e3 * (time.perf_counter() - t0)

    return timer


def timed_beside(bare: Callable[[], float] | None, fn: Callable[[], Any], n: int,
                 clock: Callable[[], float] = time.perf_counter) -> tuple[list[float], list[float], Any]:
    """``n`` timings (s) of ``fn``, each just after one run of ``bare`` (a timer giving ms, or None):
    (the times, each time over its own bare loop, ``fn``'s last result)."""
    times, ratios, res = [], [], None
    for _ in range(n):
        b = bare() if bare is not None else None
        t0 = clock()
        res = fn()
        times.append(clock() - t0)
        if b:
            ratios.append(1e3 * times[-1] / b)
    return times, ratios, res


def bench_mujoco_cycle_maps(res: dict[str, Any]) -> dict[str, float]:
    """``mujoco_cycle_maps`` where :func:`bench_mujoco` gave none (each gait over the bare loop timed beside
    it): the MuJoCo gait (``mujoco_cycle_s``) in bare step maps (``mujoco_bare_step_ms``) of the same run;
    {} where either is missing."""
    if "mujoco_cycle_maps" in res or "mujoco_cycle_s" not in res or not res.get("mujoco_bare_step_ms"):
        return {}
    return {"mujoco_cycle_maps": 1e3 * res["mujoco_cycle_s"] / res["mujoco_bare_step_ms"]}
