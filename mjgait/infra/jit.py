"""Compiled code: numba's ``njit`` for mjgait, with a compile cache that survives installs and edits.

Every module with compiled functions imports ``njit`` from here (``from mjgait.infra.jit import njit``),
so that, before any of them is decorated, mjgait's own cache locator is first in numba's list:

* where: next to the sources (``__pycache__``, as numba's in-tree cache) or under
  ``NUMBA_CACHE_DIR`` when that is set; a folder that cannot be written falls back to numba's
  other locations;
* freshness: one stamp for all of mjgait's compiled sources (a SHA-256 of every module that
  defines compiled functions, and of ``params.py``), not numba's per-file stamp. A compiled
  function inlines the functions it calls from other modules, so editing ``dynamics.py`` must
  invalidate ``integrate.py``'s cache too; with per-file stamps it did not.

Compiling everything takes ~15-20 s on a 2-core machine; :mod:`mjgait.cli.precompile` does it ahead
of time: ``python -m mjgait.cli.precompile`` after an install (``make`` runs it), and the wheel's build
step runs it in the build tree where numba is importable, so a wheel ships its compiled code (for
the machine that built it: numba checks the CPU and its own version and recompiles on a mismatch).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from numba import njit
from numba.core import caching, config

__all__ = ["njit", "package_stamp", "source_stamp", "PackageCacheLocator"]

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # mjgait/


def source_stamp(package_dir: Path) -> str:
    """SHA-256 over a package's compiled sources: every module mentioning ``njit``, and params.py."""
    h = hashlib.sha256()
    for path in sorted(Path(package_dir).rglob("*.py")):
        data = path.read_bytes()
        if b"njit" in data or path.name == "params.py":
            h.update(path.relative_to(package_dir).as_posix().encode())
            h.update(b"\0")
            h.update(data)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def package_stamp() -> str:
    """:func:`source_stamp` of mjgait itself (once per process)."""
    return source_stamp(PACKAGE_DIR)


class PackageCacheLocator(caching.InTreeCacheLocator):
    """numba cache locator for mjgait's functions (see the module docstring)."""

    def __init__(self, py_func, py_file) -> None:
        super().__init__(py_func, py_file)
        if config.CACHE_DIR:  # the user chose where caches go
            self._cache_path = os.path.join(config.CACHE_DIR, self.get_suitable_cache_subpath(py_file))

    def get_source_stamp(self) -> str:
        return package_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            Path(py_file).resolve().relative_to(PACKAGE_DIR)
        except (ValueError, OSError):
            return None  # not mjgait's: numba's own locators decide
        return super().from_function(py_func, py_file)


if PackageCacheLocator not in caching.CacheImpl._locator_classes:  # noqa: SLF001 - numba's locator list
    caching.CacheImpl._locator_classes.insert(0, PackageCacheLocator)  # noqa: SLF001
