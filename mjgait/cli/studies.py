"""``mjgait studies``: one line per shipped study (name, kind, figure, title)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from mjgait.cli.common import BadInput, prog_name, run_command

__all__ = ["main", "list_studies"]


def _check(argv: Sequence[str] | None) -> None:
    if argv:
        raise BadInput(f"takes no arguments, got {' '.join(argv)!r}")


def list_studies() -> int:
    """Print the shipped studies' table on stdout."""
    from mjgait.studies.machinery.catalog import shipped_studies

    entries = shipped_studies()
    print(f"{'name':<36}{'kind':<7}{'figure':<8}title")
    for e in entries:
        print(f"{e.name:<36}{e.kind:<7}{e.figure or '-':<8}{e.title}")
    return 0


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Exit codes: 0 listed, 2 arguments given, 3 stdout could not be written."""
    return run_command(prog_name("mjgait.cli.studies", prog), lambda: _check(argv), lambda _: list_studies())


if __name__ == "__main__":
    sys.exit(main(prog="python -m mjgait.cli.studies"))
