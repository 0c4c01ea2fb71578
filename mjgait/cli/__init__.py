"""The ``mjgait`` command (also ``python -m mjgait``): one entry point with subcommands.

    mjgait run ...       a periodic gait, its measures, videos and figures (python -m mjgait.run)
    mjgait walk ...      N steps from the periodic gait, perturbed (python -m mjgait.cli.walk)
    mjgait sweep STUDY   a study by name or file (python -m mjgait.cli.sweep)
    mjgait paper ...     every study of the paper and a report (python -m mjgait.cli.paper)
    mjgait bench ...     benchmark medians as JSON (python -m mjgait.bench)
    mjgait crosscheck    both engines over the crouch, push-off, hip sweeps (python -m mjgait.cli.crosscheck)
    mjgait studies       the shipped studies, with their titles and figures
    mjgait explore ...   the interactive explorer, a local web page (python -m mjgait.explore)
    mjgait --version

Each subcommand is a small module of this package with ``main(argv, prog)``; ``mjgait SUB --help``
lists its options. Ctrl-C while a subcommand's module is still being imported (the first second)
is one line and exit 130, as it is later (:func:`mjgait.cli.common.run_command`).
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import threading
from collections.abc import Sequence

from mjgait._version import __version__

__all__ = ["main", "SUBCOMMANDS", "import_or_interrupt", "sigint_watch"]

#: subcommand -> (module with main(argv, prog) -> int, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("mjgait.cli.run", "find the periodic gait at one point; measures, JSON, videos, figures, export"),
    "walk": ("mjgait.cli.walk", "walk N steps from the periodic gait: floor contact, floor steps, push-off duration"),
    "sweep": ("mjgait.cli.sweep", "run one study (a shipped study's name or a study file)"),
    "paper": ("mjgait.cli.paper", "run every study of the paper and write a Markdown report"),
    "bench": ("mjgait.cli.bench", "benchmark medians as JSON"),
    "crosscheck": ("mjgait.cli.crosscheck", "run the sweeps in both engines and compare them at every common point"),
    "studies": ("mjgait.cli.studies", "list the shipped studies"),
    "explore": ("mjgait.explore", "the interactive explorer: a local web page (needs the 'explore' extra)"),
    "patient": ("mjgait.cli.patient", "fit the walker to a patient; the dose of each treatment lever, a report"),
}


def _usage(prog: str) -> str:
    from mjgait.infra.outputs import EXIT_CODES

    lines = [f"usage: {prog} [--version] {{{','.join(SUBCOMMANDS)}}} ...", "",
             "The planar passive-knee walker of 'How crouch gait can dynamically induce stiff-knee gait'.", "",
             "subcommands:"]
    lines += [f"  {name:<11} {text}" for name, (_, text) in SUBCOMMANDS.items()]
    lines += ["", f"'{prog} SUBCOMMAND --help' lists a subcommand's options.",
              "Exit codes: " + ", ".join(f"{k} {v.split(' (')[0]}" for k, v in EXIT_CODES.items()) + "."]
    return "\n".join(lines)


def interrupted(prog: str) -> int:
    """Ctrl-C before a command's own error handling runs: one line, exit 130."""
    try:
        print(f"{prog}: interrupted", file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass
    return 130


@contextlib.contextmanager
def sigint_watch():
    """A block in which a SIGINT is also recorded: yields the list it is appended to, while the signal raises
    KeyboardInterrupt as Python's default handler does. Code run in the block may turn that KeyboardInterrupt
    into something else or lose it (see :func:`import_or_interrupt`); the list says it came. Outside the main
    thread, or where a handler other than Python's default is installed, nothing is changed (the list stays
    empty)."""
    seen: list[int] = []
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield seen
        return

    def on_sigint(signum, frame):  # noqa: ANN001 - a signal handler's signature
        seen.append(signum)
        signal.default_int_handler(signum, frame)

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)


def import_or_interrupt(module: str):
    """``importlib.import_module(module)``, where a Ctrl-C during the import is a KeyboardInterrupt whatever the
    importing code made of it: a SIGINT that lands inside a C extension's own import (numpy importing datetime)
    comes out as an ImportError, and where that import was an optional one (``try: import x`` / ``except
    ImportError``) the import goes on as if nothing had happened. A SIGINT seen while importing
    (:func:`sigint_watch`) turns the import's exception, or its success, into KeyboardInterrupt."""
    with sigint_watch() as seen:
        try:
            mod = importlib.import_module(module)
        except Exception:
            if seen:
                raise KeyboardInterrupt from None
            raise
    if seen:  # lost on its way out: the command would have run to its end
        raise KeyboardInterrupt
    return mod


def main(argv: Sequence[str] | None = None, prog: str = "mjgait") -> int:
    """The ``mjgait`` command: ``prog`` is its name in messages (``python -m mjgait`` as a module)."""
    name = prog
    try:
        args = list(sys.argv[1:] if argv is None else argv)
        if not args or args[0] in ("-h", "--help"):
            return _print(prog, _usage(prog), 0 if args else 2)
        if args[0] == "--version":
            return _print(prog, f"mjgait {__version__}", 0)
        sub, rest = args[0], args[1:]
        if sub not in SUBCOMMANDS:
            print(f"{prog}: error: unknown subcommand {sub!r} (choose from {', '.join(SUBCOMMANDS)})",
                  file=sys.stderr)
            return 2
        name = f"{prog} {sub}"
        module = import_or_interrupt(SUBCOMMANDS[sub][0])  # seconds: numpy, numba, the engines
        if sub == "explore":  # the explorer's command names itself
            return int(module.main(rest) or 0)
        return int(module.main(rest, prog=name) or 0)
    except KeyboardInterrupt:
        return interrupted(name)


def _print(prog: str, text: str, code: int) -> int:
    """``text`` on stdout, then ``code``; 3 with one line when stdout cannot be written."""
    from mjgait.infra.outputs import flush_stdout

    try:
        print(text)
    except OSError as e:
        flush_stdout(prog, quiet=True)
        print(f"{prog}: error: cannot write to stdout: {e.strerror or e}", file=sys.stderr)
        return 3
    return code if flush_stdout(prog) else 3


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli"))
