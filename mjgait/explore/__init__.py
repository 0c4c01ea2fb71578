"""Interactive explorer: a local web page that re-solves the gait as sliders move.

``python -m mjgait.explore [--host 127.0.0.1] [--port 8765] [--no-browser] [--allow-remote]``
serves it (this machine only unless ``--allow-remote``: the page has no authentication);
:func:`main` is the command's entry point, :func:`bench_explore` times a warm slider move
through the HTTP API. Nothing here starts at import.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["main", "bench_explore", "bench_explore_start"]


def main(argv: Sequence[str] | None = None) -> int:
    """Serve the explorer (see :mod:`mjgait.cli.explore`); returns the exit status."""
    from mjgait.cli.explore import main as _main

    return _main(argv)


def bench_explore(*, moves: int = 20) -> dict[str, float]:
    """Median latency (ms) of a warm slider move through the HTTP API: ``{"explore_latency_ms": ...}``
    (``{}`` when the server's libraries, the ``explore`` extra, are not installed)."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        return {}
    from mjgait.explore.latency import bench_explore as _bench

    return _bench(moves=moves)


def bench_explore_start(bare_ms=None) -> dict[str, float]:
    """``{"explore_first_gait_ms", "explore_crosscheck_ms"}``: the first gait after the server is up and the
    MuJoCo cross-check of the point on screen, with ``explore_crosscheck_maps`` where ``bare_ms`` times the
    bare MuJoCo loop (:func:`mjgait.explore.latency.bench_explore_start`; ``{}`` without the ``explore``
    extra)."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        return {}
    from mjgait.explore.latency import bench_explore_start as _bench

    return _bench(bare_ms=bare_ms)
