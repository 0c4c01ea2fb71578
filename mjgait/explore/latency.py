"""Benchmark of the explorer: latency of a warm slider move through the HTTP API."""

from __future__ import annotations

import json
import statistics
import time
import urllib.error
import urllib.request

__all__ = ["bench_explore", "get_json"]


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
