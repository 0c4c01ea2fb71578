"""The explorer's web server (Starlette on uvicorn): the page, its scripts and the JSON API.

Routes::

    GET /                     the page (static/index.html)
    GET /static/<file>        the page's script and style (package data)
    GET /vendor/plotly.min.js plotly.js as shipped inside the ``plotly`` Python package
    GET /api/meta             slider ranges (from WalkerParams' field metadata), engines
    GET /api/gait?crouch=&pushoff=&hip_k=&engine=   gait_json + what the page draws
    GET /api/compare?crouch=&pushoff=&hip_k=        {"analytic", "mujoco", "difference"}
    GET /api/edge?pushoff=&hip_k=                   the crouch edge of the stable range
    GET /api/maps             the ΔKFS maps (crouch x push-off, crouch x stiffness)

Analytic gaits are solved in the server process, one at a time, each warm-started
from the nearest solved gait. MuJoCo gaits and the edge bisection run in worker
processes (each with its own engines), so they never hold up an analytic answer.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import multiprocessing
import threading
from importlib import resources
from pathlib import Path
from typing import Any

import mjgait.explore.maps as maps
import mjgait.explore.service as service

__all__ = ["create_app", "ExplorerState", "start_in_thread", "plotly_js_path"]

STATIC = Path(__file__).resolve().parent / "static"


def plotly_js_path() -> Path:
    """plotly.min.js inside the installed ``plotly`` package (no network, no CDN)."""
    return Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))


def _warm_worker() -> bool:
    """First job of a worker process: load the compiled analytic code and the MuJoCo model."""
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait
    from mjgait.walker.params import WalkerParams

    find_gait(WalkerParams(), engine="analytic")
    try:
        get_engine("mujoco")
    except ImportError:
        pass
    return True


class ExplorerState:
    """What a running explorer holds: the analytic service, the worker pool and its caches."""

    def __init__(self, *, workers: int = 2) -> None:
        self.analytic = service.AnalyticService()
        ctx = multiprocessing.get_context("spawn")
        self.pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
        for _ in range(workers):
            self.pool.submit(_warm_worker)
        self._jobs: dict[tuple, concurrent.futures.Future] = {}
        self._jobs_lock = threading.Lock()

    def background(self, fn, *args) -> asyncio.Future:
        """``fn(*args)`` in a worker process, shared by identical concurrent requests, cached once done."""
        key = (fn.__name__,) + args
        with self._jobs_lock:
            fut = self._jobs.get(key)
            if fut is None or (fut.done() and fut.exception() is not None):
                fut = self.pool.submit(fn, *args)
                self._jobs[key] = fut
        return asyncio.wrap_future(fut)

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)


def create_app(state: ExplorerState | None = None):
    """The Starlette application (``state`` is created on start-up when not given)."""
    from contextlib import asynccontextmanager

    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import FileResponse, JSONResponse
    from starlette.routing import Mount, Route
    from starlette.staticfiles import StaticFiles

    holder: dict[str, ExplorerState] = {}

    @asynccontextmanager
    async def lifespan(app):
        holder["state"] = state if state is not None else ExplorerState()
        try:
            yield
        finally:
            if state is None:
                holder["state"].close()

    def bad(err: Exception) -> JSONResponse:
        return JSONResponse({"error": str(err)}, status_code=400)

    async def index(request):
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    async def plotly(request):
        return FileResponse(plotly_js_path(), media_type="text/javascript")

    async def meta(request):
        return JSONResponse({"sliders": service.slider_specs(), "engines": list(service.ENGINES)})

    async def gait(request):
        try:
            p, engine = service.parse_point(dict(request.query_params))
        except service.ParamError as err:
            return bad(err)
        st = holder["state"]
        if engine == "mujoco":
            out = await st.background(service.mujoco_gait_json, p.crouch_deg, p.pushoff_Ns, p.hip_k_Nm_per_rad)
        else:
            g = await run_in_threadpool(st.analytic.gait, p)
            out = await run_in_threadpool(service.gait_payload, g)
        return JSONResponse(out)

    async def compare(request):
        try:
            q = dict(request.query_params)
            if q.pop("engine", "mujoco") != "mujoco":
                raise service.ParamError("compare always runs both engines: leave engine out")
            p, _ = service.parse_point(q)
        except service.ParamError as err:
            return bad(err)
        st = holder["state"]
        mj = st.background(service.mujoco_gait_json, p.crouch_deg, p.pushoff_Ns, p.hip_k_Nm_per_rad)
        g = await run_in_threadpool(st.analytic.gait, p)
        an = await run_in_threadpool(service.gait_payload, g)
        return JSONResponse(service.compare_payload(an, await mj))

    async def edge(request):
        try:
            q = dict(request.query_params)
            unknown = sorted(set(q) - {"pushoff", "hip_k"})
            if unknown:
                raise service.ParamError(f"unknown parameter {unknown[0]!r}: use pushoff, hip_k")
            p, _ = service.parse_point(q)
        except service.ParamError as err:
            return bad(err)
        out = await holder["state"].background(service.crouch_edge, p.pushoff_Ns, p.hip_k_Nm_per_rad)
        return JSONResponse(out)

    async def maps_route(request):
        return JSONResponse(maps.load_maps())

    routes = [
        Route("/", index), Route("/vendor/plotly.min.js", plotly), Route("/api/meta", meta),
        Route("/api/gait", gait), Route("/api/compare", compare), Route("/api/edge", edge),
        Route("/api/maps", maps_route), Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    return Starlette(routes=routes, lifespan=lifespan)


def start_in_thread(*, host: str = "127.0.0.1", port: int = 0, state: ExplorerState | None = None,
                    timeout_s: float = 30.0) -> tuple[Any, threading.Thread, str]:
    """Serve the explorer from a background thread (tests, benchmarks): (server, thread, base URL).

    ``port=0`` picks a free port. Stop with ``server.should_exit = True; thread.join()``.
    """
    import socket
    import time

    import uvicorn

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    port = sock.getsockname()[1]
    config = uvicorn.Config(create_app(state), log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True, name="mjgait-explore")
    th.start()
    t0 = time.perf_counter()
    while not server.started:
        if not th.is_alive() or time.perf_counter() - t0 > timeout_s:
            raise RuntimeError("the explorer server did not start")
        time.sleep(0.02)
    return server, th, f"http://{host}:{port}"
