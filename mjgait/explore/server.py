"""The explorer's web server (Starlette on uvicorn): the page, its scripts and the JSON API.

Routes::

    GET /                     the page (static/index.html)
    GET /static/<file>        the page's script and style (package data)
    GET /vendor/plotly.min.js plotly.js as shipped inside the ``plotly`` Python package
    GET /api/meta             slider ranges (from WalkerParams' field metadata), engines, the leg
                              colours, the status words
    GET /api/gait?crouch=&pushoff=&hip_k=&engine=   gait_json + what the page draws (+ "cached")
    GET /api/compare?crouch=&pushoff=&hip_k=        {"analytic", "mujoco", "difference"}
    GET /api/edge?pushoff=&hip_k=                   the crouch edge of the stable range
    GET /api/maps             the ΔKFS maps (crouch x push-off, crouch x stiffness)
    GET /api/download/<kind>?crouch=&pushoff=&hip_k=  cycle.csv, cycle.mot, walker.osim, gait.mp4
    GET /api/health           the worker processes, the job queue and cache
    GET /api/patient?crouch=&speed=&step_length=[&height=&mass=&engine=&target=&levers=]
                              ``mjgait patient``'s JSON + the fitted gait the page draws (a worker job)
    POST /api/patient?...&knee_name=FILE   the same, the body a knee curve file compared with the model
    POST /api/knee-curve?name=FILE         the body read as a knee curve (.mot, .sto, .csv)

Analytic gaits are solved in the server process, one at a time, each warm-started
from the nearest solved gait. MuJoCo gaits, the edge bisection and videos run in
supervised worker processes (:mod:`mjgait.explore.workers`), so they never hold up an
analytic answer. Every error is a JSON object ``{"error": "..."}`` whose status says whose
fault it is: 400/404/422 the request's, 500 ours, 503 busy or shutting down, 504 a job
that ran out of time.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import threading
from importlib import resources
from pathlib import Path
from typing import Any

import mjgait.explore.downloads as downloads
import mjgait.explore.maps as maps
import mjgait.explore.patient_api as patient_api
import mjgait.explore.service as service
import mjgait.explore.workers as workers
from mjgait.explore.words import STATUS_WORDS, status_words
from mjgait.walker.params import WalkerParams

__all__ = ["create_app", "ExplorerState", "start_in_thread", "plotly_js_path", "leg_colours"]

STATIC = Path(__file__).resolve().parent / "static"
log = logging.getLogger("mjgait.explore")
#: how often (s) a request waiting for a worker checks that its client is still there
DISCONNECT_POLL_S = 0.25


def plotly_js_path() -> Path:
    """plotly.min.js inside the installed ``plotly`` package (no network, no CDN)."""
    return Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))


def leg_colours() -> dict[str, str]:
    """The videos' leg colours as CSS hex: the page draws the stance and swing leg with them."""
    from mjgait.viz.playback import STANCE_RGBA, SWING_RGBA

    def hex_(rgba) -> str:
        return "#" + "".join(f"{round(255 * c):02x}" for c in rgba[:3])

    return {"stance": hex_(STANCE_RGBA), "swing": hex_(SWING_RGBA)}


def _warm_worker() -> bool:
    """First thing a worker process does: load the compiled analytic code and MuJoCo's model and
    compiled step loop, with one recorded MuJoCo step map (the page's first cross-check then costs
    only its own step maps)."""
    import mjgait.viz.render  # noqa: F401 - sets MUJOCO_GL=egl before mujoco is imported (videos)
    from mjgait.gait.continuation import find_gait
    from mjgait.walker.params import WalkerParams

    find_gait(WalkerParams(), engine="analytic")
    try:
        from mjgait.engines.base import parallel_threads

        # a cross-check's Floquet maps on threads, as in a main process (parallel_threads: a worker's
        # default is one thread, for pools that keep every core busy with one process each)
        service.warm_mujoco(threads=parallel_threads(interactive=True))
    except ImportError:
        pass
    return True


class _ClientGone(Exception):
    """The client closed the connection while its job was waiting or running."""


class ExplorerState:
    """What a running explorer holds: the analytic service and the supervised worker pool.

    ``job_timeout_s`` bounds each worker job's run time, ``cache_size`` the results kept,
    ``max_queued`` the jobs waiting for a worker before new ones are refused (503).
    """

    def __init__(self, *, workers: int = 2, job_timeout_s: float = 60.0, cache_size: int = 128,
                 max_queued: int = 16) -> None:
        self.analytic = service.AnalyticService()
        self.pool = _pool(workers, job_timeout_s, cache_size, max_queued)

    async def job(self, request, fn, *args, stoppable: bool = False,
                  timeout_s: float | None = None) -> tuple[Any, bool]:
        """(``fn(*args)`` run in a worker, whether it was cached); a client that leaves stops waiting,
        and a job nobody waits for any more is dropped or stopped. ``timeout_s``: the job's own limit."""
        job = self.pool.submit(fn, *args, stoppable=stoppable, timeout_s=timeout_s)
        fut = asyncio.wrap_future(job.future)
        fut.add_done_callback(lambda f: f.cancelled() or f.exception())  # retrieved: no "never retrieved"
        try:
            while True:
                done, _ = await asyncio.wait({fut}, timeout=DISCONNECT_POLL_S)
                if done:
                    if fut.cancelled():
                        raise workers.PoolClosed("the job was dropped")
                    return fut.result(), job.cached
                if request is not None and await request.is_disconnected():
                    raise _ClientGone()
        finally:
            self.pool.release(job)

    def close(self) -> None:
        self.pool.close()


def _pool(n: int, timeout_s: float, cache_size: int, max_queued: int) -> workers.WorkerPool:
    return workers.WorkerPool(workers=n, timeout_s=timeout_s, cache_size=cache_size, max_queued=max_queued,
                              warm=_warm_worker)


def _error(status: int, message: str):
    from starlette.responses import JSONResponse

    return JSONResponse({"error": message}, status_code=status)


def _json_errors(handler):
    """Every failure of a route as JSON, with the status that says whose fault it is."""

    @functools.wraps(handler)
    async def wrapped(request):
        try:
            return await handler(request)
        except service.ParamError as err:
            return _error(400, str(err))
        except workers.JobError as err:
            return _error(err.http_status, str(err))
        except _ClientGone:
            from starlette.responses import Response

            return Response(status_code=499)  # nobody reads it: the client has gone
        except Exception as err:  # noqa: BLE001 - a bug of ours, answered as one line of JSON
            log.exception("explorer: %s failed", request.url.path)
            return _error(500, f"internal error: {type(err).__name__}: {err}")

    return wrapped


def _point(request, extra: tuple[str, ...] = ()) -> tuple[Any, dict[str, str]]:
    """WalkerParams of the request's crouch, pushoff and hip_k, and the remaining ``extra`` query keys."""
    q = dict(request.query_params)
    rest = {k: q.pop(k) for k in extra if k in q}
    p, _ = service.parse_point(q)
    return p, rest


def create_app(state: ExplorerState | None = None):
    """The Starlette application (``state`` is created on start-up when not given)."""
    from contextlib import asynccontextmanager

    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.exceptions import HTTPException
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Mount, Route
    from starlette.staticfiles import StaticFiles

    holder: dict[str, ExplorerState] = {}

    @asynccontextmanager
    async def lifespan(app):
        holder["state"] = state if state is not None else ExplorerState()
        # the compiled analytic code loaded and the nominal gait solved before the first request
        # (the workers warm up meanwhile in their own processes)
        await run_in_threadpool(holder["state"].analytic.solve, WalkerParams())
        try:
            yield
        finally:
            if state is None:
                holder["state"].close()

    async def index(request):
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    async def plotly(request):
        path = plotly_js_path()
        if not path.is_file():
            return _error(500, "plotly.min.js is not in the installed plotly package: pip install 'mjgait[explore]'")
        return FileResponse(path, media_type="text/javascript")

    async def meta(request):
        return JSONResponse({"sliders": service.slider_specs(), "engines": list(service.ENGINES),
                             "colours": leg_colours(), "status_words": STATUS_WORDS})

    async def analytic_payload(p) -> dict[str, Any]:
        g, cached = await run_in_threadpool(holder["state"].analytic.solve, p)
        out = await run_in_threadpool(service.gait_payload, g)
        out["cached"] = cached
        return out

    async def mujoco_payload(request, p) -> dict[str, Any]:
        # seeded from the analytic gait at the same point: the one on the page, so a cached answer
        g, _ = await run_in_threadpool(holder["state"].analytic.solve, p)
        out, cached = await holder["state"].job(request, service.mujoco_gait_json, p.crouch_deg, p.pushoff_Ns,
                                                p.hip_k_Nm_per_rad, service.analytic_seed(g))
        return dict(out, cached=cached)

    async def gait(request):
        q = dict(request.query_params)
        p, engine = service.parse_point(q)
        out = await (mujoco_payload(request, p) if engine == "mujoco" else analytic_payload(p))
        return JSONResponse(out)

    async def compare(request):
        q = dict(request.query_params)
        if q.pop("engine", "mujoco") != "mujoco":
            raise service.ParamError("compare always runs both engines: leave engine out")
        p, _ = service.parse_point(q)
        mj = asyncio.ensure_future(mujoco_payload(request, p))
        try:
            an = await analytic_payload(p)
            mo = await mj
        finally:
            if not mj.done():
                mj.cancel()
        return JSONResponse(service.compare_payload(an, mo))

    async def edge(request):
        q = dict(request.query_params)
        unknown = sorted(set(q) - {"pushoff", "hip_k"})
        if unknown:
            raise service.ParamError(f"unknown parameter {unknown[0]!r}: use pushoff, hip_k")
        p, _ = service.parse_point(q)
        out, cached = await holder["state"].job(request, service.crouch_edge, p.pushoff_Ns, p.hip_k_Nm_per_rad,
                                                stoppable=True)
        return JSONResponse(dict(out, cached=cached))

    async def patient(request):
        q = dict(request.query_params)
        upload = {k: q.pop(k) for k in patient_api.UPLOAD_KEYS if k in q}
        kw = patient_api.parse_patient(q)
        curve = None
        if request.method == "POST":
            if "knee_name" not in upload:
                raise service.ParamError("a knee curve upload needs knee_name (the file's name: .mot, .sto or .csv)")
            curve = patient_api.knee_curve_upload(upload["knee_name"], await request.body())
        out, cached = await holder["state"].job(request, patient_api.patient_json, *kw.values(),
                                                timeout_s=patient_api.PATIENT_TIMEOUT_S)
        if curve is not None:
            out = await run_in_threadpool(patient_api.with_knee_curve, out, curve)
        return JSONResponse(dict(out, cached=cached))

    async def knee_curve(request):
        q = dict(request.query_params)
        unknown = sorted(set(q) - {"name"})
        if unknown or "name" not in q:
            raise service.ParamError("a knee curve upload takes one parameter, name (the file's name)")
        curve = patient_api.knee_curve_upload(q["name"], await request.body())
        return JSONResponse(curve.to_dict())

    async def maps_route(request):
        return JSONResponse(maps.load_maps())

    async def download(request):
        kind = request.path_params["kind"]
        if kind not in downloads.KINDS:
            return _error(404, f"no download {kind!r}: there are {', '.join(downloads.KINDS)}")
        suffix, media = downloads.KINDS[kind]
        p, rest = _point(request, ("renderer",) if kind == "gait.mp4" else ())
        renderer = rest.get("renderer", "mujoco")
        if renderer not in ("mujoco", "stick"):
            raise service.ParamError(f"renderer must be mujoco or stick, got {renderer!r}")
        g, _ = await run_in_threadpool(holder["state"].analytic.solve, p)
        if kind != "walker.osim" and not g.periodic:
            return _error(422, f"no gait to download at crouch {p.crouch_deg:g} deg, push-off {p.pushoff_Ns:g} N s, "
                               f"hip stiffness {p.hip_k_Nm_per_rad:g} N m/rad: {status_words(g.status)} "
                               f"({g.status})")
        if suffix in (".csv", ".mot"):
            data = await run_in_threadpool(downloads.cycle_bytes, g, suffix)
        elif suffix == ".osim":
            data = await run_in_threadpool(downloads.osim_bytes, p)
        else:
            out, _ = await holder["state"].job(request, downloads.gait_video, p.crouch_deg, p.pushoff_Ns,
                                               p.hip_k_Nm_per_rad, renderer)
            data = out["mp4"]
        name = downloads.file_name(kind, p.crouch_deg, p.pushoff_Ns, p.hip_k_Nm_per_rad)
        return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})

    async def health(request):
        return JSONResponse(holder["state"].pool.stats())

    async def http_error(request, exc: HTTPException):
        return _error(exc.status_code, str(exc.detail))

    async def server_error(request, exc: Exception):  # whatever escapes a route: still one line of JSON
        return _error(500, f"internal error: {type(exc).__name__}: {exc}")

    api = [("/api/meta", meta), ("/api/gait", gait), ("/api/compare", compare), ("/api/edge", edge),
           ("/api/maps", maps_route), ("/api/download/{kind}", download), ("/api/health", health)]
    routes = [Route("/", index), Route("/vendor/plotly.min.js", plotly)]
    routes += [Route(path, _json_errors(fn)) for path, fn in api]
    routes += [Route("/api/patient", _json_errors(patient), methods=["GET", "POST"]),
               Route("/api/knee-curve", _json_errors(knee_curve), methods=["POST"])]
    routes.append(Mount("/static", StaticFiles(directory=STATIC), name="static"))
    return Starlette(routes=routes, lifespan=lifespan,
                     exception_handlers={HTTPException: http_error, Exception: server_error})


def start_in_thread(*, host: str = "127.0.0.1", port: int = 0, state: ExplorerState | None = None,
                    timeout_s: float = 300.0) -> tuple[Any, threading.Thread, str]:
    """Serve the explorer from a background thread (tests, benchmarks): (server, thread, base URL).

    ``port=0`` picks a free port; ``timeout_s`` bounds the start, the analytic warm-up included (seconds
    with the compiled code cached, minutes where it has to compile).
    Stop with ``server.should_exit = True; thread.join()``.
    """
    import socket
    import time

    import uvicorn

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    port = sock.getsockname()[1]
    config = uvicorn.Config(create_app(state), log_level="warning", lifespan="on", timeout_graceful_shutdown=5)
    server = uvicorn.Server(config)
    th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True, name="mjgait-explore")
    th.start()
    t0 = time.perf_counter()
    while not server.started:
        if not th.is_alive() or time.perf_counter() - t0 > timeout_s:
            raise RuntimeError("the explorer server did not start")
        time.sleep(0.02)
    return server, th, f"http://{host}:{port}"
