"""Output files of the command lines: probed before any simulation, written atomically.

:func:`probe_output` checks that a file can be written (by creating and removing a
temporary file beside it) and :func:`probe_out_dir` that an output folder can be made;
each returns a one-line problem or None, and the CLIs call them for every output before
solving (exit 2). :func:`write_text` writes to a temporary file beside the target and
renames it over the target (a device such as ``/dev/full`` or a FIFO is written
directly), as :func:`save_figure` does for a matplotlib figure; an ``OSError`` while
writing reaches the CLI, which exits 3 with one line.

:data:`EXIT_CODES`: the exit codes shared by every command, shown in each ``--help``
(:mod:`mjgait.cli.common` maps errors to them).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["EXIT_CODES", "EXIT_EPILOG", "EXIT_INTERNAL", "atomic_path", "flush_stdout", "probe_out_dir",
           "probe_output", "same_file", "save_figure", "write_json", "write_text"]

#: the exit code of an unexpected internal error (a bug: one line naming the log with the traceback)
EXIT_INTERNAL = 4
EXIT_CODES = {0: "done", 1: "no periodic gait / no stable start gait", 2: "bad input (one line, before any "
              "simulation)", 3: "infrastructure or I/O failure (one line)",
              EXIT_INTERNAL: "internal error (one line naming the log file with the traceback)",
              130: "interrupted"}
EXIT_EPILOG = "exit status: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items())


def _tmp_beside(path: str) -> str:
    d, name = os.path.split(os.path.abspath(path))
    return os.path.join(d, f".{name}.{os.getpid()}.tmp")


def _is_special(path: str) -> bool:
    try:
        return not stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False


def probe_output(path: str, what: str) -> str | None:
    """A one-line reason why ``path`` cannot be written, or None ("-" is stdout: fine)."""
    if path == "-":
        return None
    if not path:
        return f"{what}: empty file name"
    if os.path.isdir(path):
        return f"{what}: {path!r} is a directory"
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        return f"{what}: directory {os.path.dirname(path) or '.'!r} does not exist"
    try:
        if _is_special(path):  # a device or FIFO: written in place
            with open(path, "ab"):
                pass
            return None
        tmp = _tmp_beside(path)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        os.close(fd)
        os.unlink(tmp)
        if os.path.exists(path) and not os.access(path, os.W_OK):
            return f"{what}: {path!r} is not writable"
    except OSError as e:
        return f"{what}: {path!r} is not writable ({e.strerror or e})"
    return None


def probe_out_dir(path: str, what: str) -> str | None:
    """A one-line reason why the output folder ``path`` cannot be used, or None: it must be a
    folder, or not exist yet below a folder that can be written into (nothing is created here)."""
    if not path:
        return f"{what}: empty folder name"
    if os.path.exists(path) and not os.path.isdir(path):
        return f"{what}: {path!r} exists and is not a folder"
    d = os.path.abspath(path)
    while not os.path.exists(d):
        d = os.path.dirname(d)
    if not os.path.isdir(d):
        return f"{what}: {path!r} lies below {d!r}, which is not a folder"
    if not os.access(d, os.W_OK | os.X_OK):
        return f"{what}: {d!r} is not writable"
    return None


def same_file(a: str | None, b: str | None) -> bool:
    """Whether two output paths name one file (``a.png`` and ``./a.png`` do; ``-`` is stdout)."""
    return bool(a and b and a != "-" and b != "-" and os.path.realpath(a) == os.path.realpath(b))


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` through a temporary file beside ``path`` renamed over it (fsync'ed)."""
    path = str(path)
    with atomic_path(path, make_parent=False) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        if not _is_special(str(tmp)):
            os.fsync(fh.fileno())


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG, SVG or PDF by the suffix of ``path``, through a temporary
    file renamed into place (a half-written figure never replaces a good one); returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".").lower() or None)
    return path


def flush_stdout(prog: str, *, quiet: bool = False) -> bool:
    """Flush stdout; True when that worked. On failure (a full device, a closed pipe) stdout is
    pointed at the null device, so that Python's own flush at exit has nothing left to complain
    about ("Exception ignored ..."), and one line ``<prog>: error: cannot write to stdout: ...``
    goes to stderr (not with ``quiet``: an error was said already); likewise when the process
    started with stdout closed."""
    import sys

    if sys.stdout is None:  # started with stdout closed: what the command printed is lost
        if not quiet:
            print(f"{prog}: error: cannot write to stdout: it is closed", file=sys.stderr, flush=True)
        return False
    try:
        sys.stdout.flush()
        return True
    except (OSError, ValueError) as e:
        try:
            fd = os.open(os.devnull, os.O_WRONLY)
            os.dup2(fd, sys.stdout.fileno())
            os.close(fd)
        except (OSError, ValueError, AttributeError):
            pass
        if not quiet and isinstance(e, OSError):
            try:
                print(f"{prog}: error: cannot write to stdout: {e.strerror or e}", file=sys.stderr, flush=True)
            except (OSError, ValueError):
                pass
        return False


def write_json(dest: str, obj: object) -> None:
    """A command's ``--json`` output: one line on stdout for ``-``, else an indented file (write_text)."""
    import json
    import sys

    text = json.dumps(obj, indent=None if dest == "-" else 2)
    if dest == "-":
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    else:
        write_text(dest, text + "\n")


@contextmanager
def atomic_path(path: str | os.PathLike, *, make_parent: bool = True) -> Iterator[Path]:
    """A temporary path beside ``path`` with the same suffix (writers that pick the format from
    it keep working), renamed over ``path`` when the block ends without an error and removed
    otherwise; a device or FIFO is written directly. Creates the parent folder (``make_parent``)."""
    target = Path(path)
    if make_parent:
        target.parent.mkdir(parents=True, exist_ok=True)
    if _is_special(str(target)):
        yield target
        return
    tmp = target.with_name(f".{target.stem}.{os.getpid()}.tmp{target.suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
