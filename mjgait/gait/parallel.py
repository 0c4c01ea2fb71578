"""Step maps on several threads: the Floquet maps and the recorded step of one gait at once.

The analytic engine's integration runs in compiled code that releases the GIL
(``nogil``), and ``mujoco.mj_step`` releases it too, so independent step maps run
on separate cores from threads of one process. An engine takes part when it says
how:

* ``thread_safe = True``: one engine object may run steps on several threads at
  once (the analytic engine: every step builds its own compiled model and scratch);
* ``thread_copy(params)``: an engine for another thread that gives the same bits
  for ``params`` (MuJoCo: copies of the cached controller, its model edits included).

Otherwise, with one core, or when called from one of the pool's own threads, the
maps run one after the other in the calling thread. The pool is made lazily per
process (a forked study worker gets its own, never the parent's dead threads).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

__all__ = ["THREADS", "submit", "step_many_fn"]

#: threads per process for concurrent step maps (the cores, at most 2: a gait's batch is 6 maps)
THREADS = max(1, min(2, os.cpu_count() or 1))

_pool: tuple[int, ThreadPoolExecutor] | None = None
_lock = threading.Lock()
_local = threading.local()


def _executor() -> ThreadPoolExecutor | None:
    global _pool
    if THREADS < 2 or getattr(_local, "in_pool", False):
        return None
    with _lock:
        if _pool is None or _pool[0] != os.getpid():
            _pool = (os.getpid(), ThreadPoolExecutor(THREADS, thread_name_prefix="mjgait-map",
                                                     initializer=_mark))
        return _pool[1]


def _mark() -> None:
    _local.in_pool = True


def submit(fn: Callable[[], Any]) -> Future:
    """Run ``fn()`` on the pool (or now, in this thread, when there is none); a Future of it."""
    ex = _executor()
    if ex is None:
        f: Future = Future()
        try:
            f.set_result(fn())
        except Exception as e:  # noqa: BLE001 - handed to the caller through the future
            f.set_exception(e)
        return f
    return ex.submit(fn)


def step_many_fn(eng: Any, params: Any, opts: dict[str, Any]) -> Callable[[list[np.ndarray]], list[Any]] | None:
    """``vs -> [eng.step(v, params, record=False, **opts) for v in vs]`` on the pool's threads, or
    None when the engine cannot run on several threads (or there is one core)."""
    safe = bool(getattr(eng, "thread_safe", False))
    copy_fn = getattr(eng, "thread_copy", None)
    if THREADS < 2 or (not safe and copy_fn is None):
        return None

    def run(e: Any, chunk: list[np.ndarray]) -> list[Any]:
        return [e.step(v, params, record=False, **opts) for v in chunk]

    def many(vs: list[np.ndarray]) -> list[Any]:
        if _executor() is None:
            return run(eng, vs)
        if safe:  # one task per map: they balance against a recorded step on the same pool
            futs = [submit(lambda v=v: run(eng, [v])[0]) for v in vs]
            return [f.result() for f in futs]
        engines = [eng] + [copy_fn(params) for _ in range(THREADS - 1)]
        chunks = [vs[i::THREADS] for i in range(THREADS)]
        futs = [submit(lambda e=e, c=c: run(e, c)) for e, c in zip(engines, chunks, strict=True)]
        parts = [f.result() for f in futs]
        out: list[Any] = [None] * len(vs)
        for i, part in enumerate(parts):
            out[i::THREADS] = part
        return out

    return many
