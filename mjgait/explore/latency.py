"""Benchmarks of the explorer through its HTTP API: a warm slider move, the first gait after the server
is up, and the MuJoCo cross-check of the point on screen."""

from __future__ import annotations

import json
import statistics
import time
import urllib.error
import urllib.request
from collections.abc import Callable

__all__ = ["bench_explore", "bench_explore_start", "get_json"]


def get_json(url: str, *, timeout_s: float = 120.0) -> tuple[int, dict]:
    """(HTTP status, decoded JSON body) of a GET, 4xx included."""

    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def bench_explore(*, moves: int = 20, step_deg: float = 0.5) -> dict[str, float]:
    """Median wall time (ms) of ``GET /api/gait`` for a crouch ``step_deg`` away from the last solved gait.

    The server runs in this process (a background thread), analytic engine; one request
    at crouch 0 first loads the compiled code and the nominal gait.
    """
    from mjgait.explore.server import start_in_thread

    server, th, base = start_in_thread()
    try:
        get_json(f"{base}/api/gait?crouch=0")
        ts = []
        for i in range(1, moves + 1):
            t0 = time.perf_counter()
            status, body = get_json(f"{base}/api/gait?crouch={i * step_deg:g}")
            ts.append(time.perf_counter() - t0)
            if status != 200 or not body.get("periodic"):
                raise RuntimeError(f"no gait at crouch {i * step_deg:g}: {body}")
    finally:
        server.should_exit = True
        th.join(timeout=10)
    return {"explore_latency_ms": 1e3 * statistics.median(ts)}


def bench_explore_start(*, points: tuple[float, ...] = (10.0, 15.0, 20.0), ready_timeout_s: float = 600.0,
                        bare_ms: Callable[[], float] | None = None) -> dict[str, float]:
    """``explore_first_gait_ms``: the first ``GET /api/gait`` after the server is up (the page's first
    request: every slider at its default), and ``explore_crosscheck_ms``: the median ``GET /api/compare``
    (the page's "cross-check in MuJoCo") at each crouch of ``points`` once its analytic gait is on
    screen (solved just before), with the workers warmed up as a started server has them.

    ``bare_ms`` (a callable giving the time of one bare MuJoCo loop, ms) is timed just before each
    cross-check, and ``explore_crosscheck_maps`` is the median of each cross-check over the bare loop
    beside it: a ratio that follows the machine's speed from one minute to the next.

    The server runs as ``mjgait explore`` runs it (its default worker pool), in a background thread.
    """
    from mjgait.explore.server import ExplorerState, start_in_thread
    from mjgait.explore.service import slider_specs

    state = ExplorerState()
    server, th, base = start_in_thread(state=state)
    try:
        first = "&".join(f"{s['query']}={s['default']:g}" for s in slider_specs())
        t0 = time.perf_counter()
        status, body = get_json(f"{base}/api/gait?{first}")
        first_ms = 1e3 * (time.perf_counter() - t0)
        if status != 200 or not body.get("periodic"):
            raise RuntimeError(f"no gait at the page's first point: {body}")
        if not state.pool.wait_ready(ready_timeout_s):
            raise RuntimeError("the explorer's workers did not warm up")
        ts, ratios = [], []
        for c in points:
            get_json(f"{base}/api/gait?crouch={c:g}")  # the gait on screen
            bare = bare_ms() if bare_ms is not None else None
            t0 = time.perf_counter()
            status, body = get_json(f"{base}/api/compare?crouch={c:g}")
            ts.append(time.perf_counter() - t0)
            if bare:
                ratios.append(1e3 * ts[-1] / bare)
            if status != 200 or not body["mujoco"].get("periodic") or body["mujoco"].get("cached"):
                raise RuntimeError(f"no fresh MuJoCo gait at crouch {c:g}: {body.get('error', body.get('mujoco'))}")
    finally:
        server.should_exit = True
        th.join(timeout=10)
        state.close()
    out = {"explore_first_gait_ms": first_ms, "explore_crosscheck_ms": 1e3 * statistics.median(ts)}
    if ratios:
        out["explore_crosscheck_maps"] = statistics.median(ratios)
    return out
