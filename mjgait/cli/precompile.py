"""Compile mjgait's numba code ahead of time: ``python -m mjgait.cli.precompile``.

The first run after an install otherwise spends ~15-20 s compiling (2 cores). This runs the
paths a run takes, so that numba's cache (see :mod:`mjgait.infra.jit`: next to the sources, or under
``NUMBA_CACHE_DIR``) holds them: the nominal gait from a cold start (Newton, Floquet
multipliers, the recorded step and its measures), a step with joint torques (their longer
state) and the MuJoCo engine's compiled step loop. ``make`` runs it after installing; the
wheel's build step runs it in the build tree.

Compiling is single-threaded, so the independent parts compile in parallel processes first
(:data:`PARTS`: the analytic integrator, the rest of the analytic step, the MuJoCo loop), each
writing its functions to the cache; the final pass in this process then loads them and compiles
whatever no part covered. ``--serial`` (or ``MJGAIT_PRECOMPILE_SERIAL=1``) does all of it in this
process only. Where the cache already holds the compiled code for these sources, the parallel parts
are skipped (they would only load it again).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

__all__ = ["warm_up", "compile_part", "PARTS", "main"]

#: the parts compiled in parallel processes before the final pass (see :func:`compile_part`)
PARTS = ("integrator", "step", "mujoco")


def compile_part(part: str) -> None:
    """Compile one of :data:`PARTS` into the cache: ``integrator``, the compiled phase integrator and the
    right-hand side it inlines (with and without joint torques); ``step``, the rest of an analytic step
    (section, impacts, drift projection, the event functions), driven by the SciPy integrator so that the
    compiled integrator is not compiled here too; ``mujoco``, the MuJoCo engine's compiled loop."""
    import numpy as np

    from mjgait.walker.params import WalkerParams

    p = WalkerParams()
    if part == "integrator":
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


def _compile_parts_in_parallel() -> None:
    """:data:`PARTS` in one child process each, at once; a part that fails is left to the final pass."""
    code = "import sys; from mjgait.cli.precompile import compile_part; compile_part(sys.argv[1])"
    procs = [subprocess.Popen([sys.executable, "-c", code, part], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for part in PARTS]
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


def warm_up(parallel: bool = True) -> float:
    """Compile (or load from the cache) the compiled functions of a run; returns the seconds spent.
    ``parallel``: compile :data:`PARTS` in parallel processes first (see the module docstring)."""
    t0 = time.perf_counter()
    if parallel and not _already_cached():
        _compile_parts_in_parallel()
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


def _check(argv: list[str] | None, prog: str | None):
    from mjgait.cli.common import Parser, prog_name

    ap = Parser(prog=prog_name("mjgait.cli.precompile", prog), description=__doc__.split("\n")[0])
    ap.add_argument("--serial", action="store_true", help="compile in this process only (no parallel parts)")
    return ap.parse_args(argv)


def _compile(prog: str, args) -> int:
    serial = args.serial or os.environ.get("MJGAIT_PRECOMPILE_SERIAL", "").strip() not in ("", "0")
    dt = warm_up(parallel=not serial)
    print(f"{prog}: compiled code ready in {dt:.1f} s", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 compiled, 2 bad arguments, 3 the cache could not be written, 4 an internal error
    (the nominal gait failed while compiling), 130 interrupted."""
    from mjgait.cli.common import prog_name, run_command

    name = prog_name("mjgait.cli.precompile", prog)
    return run_command(name, lambda: _check(argv, prog), lambda args: _compile(name, args))


if __name__ == "__main__":
    sys.exit(main())
