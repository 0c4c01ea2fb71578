"""The ``mjgait`` command (also ``python -m mjgait``): one entry point with subcommands.

    mjgait run ...       a periodic gait, its measures, videos and figures (python -m mjgait.cli.run)
    mjgait walk ...      N steps from the periodic gait, perturbed (python -m mjgait.cli.walk)
    mjgait sweep STUDY   a study by name or file (python -m mjgait.cli.sweep)
    mjgait paper ...     every study of the paper and a report (python -m mjgait.cli.paper)
    mjgait bench ...     benchmark medians as JSON (python -m mjgait.cli.bench)
    mjgait crosscheck    both engines over the crouch, push-off, hip sweeps (python -m mjgait.cli.crosscheck)
    mjgait studies       the shipped studies, with their titles and figures
    mjgait explore ...   the interactive explorer, a local web page (python -m mjgait.explore)
    mjgait --version

Each subcommand takes the options of its module; ``mjgait SUB --help`` lists them.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from mjgait._version import __version__

__all__ = ["main", "SUBCOMMANDS"]

#: subcommand -> (module with main(argv) -> int, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("mjgait.cli.run", "find the periodic gait at one point; measures, JSON, videos, figures, export"),
    "walk": ("mjgait.cli.walk", "walk N steps from the periodic gait: floor contact, floor steps, push-off duration"),
    "sweep": ("mjgait.cli.sweep", "run one study (a shipped study's name or a study file)"),
    "paper": ("mjgait.cli.paper", "run every study of the paper and write a Markdown report"),
    "bench": ("mjgait.cli.bench", "benchmark medians as JSON"),
    "crosscheck": ("mjgait.cli.crosscheck", "run the sweeps in both engines and compare them at every common point"),
    "studies": ("mjgait.cli", "list the shipped studies"),
    "explore": ("mjgait.explore", "the interactive explorer: a local web page (needs the 'explore' extra)"),
}


def _usage() -> str:
    lines = [f"usage: mjgait [--version] {{{','.join(SUBCOMMANDS)}}} ...", "",
             "The planar passive-knee walker of 'How crouch gait can dynamically induce stiff-knee gait'.", "",
             "subcommands:"]
    lines += [f"  {name:<11} {text}" for name, (_, text) in SUBCOMMANDS.items()]
    lines += ["", "'mjgait SUBCOMMAND --help' lists a subcommand's options.",
              "Exit codes: 0 done, 1 no gait found, 2 bad input, 3 infrastructure or I/O failure, 130 interrupted."]
    return "\n".join(lines)


def list_studies(argv: Sequence[str] | None = None) -> int:
    """``mjgait studies``: one line per shipped study (name, kind, figure, title)."""
    from mjgait.studies.machinery.catalog import shipped_studies

    if argv:
        print(f"mjgait studies: error: takes no arguments, got {' '.join(argv)!r}", file=sys.stderr)
        return 2
    entries = shipped_studies()
    print(f"{'name':<36}{'kind':<7}{'figure':<8}title")
    for e in entries:
        print(f"{e.name:<36}{e.kind:<7}{e.figure or '-':<8}{e.title}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(_usage())
        return 0 if args else 2
    if args[0] == "--version":
        print(f"mjgait {__version__}")
        return 0
    sub, rest = args[0], args[1:]
    if sub not in SUBCOMMANDS:
        print(f"mjgait: error: unknown subcommand {sub!r} (choose from {', '.join(SUBCOMMANDS)})", file=sys.stderr)
        return 2
    if sub == "studies":
        return list_studies(rest)
    module = importlib.import_module(SUBCOMMANDS[sub][0])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
