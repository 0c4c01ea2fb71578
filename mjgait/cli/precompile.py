"""Compile mjgait's numba code ahead of time: ``python -m mjgait.cli.precompile``.

The first run after an install otherwise spends ~15-20 s compiling (2 cores). This runs the
paths a run takes, so that numba's cache (see :mod:`mjgait.infra.jit`: next to the sources, or under
``NUMBA_CACHE_DIR``) holds them: the nominal gait from a cold start (Newton, Floquet
multipliers, the recorded step and its measures), a step with joint torques (their longer
state) and the MuJoCo engine's compiled step loop. ``make`` runs it after installing; the
wheel's build step runs it in the build tree.

Compiling is single-threaded, so the parts compile in parallel processes first, in two stages
(:data:`STAGES`: the analytic right-hand side beside the MuJoCo loop, then the analytic integrator beside
the rest of the analytic step, which load the right-hand side they share from the cache), each writing
its functions to the cache; the final pass in this process then loads them and compiles whatever no part
covered. ``--serial`` (or ``MJGAIT_PRECOMPILE_SERIAL=1``) does all of it in this
process only. Where the cache already holds the compiled code for these sources, the parallel parts
are skipped (they would only load it again).

``--bytecode`` also writes Python's bytecode (``.pyc``) for every module that mjgait's commands import
(:func:`write_bytecode`; in this process while the first stage compiles, and once more at the end for the
modules compiling imported), for an install made with ``pip install --no-compile``, as ``make`` makes
it: pip byte-compiles every module of every dependency (some 8000 files, about 26 s of a 39 s install on
2 cores), of which a run imports about 1650 (about 3 s). Where ``PYTHONDONTWRITEBYTECODE`` is unset, Python
writes the ``.pyc`` of a module it imports anyway; where it is set, this is what keeps imports fast.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Callable

__all__ = ["warm_up", "write_bytecode", "compile_part", "PARTS", "STAGES", "BYTECODE_IMPORTS", "main"]

#: the parts compiled in parallel processes before the final pass (see :func:`compile_part`), in stages: the
#: right-hand side, which both the integrator and the rest of the step call, beside the MuJoCo loop; then the
#: integrator beside the rest of the step, which load the right-hand side from the cache (compiled in both at
#: once, it cost about 15 s of CPU twice)
STAGES = (("rhs", "mujoco"), ("integrator", "step"))
PARTS = tuple(part for stage in STAGES for part in stage)

#: what :func:`write_bytecode` imports: a run's analytic and MuJoCo code (it may run before the compile has
#: imported them), the command lines, the figures and videos, the explorer's server and web framework, the
#: cluster backend (those missing, an extra not installed, are left out)
BYTECODE_IMPORTS = (
    "mjgait.engines.analytic.engine", "mjgait.engines.mujoco.engine", "mjgait.gait.continuation",
    "mjgait.cli", "mjgait.run", "mjgait.cli.paper", "mjgait.cli.sweep", "mjgait.cli.crosscheck", "mjgait.studies",
    "mjgait.viz.render", "mjgait.viz.plots", "mjgait.viz.stick", "mediapy", "matplotlib.pyplot", "tqdm",
    "mjgait.explore.server", "starlette.applications", "starlette.responses", "starlette.routing",
    "starlette.staticfiles", "uvicorn", "uvicorn.main", "dask.distributed",
)


def compile_part(part: str) -> None:
    """Compile one of :data:`PARTS` into the cache: ``rhs``, the right-hand side that the integrator and the
    rest of the step both call (with and without joint torques; its contact and knee modes are flags at run
    time, so one compile covers them); ``integrator``, the compiled phase integrator and the right-hand side
    it inlines (with and without joint torques); ``step``, the rest of an analytic step
    (section, impacts, drift projection, the event functions), driven by the SciPy integrator so that the
    compiled integrator is not compiled here too; ``mujoco``, the MuJoCo engine's compiled loop."""
    import numpy as np

    from mjgait.walker.params import WalkerParams

    p = WalkerParams()
    if part == "rhs":
        from mjgait.engines.analytic.dynamics import CONTACT_ARC, compiled_model
        from mjgait.engines.analytic.integrate import phase_rhs
        from mjgait.walker.geometry import model_arrays
        from mjgait.walker.section import heuristic_guess, section_to_full

        Q, Qd, _ = section_to_full(heuristic_guess(p), p)
        for q in (p, p.replace(knee_const_Nm=0.5, knee_k_Nm_per_rad=0.1)):  # the modes are flags at run time
            model = compiled_model(model_arrays(q))
            y = np.concatenate([Q, Qd, np.zeros(4)]) if model.torque_on else np.concatenate([Q, Qd])
            phase_rhs(y, model, CONTACT_ARC, False, 0.0)
    elif part == "integrator":
        from mjgait.engines.analytic.dynamics import compiled_model
        from mjgait.engines.analytic.integrate import N_EV, integrate_phase, phase_limits, phase_mode
        from mjgait.walker.geometry import model_arrays
        from mjgait.walker.section import heuristic_guess, section_to_full

        Q, Qd, _ = section_to_full(heuristic_guess(p), p)
        for q in (p, p.replace(knee_const_Nm=0.5, knee_k_Nm_per_rad=0.1)):
            model = compiled_model(model_arrays(q))
            y = np.concatenate([Q, Qd, np.zeros(4)]) if model.torque_on else np.concatenate([Q, Qd])
            rec = (np.empty(1), np.empty((1, 12)), np.full(N_EV, np.inf))
            integrate_phase(y, 0.0, 1e-3, 1e-3, model, phase_mode(0, False, 0.0),
                            phase_limits(1e-10, 1e-12, 0.05, 0.1, 0.0, 0.0), np.ones(N_EV, dtype=np.int64), rec, 0)
    elif part == "step":
        from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions
        from mjgait.walker.section import heuristic_guess

        eng = AnalyticEngine(StepOptions(integrator="scipy"))
        v = heuristic_guess(p)
        eng.step(v, p, record=True)
        eng.step(v, p.replace(knee_const_Nm=0.5, knee_k_Nm_per_rad=0.1), record=True)
    elif part == "mujoco":
        try:
            from mjgait.engines.mujoco.engine import MujocoEngine
        except ImportError:
            return
        MujocoEngine()
    else:
        raise ValueError(f"unknown part {part!r} (choose from {', '.join(PARTS)})")


def _compile_parts_in_parallel(meanwhile: Callable[[], object] | None = None) -> None:
    """:data:`STAGES` one after the other, each stage's parts in one child process each, at once; a part that
    fails is left to the final pass. ``meanwhile`` runs in this process while the first stage compiles (its
    MuJoCo loop takes a third of the right-hand side's time, which leaves a core free)."""
    code = "import sys; from mjgait.cli.precompile import compile_part; compile_part(sys.argv[1])"
    for i, stage in enumerate(STAGES):
        procs = [subprocess.Popen([sys.executable, "-c", code, part], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL) for part in stage]
        if i == 0 and meanwhile is not None:
            meanwhile()
        for pr in procs:
            pr.wait()


def _already_cached() -> bool:
    """Whether numba's cache already holds the analytic integrator and the MuJoCo loop for these sources (the
    package-wide source stamp of :mod:`mjgait.infra.jit` is in each index): then the parallel parts would only
    start processes that load it again. False where it cannot tell."""
    try:
        from mjgait.engines.analytic.integrate import integrate_phase
        funcs = [integrate_phase]
        try:
            from mjgait.engines.mujoco import kernel
        except ImportError:
            pass
        else:
            funcs.append(kernel.advance)
        return all(len(f._cache._cache_file._load_index()) > 0 for f in funcs)
    except Exception:  # a numba without these internals: compile the parts in parallel anyway
        return False


def warm_up(parallel: bool = True, meanwhile: Callable[[], object] | None = None) -> float:
    """Compile (or load from the cache) the compiled functions of a run; returns the seconds spent.
    ``parallel``: compile :data:`PARTS` in parallel processes first (see the module docstring).
    ``meanwhile``: other work of this process, run while the first stage of parts compiles (or first, where
    there are none)."""
    t0 = time.perf_counter()
    if parallel and not _already_cached():
        _compile_parts_in_parallel(meanwhile)
    elif meanwhile is not None:
        meanwhile()
    from mjgait.engines.registry import get_engine
    from mjgait.gait.continuation import find_gait
    from mjgait.walker.params import WalkerParams

    p = WalkerParams()
    g = find_gait(p)
    if not g.periodic:
        raise RuntimeError(f"the nominal gait failed while compiling: {g.reason}")
    r = get_engine("analytic").step(g.fixed_point, p.replace(knee_const_Nm=0.5, knee_k_Nm_per_rad=0.1))
    if not r.ok:
        raise RuntimeError(f"the step with joint torques failed while compiling: {r.reason}")
    try:  # the MuJoCo engine's compiled step loop (made when the engine is)
        from mjgait.engines.mujoco.engine import MujocoEngine
    except ImportError:
        pass
    else:
        MujocoEngine()
    return time.perf_counter() - t0


def write_bytecode(imports: tuple[str, ...] = BYTECODE_IMPORTS) -> int:
    """Import ``imports`` (those that fail to import are skipped), then write the bytecode of every module
    this process has loaded from a ``.py`` file whose ``.pyc`` is missing or out of date (``compileall``'s
    check: the source's time stamp and size). Call it after :func:`warm_up`, which imports the engines.
    Returns the number of modules looked at."""
    import compileall
    import importlib

    for name in imports:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 - an optional extra that is not installed, a backend that cannot load
            continue
    files = sorted({f for m in list(sys.modules.values())
                    if isinstance(f := getattr(m, "__file__", None), str) and f.endswith(".py")})
    for f in files:
        compileall.compile_file(f, quiet=2)
    return len(files)


def _check(argv: list[str] | None, prog: str | None):
    from mjgait.cli.common import Parser, prog_name

    ap = Parser(prog=prog_name("mjgait.cli.precompile", prog), description=__doc__.split("\n")[0])
    ap.add_argument("--serial", action="store_true", help="compile in this process only (no parallel parts)")
    ap.add_argument("--bytecode", action="store_true",
                    help="also write the .pyc of every module a run imports (after pip install --no-compile)")
    return ap.parse_args(argv)


def _compile(prog: str, args) -> int:
    serial = args.serial or os.environ.get("MJGAIT_PRECOMPILE_SERIAL", "").strip() not in ("", "0")
    # the bytecode first beside the compiling parts, then once more for what compiling imported besides
    dt = warm_up(parallel=not serial, meanwhile=write_bytecode if args.bytecode else None)
    print(f"{prog}: compiled code ready in {dt:.1f} s", file=sys.stderr)
    if args.bytecode:
        t0 = time.perf_counter()
        n = write_bytecode()
        print(f"{prog}: bytecode of {n} modules ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 compiled, 2 bad arguments, 3 the cache could not be written, 4 an internal error
    (the nominal gait failed while compiling), 130 interrupted."""
    from mjgait.cli.common import prog_name, run_command

    name = prog_name("mjgait.cli.precompile", prog)
    return run_command(name, lambda: _check(argv, prog), lambda args: _compile(name, args))


if __name__ == "__main__":
    sys.exit(main())
