"""Where study points are solved: in this process, a local process pool, or a Dask cluster.

Each executor has ``submit(fn, arg) -> future`` (``concurrent.futures`` or Dask
futures, both with ``add_done_callback`` and ``result``) and ``close()``.

A future that raises (a dead local worker, a lost Dask scheduler or worker, a
cancelled task; the solver's own errors are caught inside the point) is an
:class:`InfrastructureError`: the driver stops without recording the point.
Local workers die with their parent (Linux: ``PR_SET_PDEATHSIG``), so a killed
sweep leaves no orphans.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["DASK_CONNECT_TIMEOUT_S", "InfrastructureError", "MAX_WORKERS", "make_backend"]

#: seconds to reach a Dask scheduler before giving up (exit 3)
DASK_CONNECT_TIMEOUT_S = 10.0
#: the most local worker processes
MAX_WORKERS = 256


class InfrastructureError(RuntimeError):
    """The executor failed (not the solver): rerun with --resume."""


#: file descriptors of the parent that forked workers must not keep open (the output folders'
#: locks: an flock is held while any copy of its descriptor is open, so a worker that kept one
#: would hold a killed sweep's folder locked for as long as the worker takes to die)
PARENT_ONLY_FDS: set[int] = set()


def _die_with_parent(parent: int) -> None:
    """Worker initializer: receive SIGKILL when the parent dies (Linux), or exit if it already has;
    close the parent's lock descriptors (:data:`PARENT_ONLY_FDS`)."""
    for fd in sorted(PARENT_ONLY_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


class Serial:
    """Runs tasks in this process (``--workers 1``)."""

    def submit(self, fn: Callable, arg: Any) -> cf.Future:
        f: cf.Future = cf.Future()
        try:
            f.set_result(fn(arg))
        except Exception as e:  # pragma: no cover - solve_point catches solver errors; Ctrl-C propagates
            f.set_exception(e)
        return f

    def close(self) -> None:
        pass


class Local:
    def __init__(self, workers: int) -> None:
        ctx = mp.get_context("fork") if sys.platform.startswith("linux") else None
        self.ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_die_with_parent,
                                         initargs=(os.getpid(),))

    def submit(self, fn: Callable, arg: Any) -> cf.Future:
        return self.ex.submit(fn, arg)

    def close(self) -> None:
        self.ex.shutdown(wait=True, cancel_futures=True)


class Dask:
    def __init__(self, address_or_client: Any) -> None:
        from distributed import Client

        if isinstance(address_or_client, str):
            try:
                self.client = Client(address_or_client, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as e:
                raise InfrastructureError(f"cannot reach the Dask scheduler {address_or_client} within "
                                          f"{DASK_CONNECT_TIMEOUT_S:g} s: {e}") from None
            self.own = True
        else:
            self.client, self.own = address_or_client, False

    def submit(self, fn: Callable, arg: Any) -> Any:
        return self.client.submit(fn, arg, pure=False)

    def close(self) -> None:
        if self.own:
            self.client.close()


def make_backend(*, workers: int = 2, dask: Any = None) -> Any:
    """A task backend: a Dask client (address or Client), a local process pool, or serial (workers 1)."""
    if dask is not None:
        return Dask(dask)
    if workers <= 1:
        return Serial()
    return Local(workers)
