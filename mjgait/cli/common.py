"""What every command line shares: one parser, the shared options, one mapping of errors to exit codes.

* :class:`Parser`: argparse whose errors are one line (exit 2), not usage plus a message;
* option groups: :func:`add_engine`, :func:`add_gait_params` (``--crouch``, ``--pushoff``,
  ``--hip-k`` with units and ranges from WalkerParams' field metadata), :func:`add_workers`,
  :func:`add_json` and :func:`add_out`; :func:`check_outputs` probes every output before any
  simulation and refuses two outputs that name one file;
* :func:`run_command`: runs a command's two phases and maps what they raise to the exit codes of
  :data:`mjgait.infra.outputs.EXIT_CODES`: bad input 2, I/O and infrastructure 3, an unexpected
  internal error 4 (one line naming a log file that holds the traceback), Ctrl-C 130, each one
  line on stderr; stdout is flushed before the exit code is returned, so that a full device or
  a closed pipe is one more such line, not Python's "Exception ignored" at exit.

Each message starts with the command's name as typed: ``mjgait run`` from the ``mjgait``
command, ``python -m mjgait.run`` when run as a module (:func:`prog_name`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

from mjgait.cli import sigint_watch
from mjgait.engines.base import ENGINE_NAMES
from mjgait.infra.outputs import EXIT_EPILOG, EXIT_INTERNAL, flush_stdout, probe_out_dir, probe_output, same_file
from mjgait.walker.params import ParamError, WalkerParams, range_text

__all__ = ["BadInput", "Parser", "prog_name", "finite_float", "add_engine", "add_gait_params", "gait_params",
           "add_workers", "default_workers", "add_json", "add_out", "check_outputs", "run_command", "say",
           "DEFAULT_ENGINE", "GAIT_OPTIONS", "EXIT_EPILOG", "EXIT_INTERNAL"]

_T = TypeVar("_T")


class BadInput(Exception):
    """A command's input is wrong: one line on stderr, exit 2."""


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (exit 2, through :func:`run_command`) instead of usage + message."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("epilog", EXIT_EPILOG)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        raise BadInput(message)


def prog_name(module: str, prog: str | None) -> str:
    """The command's name in usage and error lines: ``prog`` when given (the ``mjgait`` command
    passes ``mjgait run``), else ``python -m <module>``."""
    return prog or f"python -m {module}"


def say(prog: str, msg: str) -> None:
    """One line ``<prog>: <msg>`` on stderr."""
    print(f"{prog}: {msg}", file=sys.stderr, flush=True)


def finite_float(name: str) -> Callable[[str], float]:
    """An argparse type: a finite number (a one-line error names the option otherwise)."""

    def conv(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number, got {text!r}")
        return x

    return conv


#: the engine of ``mjgait run`` and ``mjgait walk`` when --engine is not given
DEFAULT_ENGINE = "mujoco"


def add_engine(p: argparse.ArgumentParser, *, default: str | None, help: str) -> None:
    """``--engine`` with the engines of :data:`mjgait.engines.base.ENGINE_NAMES`."""
    p.add_argument("--engine", choices=ENGINE_NAMES, default=default, help=help)


#: (option, WalkerParams field, metavar, what it is): help and checks from the field's metadata
GAIT_OPTIONS = (("--crouch", "crouch_deg", "DEG", "stance knee flexion (crouch) angle"),
                ("--pushoff", "pushoff_Ns", "NS", "push-off impulse"),
                ("--hip-k", "hip_k_Nm_per_rad", "NM_PER_RAD", "hip spring stiffness"))


def add_gait_params(p: argparse.ArgumentParser) -> None:
    """``--crouch``, ``--pushoff`` and ``--hip-k``: help with the unit, the allowed range (e.g.
    ``0 <= DEG < 60 deg``) and the default, all from WalkerParams' field metadata; ``--preset``
    (a classic passive walker, :mod:`mjgait.walker.presets`) and ``--slope``."""
    defaults = {f.name: f.default for f in dataclasses.fields(WalkerParams)}
    for flag, name, metavar, what in GAIT_OPTIONS:
        p.add_argument(flag, type=finite_float(flag), default=defaults[name], metavar=metavar,
                       help=f"{what}, {range_text(name, metavar)} (default {defaults[name]:g})")
    from mjgait.walker.presets import PRESETS

    p.add_argument("--preset", default=None, metavar="NAME",
                   help=f"a classic passive walker on a slope: {', '.join(PRESETS)} (docs/classic.md); "
                        "the gait options given with it change it, each only where it differs from its default")
    p.add_argument("--slope", type=finite_float("--slope"), default=None, metavar="DEG",
                   help=f"floor slope, downhill positive, {range_text('slope_deg', 'DEG')} "
                        "(default 0, or the preset's)")
    p.add_argument("--knee-stop", default="lock", metavar="RULE",
                   help="the swing knee's stop: lock (the paper's: locked from knee strike to heel strike; the "
                        "default) or unilateral (it releases the knee when holding it would need a pull)")


def gait_params(args: argparse.Namespace) -> WalkerParams:
    """The WalkerParams of the gait options (ParamError, exit 2, when one is out of range)."""
    preset = getattr(args, "preset", None)
    slope = getattr(args, "slope", None)
    extra = {} if slope is None else {"slope_deg": slope}
    if getattr(args, "knee_stop", "lock") != "lock":  # WalkerParams checks the rule (one line, exit 2)
        extra["knee_stop"] = args.knee_stop
    if preset is None:
        return WalkerParams(crouch_deg=args.crouch, pushoff_Ns=args.pushoff, hip_k_Nm_per_rad=args.hip_k, **extra)
    d = WalkerParams()
    given = {name: getattr(args, flag[2:].replace("-", "_")) for flag, name, _, _ in GAIT_OPTIONS}
    changes = {k: v for k, v in given.items() if v != getattr(d, k)}
    return WalkerParams.preset(preset, **changes, **extra)


def default_workers() -> int:
    """Worker processes when ``--workers`` is not given: 2, or 1 on a single core."""
    return min(2, os.cpu_count() or 1)


def _max_workers() -> int:
    from mjgait.studies.machinery.executors import MAX_WORKERS

    return MAX_WORKERS


def _workers(text: str) -> int:
    hi = _max_workers()
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 1 <= n <= hi:
        raise argparse.ArgumentTypeError(f"must be in 1..{hi}, got {n}")
    return n


def add_workers(p: argparse.ArgumentParser, help: str | None = None) -> None:
    """``--workers N`` (1..MAX_WORKERS; default None: :func:`default_workers`)."""
    p.add_argument("--workers", type=_workers, default=None, metavar="N",
                   help=help or f"local worker processes, 1..{_max_workers()} (1: run in this process; "
                                "default: min(2, cores))")


def add_json(p: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    """``--json PATH|-``: a file, or stdout with ``-``."""
    p.add_argument("--json", metavar="PATH|-", default=default, help=help)


def add_out(p: argparse.ArgumentParser, help: str, *, required: bool = False) -> None:
    """``--out DIR``: an output folder."""
    p.add_argument("--out", metavar="DIR", default=None, required=required, help=help)


def check_outputs(files: dict[str, str | None], folders: dict[str, str | None] | None = None) -> None:
    """Probe every output (option -> path, None: not given) before any simulation; BadInput (exit
    2) for the first that cannot be written, and for two options that name one file."""
    for opt, path in (folders or {}).items():
        if path is not None:
            msg = probe_out_dir(path, opt)
            if msg:
                raise BadInput(msg)
    given = [(opt, path) for opt, path in files.items() if path is not None]
    for opt, path in given:
        msg = probe_output(path, opt)
        if msg:
            raise BadInput(msg)
    for i, (oa, pa) in enumerate(given):
        for ob, pb in given[i + 1:]:
            if same_file(pa, pb):
                raise BadInput(f"{oa} and {ob} name the same file {pa!r}")


def _is(e: BaseException, module: str, name: str) -> bool:
    """``isinstance(e, module.name)`` without importing ``module`` (not imported: it cannot be)."""
    m = sys.modules.get(module)
    cls = getattr(m, name, None) if m is not None else None
    return isinstance(cls, type) and isinstance(e, cls)


def _one_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _internal_error(prog: str, e: BaseException) -> int:
    """Write the traceback to a new log file of its own (mode 0600, never an existing file) in the
    temporary folder and say where, in one line."""
    import tempfile
    import traceback

    from mjgait._version import __version__

    try:
        slug = "-".join(w for w in prog.replace(".", " ").split() if w not in ("python", "-m"))
        fd, path = tempfile.mkstemp(prefix=f"{slug}-", suffix=".log")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(f"{prog} (mjgait {__version__}), {' '.join(sys.argv)}\n")
            fh.write("".join(traceback.format_exception(e)))
        where = f"the traceback is in {path}"
    except OSError as le:
        where = f"no log file could be written ({le.strerror or le})"
    say(prog, f"internal error: {type(e).__name__}: {_one_line(e)}; {where}; please report it")
    return EXIT_INTERNAL


def _exit_code(prog: str, e: BaseException, *, phase: str, io_what: str, interrupted: str) -> int:
    """The exit code of an exception (its one line said on stderr)."""
    if isinstance(e, KeyboardInterrupt):
        say(prog, interrupted)
        return 130
    if isinstance(e, (BadInput, ParamError)) or _is(e, "mjgait.studies.machinery.files", "StudyError") or (
            phase == "check" and isinstance(e, ValueError)):
        say(prog, f"error: {_one_line(e)}")
        return 2
    if _is(e, "mjgait.studies.machinery.executors", "InfrastructureError"):
        say(prog, f"error: infrastructure failure: {_one_line(e)}")
        return 3
    if _is(e, "mjgait.viz.render", "GLUnavailableError"):
        say(prog, f"error: {_one_line(e)}")
        return 3
    if isinstance(e, OSError):
        say(prog, f"error: {io_what}: {_one_line(e)}")
        return 3
    return _internal_error(prog, e)


def run_command(prog: str, check: Callable[[], _T], act: Callable[[_T], int | None], *,
                io_what: str = "I/O failure", interrupted: str = "interrupted") -> int:
    """Run a command: ``check()`` (parse and validate: nothing simulated or written yet), then
    ``act(checked)`` (its exit code: 0 done, 1 no gait found or the like). Errors become exit codes,
    each with one line on stderr: bad input (BadInput, ParamError, StudyError; any ValueError while
    checking) 2; OSError (``io_what`` says what failed) and InfrastructureError 3; an unexpected
    internal error 4 (the traceback in a log file); KeyboardInterrupt 130 (``interrupted`` is
    the line), also where the command's code turned a Ctrl-C into another exception or lost it (a SIGINT
    inside an optional import's C extension: :func:`mjgait.cli.sigint_watch`). stdout is flushed before
    returning: a failed flush is an I/O failure (3)."""
    phase = "check"
    with sigint_watch() as seen:
        try:
            checked = check()
            phase = "act"
            code = int(act(checked) or 0)
        except SystemExit as e:  # argparse after --help: its status, stdout flushed here too
            code = e.code if isinstance(e.code, int) else 0 if e.code is None else 2
            if isinstance(e.code, str):
                say(prog, e.code)
        except (Exception, KeyboardInterrupt) as e:
            code = _exit_code(prog, KeyboardInterrupt() if seen else e, phase=phase, io_what=io_what,
                              interrupted=interrupted)
            flush_stdout(prog, quiet=True)
            return code
    if seen and code != 130:  # a Ctrl-C that the command ran past
        code = _exit_code(prog, KeyboardInterrupt(), phase=phase, io_what=io_what, interrupted=interrupted)
    return code if flush_stdout(prog) else 3
