"""Compile mjgait's numba code ahead of time: ``python -m mjgait.cli.precompile``.

The first run after an install otherwise spends ~15-20 s compiling (2 cores). This runs the
paths a run takes, so that numba's cache (see :mod:`mjgait.infra.jit`: next to the sources, or under
``NUMBA_CACHE_DIR``) holds them: the nominal gait from a cold start (Newton, Floquet
multipliers, the recorded step and its measures), a step with joint torques (their longer
state) and the MuJoCo engine's compiled step loop. ``make`` runs it after installing; the
wheel's build step runs it in the build tree.
"""

from __future__ import annotations

import sys
import time

__all__ = ["warm_up", "main"]


def warm_up() -> float:
    """Compile (or load from the cache) the compiled functions of a run; returns the seconds spent."""
    t0 = time.perf_counter()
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


def _check(argv: list[str] | None, prog: str | None) -> None:
    from mjgait.cli.common import Parser, prog_name

    Parser(prog=prog_name("mjgait.cli.precompile", prog), description=__doc__.split("\n")[0]).parse_args(argv)


def _compile(prog: str) -> int:
    dt = warm_up()
    print(f"{prog}: compiled code ready in {dt:.1f} s", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 compiled, 2 arguments given, 3 the cache could not be written, 4 an internal error
    (the nominal gait failed while compiling), 130 interrupted."""
    from mjgait.cli.common import prog_name, run_command

    name = prog_name("mjgait.cli.precompile", prog)
    return run_command(name, lambda: _check(argv, prog), lambda _: _compile(name))


if __name__ == "__main__":
    sys.exit(main())
