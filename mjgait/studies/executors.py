"""Where study points are solved: in this process, a local process pool, or a Dask cluster.

Each executor has ``submit(fn, arg) -> future`` (``concurrent.futures`` or Dask
futures, both with ``add_done_callback`` and ``result``) and ``close()``.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["make_backend"]


class Serial:
    """Runs tasks in this process (``--workers 1``)."""

    def submit(self, fn: Callable, arg: Any) -> cf.Future:
        f: cf.Future = cf.Future()
        try:
            f.set_result(fn(arg))
        except BaseException as e:  # pragma: no cover - solve_point catches solver errors
            f.set_exception(e)
        return f

    def close(self) -> None:
        pass


class Local:
    def __init__(self, workers: int) -> None:
        ctx = mp.get_context("fork") if sys.platform.startswith("linux") else None
        self.ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)

    def submit(self, fn: Callable, arg: Any) -> cf.Future:
        return self.ex.submit(fn, arg)

    def close(self) -> None:
        self.ex.shutdown(wait=True, cancel_futures=True)


class Dask:
    def __init__(self, address_or_client: Any) -> None:
        from distributed import Client

        if isinstance(address_or_client, str):
            self.client = Client(address_or_client)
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
