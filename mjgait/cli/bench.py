"""Benchmarks: ``mjgait bench [--json PATH|-] [--paper] [--quick]`` (also ``python -m mjgait.bench``).

Writes one JSON object of medians (wall-clock seconds or milliseconds, as the key
says), with the machine's core count and the library versions:

* ``analytic_step_map_ms``: one analytic step map (rtol 1e-10) at the nominal fixed point;
* ``analytic_step_map_scipy_ms``: the same map driven by SciPy's ``solve_ivp`` on the
  same compiled right-hand side (the baseline of a straightforward SciPy driver),
  and ``analytic_speedup_vs_scipy``;
* ``analytic_cycle_warm_s``: one continuation step of a study's branch (1 deg of crouch or 4 N s
  of push-off) from the last gait, its Jacobian and the gait before it, as a branch carries them
  (Floquet multipliers and measures included);
* ``analytic_cycle_cold_s``: a periodic gait from the built-in initial guess;
* ``mujoco_step_map_ms``, ``mujoco_bare_step_ms``, ``mujoco_overhead_ratio``: the MuJoCo
  step map, a bare ``mj_step`` loop over the same simulated time, and their ratio;
  ``mujoco_cycle_s``: the MuJoCo periodic gait from the analytic fixed point and Jacobian (as
  ``find_gait(engine="mujoco")`` starts; MuJoCo's own Floquet multipliers included);
* ``mujoco_cycle_maps``: the MuJoCo gait's cost in bare step maps (Floquet multipliers included), the median
  over the gaits timed of each gait's time over a bare loop timed just before it (this machine's speed moves
  by a third within minutes, so a ratio to a bare loop timed minutes away moved with it);
* ``mujoco_walk_20_s``: a 20-step MuJoCo walk with the swing foot's floor contact (as
  ``mjgait walk --engine mujoco --floor-contact``), from the analytic fixed point and Jacobian to
  the 20th step (the MuJoCo periodic gait solved as ``find_gait(engine="mujoco")`` does, then the
  walk; no video; not with ``--quick``), and ``mujoco_walk_20_steps_completed``;
* ``analytic_maps_per_point``: step maps (recorded step included) per warm continuation point;
* ``edge_locate_s``: locating the crouch sweep's upper edge (the fold at 28.2 deg) with the analytic
  engine by continuation from the gait 2 deg inside it (``find_edges`` from 26 deg, up to the first
  edge, as a sweep's branch locates it from its last stable point's fixed point), after one warm-up;
  ``edge_locate_maps``: the step maps that used;
* ``mujoco_sweep_crouch_s``: the MuJoCo crouch sweep (``sweeps/crouch.toml``, edge bisection
  included) on 2 worker processes (not with ``--quick``);
* ``first_run_s``: ``mjgait run --engine analytic --json -`` as the first run after a fresh install
  (a wheel built, precompiled by its build step, and installed into a fresh environment:
  :func:`mjgait.infra.install.fresh_install`), with
  ``first_run_build_install_s`` (that build and install) and ``first_run_cold_cache_s`` (the same
  run with an empty numba cache: what compiling costs where nothing was precompiled); not with
  ``--quick``;
* with ``--paper``, ``demo_fresh_s``: ``make demo`` in a fresh clone of this checkout's repository (its
  committed state, in a temporary folder; a fresh ``.venv``, pip's cache as it is), with
  ``demo_fresh_exit_code``;
* ``render_fps``: frames per second of ``render_video`` (MuJoCo renderer, 640x480, H.264), from the
  gait to the written file;
* ``explore_latency_ms``: a warm slider move in the explorer (analytic, 0.5° of crouch)
  through its HTTP API;
* ``explore_first_gait_ms``: the first ``/api/gait`` after the explorer's server is up (the page's
  first request); ``explore_crosscheck_ms``: the explorer's MuJoCo cross-check (``/api/compare``) of
  a point whose analytic gait is on screen, workers warmed as a started server has them, and
  ``explore_crosscheck_maps`` (bare step maps per cross-check: the median of each cross-check over a bare
  loop timed just before it);
* with ``--paper``: ``paper_total_s`` (``python -m mjgait.cli.paper``, analytic, every
  study, the walk studies of "Beyond the paper" included), ``paper_studies_s`` (the same with
  ``--no-beyond``: the sweeps and grids, the paper's and the what-if ones), ``paper_own_studies_s`` (only
  the paper's own studies, ``mjgait.studies.report.paper.ORDER``) and ``grid_peak_rss_mib`` (peak resident memory of a
  full 2-D grid sweep), and ``crosscheck_s`` (``python -m mjgait.cli.crosscheck``: the crouch, push-off and
  hip sweeps in both engines, default workers) with ``crosscheck_exit_code`` (1 where a point is outside the
  limits: the check's own verdict, not a failure of the run).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from mjgait.cli.bench_ratios import bare_loop_timer, bench_mujoco_cycle_maps, timed_beside
from mjgait.cli.common import Parser, add_json, check_outputs, prog_name, run_command
from mjgait.infra.outputs import write_text

if "mujoco" not in sys.modules and sys.platform.startswith("linux"):
    os.environ.setdefault("MUJOCO_GL", "egl")  # the render benchmark needs head-less GL

__all__ = ["main", "run_benchmarks"]


def _median_time(fn: Callable[[], Any], n: int) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for mod in ("numpy", "scipy", "numba", "mujoco", "matplotlib", "dask", "distributed"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - a missing optional library is just not reported
            pass
    return out


def bench_analytic(quick: bool) -> dict[str, float]:
    from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.solve import cold_start
    from mjgait.walker.params import WalkerParams

    p = WalkerParams()
    nominal = find_gait(p, engine="analytic")  # also compiles / loads the numba cache
    v = nominal.fixed_point
    eng = get_engine("analytic")
    out: dict[str, float] = {}
    out["analytic_step_map_ms"] = 1e3 * _median_time(lambda: eng.step(v, p, record=False), 15 if quick else 50)
    scipy_eng = AnalyticEngine(StepOptions(integrator="scipy"))
    out["analytic_step_map_scipy_ms"] = 1e3 * _median_time(lambda: scipy_eng.step(v, p, record=False),
                                                           1 if quick else 3)
    out["analytic_speedup_vs_scipy"] = out["analytic_step_map_scipy_ms"] / out["analytic_step_map_ms"]
    # continuation steps as a study's branch takes them: 1 deg of crouch or 4 N s of push-off,
    # from the last point, its Jacobian and the point before it (secant predictor)
    paths = [[p.replace(crouch_deg=float(c)) for c in range(0, 8)],
             [p.replace(pushoff_Ns=40.0 + 4.0 * k) for k in range(0, 8)],
             [p.replace(crouch_deg=10.0 + c) for c in range(0, 8)]]
    chains = []
    for path in paths:
        gs = [find_gait(path[0], engine="analytic")]
        for q in path[1:]:
            gs.append(find_gait(q, engine="analytic", guess=gs[-1].fixed_point, guess_params=gs[-1].params))
        chains.append(gs)
    warm, maps = [], []
    real_step = eng.step
    counter = [0]

    def counting_step(*a: Any, **k: Any) -> Any:
        counter[0] += 1
        return real_step(*a, **k)

    eng.step = counting_step  # type: ignore[method-assign]
    try:
        for _ in range(1 if quick else 2):
            for gs in chains:
                for k in range(2, len(gs)):
                    g1, g0 = gs[k - 1], gs[k - 2]
                    counter[0] = 0
                    t0 = time.perf_counter()
                    g = find_gait(gs[k].params, engine="analytic", guess=g1.fixed_point,
                                        guess_params=g1.params, guess_jacobian=g1.jacobian,
                                        guess_prev=(g0.fixed_point, g0.params, g0.jacobian))
                    warm.append(time.perf_counter() - t0)
                    maps.append(counter[0])
                    assert g.periodic, g.reason
    finally:
        del eng.step
    out["analytic_cycle_warm_s"] = statistics.median(warm)
    out["analytic_maps_per_point"] = statistics.median(maps)

    def cold() -> None:
        g = cold_start(p, engine="analytic")
        assert g.periodic, g.reason

    out["analytic_cycle_cold_s"] = _median_time(cold, 1 if quick else 3)
    return out


def bench_edge_locate(quick: bool) -> dict[str, float]:
    """The crouch sweep's upper edge located by continuation (analytic) from the gait at 26 deg: median time
    over 3 runs (1 with ``quick``) after one warm-up, and the step maps one location uses."""
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.edges import find_edges
    from mjgait.walker.params import WalkerParams

    p = WalkerParams(crouch_deg=26.0)
    g = find_gait(p, engine="analytic")  # the start's fixed point, as a sweep carries it to the location
    assert g.periodic, g.reason
    eng = get_engine("analytic")
    real_step = eng.step
    counter = [0]

    def counting_step(*a: Any, **k: Any) -> Any:
        counter[0] += 1
        return real_step(*a, **k)

    def locate() -> Any:
        es = find_edges(p, "crouch_deg", direction=1, engine=eng, p_range=(26.0, 40.0), guess=g.fixed_point,
                        max_events=1, tail_points=2)
        st = es.stable_edge
        assert st is not None and st.kind == "fold", es.branch.end
        return st

    locate()  # warm-up
    eng.step = counting_step  # type: ignore[method-assign]
    try:
        counter[0] = 0
        locate()
        maps = counter[0]
    finally:
        del eng.step
    return {"edge_locate_s": _median_time(locate, 1 if quick else 3), "edge_locate_maps": maps}


def bench_mujoco(quick: bool, bare: Callable[[], float] | None) -> dict[str, float]:
    """The MuJoCo keys; ``bare`` (:func:`~mjgait.cli.bench_ratios.bare_loop_timer`, None without it) times
    the bare loop they are ratios to."""
    try:
        from mjgait.engines.mujoco.engine import MujocoEngine  # noqa: F401
    except ImportError:
        return {}
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.solve import solve_gait
    from mjgait.walker.params import WalkerParams

    p = WalkerParams()
    ga = find_gait(p, engine="analytic")
    v = ga.fixed_point
    eng = get_engine("mujoco")
    out: dict[str, float] = {}
    out["mujoco_step_map_ms"] = 1e3 * _median_time(lambda: eng.step(v, p, record=False), 3 if quick else 9)
    if bare is not None:
        out["mujoco_bare_step_ms"] = statistics.median([bare() for _ in range(3 if quick else 9)])
        out["mujoco_overhead_ratio"] = out["mujoco_step_map_ms"] / out["mujoco_bare_step_ms"]
    # as find_gait(engine="mujoco") starts; each beside a bare loop: the machine's speed moves within minutes
    cyc, ratios, g = timed_beside(bare, lambda: solve_gait(p, v, engine=eng, jacobian=ga.jacobian), 1 if quick else 3)
    out["mujoco_cycle_s"] = statistics.median(cyc)
    out["mujoco_cycle_periodic"] = bool(g.periodic)
    if ratios:
        out["mujoco_cycle_maps"] = statistics.median(ratios)
    if not quick:
        out.update(bench_mujoco_walk(p, ga))
        out.update(bench_mujoco_sweep())
    return out


def bench_mujoco_dt_residual() -> dict[str, float]:
    """``mujoco_dt_residual_deg``: ΔKFS MuJoCo − analytic at push-off 15.5 N s (the lower push-off edge, where
    the fixed point amplifies a one-step error most), extrapolated to dt → 0 from dt 2.5e-5 and 1.25e-5 s
    (:func:`mjgait.engines.mujoco.convergence.extrapolated_residual`), with the default contact settings: the
    difference of the two models themselves, without the integrator's first-order error;
    ``mujoco_dt_residual_convergent_deg`` the same with ``contacts="convergent"``; ``mujoco_dt_residual_s``
    the time of both (not with ``--quick``)."""
    try:
        from mjgait.engines.mujoco.convergence import dt_convergence, extrapolated_residual
    except ImportError:
        return {}
    from mjgait.walker.params import WalkerParams

    t0 = time.perf_counter()
    out = {}
    for key, contacts in (("mujoco_dt_residual_deg", "default"), ("mujoco_dt_residual_convergent_deg", "convergent")):
        rows = dt_convergence(WalkerParams(pushoff_Ns=15.5), (2.5e-5, 1.25e-5), contacts=contacts)
        out[key] = extrapolated_residual(rows)
    out["mujoco_dt_residual_s"] = time.perf_counter() - t0
    return out


def bench_crosscheck() -> dict[str, float]:
    """``crosscheck_s``: ``python -m mjgait.cli.crosscheck`` (the three sweeps, both engines, default workers)
    in a child process, and its exit code."""
    with tempfile.TemporaryDirectory() as d:
        wall, _, rc = _run_child([sys.executable, "-m", "mjgait.cli.crosscheck", "--out", d, "--no-progress"])
    return {"crosscheck_s": wall, "crosscheck_exit_code": rc}


def bench_mujoco_walk(p: Any, ga: Any, steps: int = 20, repeats: int = 3) -> dict[str, float]:
    """A MuJoCo walk of ``steps`` steps with the swing foot's floor contact, from the analytic gait
    ``ga`` at ``p``: the MuJoCo periodic gait from its fixed point and Jacobian, then the walk."""
    from mjgait.gait.solve import solve_gait
    from mjgait.gait.walking import walk

    times, done = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        g = solve_gait(p, ga.fixed_point, engine="mujoco", jacobian=ga.jacobian)
        w = walk(p, engine="mujoco", steps=steps, floor_contact=True, gait=g)
        times.append(time.perf_counter() - t0)
        done = w.steps_completed
    return {f"mujoco_walk_{steps}_s": statistics.median(times), f"mujoco_walk_{steps}_steps_completed": done}


def bench_mujoco_sweep() -> dict[str, float]:
    """The MuJoCo crouch sweep (edge bisection included) on 2 local worker processes."""
    from mjgait.studies.machinery.files import SWEEPS_DIR, load_study
    from mjgait.studies.machinery.runner import run_study

    study = load_study(SWEEPS_DIR / "crouch.toml")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        oc = run_study(study, engine="mujoco", out_dir=d, workers=2, progress=False)
        wall = time.perf_counter() - t0
    edge = next((e.get("edge") for e in oc.edges if e.get("edge") is not None), None)
    return {"mujoco_sweep_crouch_s": wall, "mujoco_sweep_crouch_edge_deg": edge}


def bench_first_run() -> dict[str, float]:
    """``mjgait.cli.run --engine analytic --json -``, the first run after a fresh install.

    ``first_run_s``: in a fresh environment with the wheel just built and installed
    (:func:`fresh_install`: the build step precompiles, so the wheel carries the compiled code);
    ``first_run_build_install_s``: building and installing that wheel (the build reuses this
    checkout's compiled code where it is valid for these sources, see mjgait/infra/cache_copy.py);
    ``first_run_cold_cache_s``: the same run from this checkout with an empty numba cache (a fresh
    ``NUMBA_CACHE_DIR``), i.e. the compile time a first run pays where nothing was precompiled."""
    cmd = ["-m", "mjgait.cli.run", "--engine", "analytic", "--json", "-"]
    out: dict[str, float] = {}
    from mjgait.infra.install import fresh_install

    with tempfile.TemporaryDirectory() as d:
        inst = fresh_install(Path(d))
        t0 = time.perf_counter()
        rc = subprocess.call([inst["python"], *cmd], cwd=inst["cwd"], env=inst["env"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out["first_run_s"] = time.perf_counter() - t0
        out["first_run_exit_code"] = rc
        out["first_run_build_install_s"] = inst["build_install_s"]
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": d}
        t0 = time.perf_counter()
        subprocess.call([sys.executable, *cmd], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        out["first_run_cold_cache_s"] = time.perf_counter() - t0
    return out


def bench_render(quick: bool) -> dict[str, float]:
    """Frames per second of ``render_video`` (MuJoCo renderer, 640x480) of the nominal gait."""
    from mjgait.gait.continuation import find_gait
    from mjgait.viz.render import probe_gl, render_video
    from mjgait.walker.params import WalkerParams

    if probe_gl() is not None:
        return {}
    g = find_gait(WalkerParams(), engine="analytic")
    fps = []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(1 if quick else 3):
            t0 = time.perf_counter()
            n = render_video(Path(d) / "bench.mp4", g, fps=30, steps=2, size=(640, 480), progress=False)
            fps.append(n / (time.perf_counter() - t0))
    return {"render_fps": statistics.median(fps)}


def _run_child(cmd: list[str]) -> tuple[float, float, int]:
    """Wall time (s), peak RSS (MiB) and exit code of a child process and its descendants."""
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    rc = subprocess.call(cmd, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(peak, before) / 1024.0, rc


def bench_paper() -> dict[str, float]:
    out: dict[str, float] = {}
    root = Path(__file__).resolve().parents[2]
    with tempfile.TemporaryDirectory() as d:
        wall, _, rc = _run_child([sys.executable, "-m", "mjgait.cli.paper", "--out", d, "--no-progress"])
        out["paper_total_s"] = wall
        out["paper_exit_code"] = rc
    with tempfile.TemporaryDirectory() as d:  # the paper's own studies (no walk studies)
        wall, _, rc = _run_child([sys.executable, "-m", "mjgait.cli.paper", "--out", d, "--no-progress",
                                  "--no-beyond"])
        out["paper_studies_s"] = wall
    from mjgait.studies.report.paper import ORDER

    with tempfile.TemporaryDirectory() as d:  # the studies of the paper itself (no what-if studies)
        wall, _, rc = _run_child([sys.executable, "-m", "mjgait.cli.paper", "--out", d, "--no-progress",
                                  "--no-beyond", "--only", *ORDER])
        out["paper_own_studies_s"] = wall
    grid = root / "sweeps" / "pushoff_x_crouch.toml"
    if grid.exists():
        with tempfile.TemporaryDirectory() as d:
            # a fresh interpreter per measurement: ru_maxrss of RUSAGE_CHILDREN is a running maximum
            code = ("import resource,subprocess,sys; subprocess.call([sys.executable,'-m','mjgait.cli.sweep',"
                    f"{str(grid)!r},'--out',{d!r},'--no-progress'],stdout=subprocess.DEVNULL); "
                    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
            res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
            try:
                out["grid_peak_rss_mib"] = int(res.stdout.strip().splitlines()[-1]) / 1024.0
            except (ValueError, IndexError):
                pass
    return out


def bench_demo_fresh(root: Path | None = None) -> dict[str, float]:
    """``make demo`` in a fresh clone (``git clone`` of ``root``, default this checkout, into a temporary
    folder): the seconds from the clone to the demo's video, and the exit code. Nothing where ``root``
    is not a git checkout or ``git``/``make`` are missing. The interpreter that makes the clone's
    ``.venv`` is this one's (``PY``); PYTHONPATH and NUMBA_CACHE_DIR are left out, as on a fresh machine."""
    import shutil

    root = Path(__file__).resolve().parents[2] if root is None else Path(root)
    if not (root / ".git").exists() or shutil.which("git") is None or shutil.which("make") is None:
        return {}
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    with tempfile.TemporaryDirectory() as d:
        clone = Path(d) / "clone"
        subprocess.run(["git", "clone", "--quiet", str(root), str(clone)], check=True, env=env)
        t0 = time.perf_counter()
        rc = subprocess.call(["make", "demo", f"PY={sys.executable}"], cwd=clone, env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
    return {"demo_fresh_s": wall, "demo_fresh_exit_code": rc}


def run_benchmarks(*, paper: bool = False, quick: bool = False) -> dict[str, Any]:
    res: dict[str, Any] = {"cores": os.cpu_count(), "versions": _versions(), "machine": platform.machine()}
    res.update(bench_analytic(quick))
    res.update(bench_edge_locate(quick))
    if paper:  # make demo in a fresh clone (long)
        res.update(bench_demo_fresh())
    bare = bare_loop_timer()  # the MuJoCo ratios' reference, for the gaits and the explorer's cross-checks
    res.update(bench_mujoco(quick, bare))
    res.update(bench_mujoco_cycle_maps(res))
    res.update(bench_render(quick))
    if not quick:
        res.update(bench_first_run())
        res.update(bench_mujoco_dt_residual())
    from mjgait.explore import bench_explore  # warm slider move through the explorer's HTTP API
    res.update(bench_explore(moves=8 if quick else 20))  # {} without the explore extra
    from mjgait.explore import bench_explore_start  # the first gait, the MuJoCo cross-check of the point shown
    res.update(bench_explore_start(bare_ms=bare))
    if "explore_crosscheck_maps" not in res and "explore_crosscheck_ms" in res and res.get("mujoco_bare_step_ms"):
        res["explore_crosscheck_maps"] = res["explore_crosscheck_ms"] / res["mujoco_bare_step_ms"]
    if paper:
        res.update(bench_paper())
        res.update(bench_crosscheck())
    return res


def _check(argv: Sequence[str] | None, prog: str | None) -> argparse.Namespace:
    ap = Parser(prog=prog_name("mjgait.bench", prog), description=__doc__.split("\n")[0])
    add_json(ap, "where to write the JSON (default stdout)", default="-")
    ap.add_argument("--paper", action="store_true", help="also time the whole paper and a grid's peak memory")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (for smoke tests)")
    args = ap.parse_args(argv)
    check_outputs({"--json": args.json})  # before any benchmark
    return args


def _bench(args: argparse.Namespace) -> int:
    res = run_benchmarks(paper=args.paper, quick=args.quick)
    text = json.dumps(res, indent=2)
    if args.json == "-":
        print(text)
    else:
        write_text(args.json, text + "\n")
    return 0


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 done, 2 bad input, 3 the JSON could not be written, 4 internal error, 130 interrupted."""
    return run_command(prog_name("mjgait.bench", prog), lambda: _check(argv, prog), _bench,
                       io_what="cannot write output")


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.bench"))
