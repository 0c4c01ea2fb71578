"""The explorer's worker processes: a supervised pool for the jobs that leave the server process.

A ``concurrent.futures.ProcessPoolExecutor`` serves a long-running page badly: one dead worker
breaks it for good (every later job fails), a running job cannot be stopped, a queued job moves
into the workers' call queue where it can no longer be dropped, and its workers outlive a server
that is killed. Here one supervisor thread owns ``workers`` processes, each with its own pipe:

* a job goes to a worker only when that worker is idle, so every queued job can still be dropped;
* identical jobs asked for at the same time are one job, counted by its waiters; a job whose
  last waiter has gone is dropped from the queue, or asked to stop when it is running (a job
  submitted ``stoppable`` gets a ``should_stop`` callable and raises :class:`JobCancelled`);
* a job that runs past ``timeout_s`` fails with :class:`JobTimeout` and its worker is replaced;
* a worker that dies is replaced, and the job it ran is retried once before it fails with
  :class:`WorkerDied`;
* results are kept in an LRU cache of ``cache_size`` entries;
* the workers die with the server: each sets ``PR_SET_PDEATHSIG`` (Linux) and watches its parent's
  pid, and :meth:`WorkerPool.close` stops them with bounded waits.

The errors carry the HTTP status that says whose fault they are (:attr:`JobError.http_status`).
"""

from __future__ import annotations

import collections
import concurrent.futures
import functools
import itertools
import logging
import multiprocessing
import multiprocessing.connection
import os
import queue
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["WorkerPool", "Job", "JobError", "JobFailed", "JobTimeout", "WorkerDied", "Overloaded",
           "JobCancelled", "PoolClosed"]

log = logging.getLogger("mjgait.explore")

#: seconds a worker is given to stop by itself at close, then after SIGTERM, before SIGKILL
STOP_GRACE_S = 2.0
#: a replacement worker is started at most this often per slot (a worker that dies at start-up
#: would otherwise be restarted in a tight loop)
RESPAWN_MIN_INTERVAL_S = 1.0
#: how often the supervisor looks at deadlines and at dead workers when nothing else happens
TICK_S = 0.1


class JobError(Exception):
    """A job did not give a result; ``http_status`` says whose fault it is (4xx the input's, 5xx ours)."""

    http_status = 500


class JobFailed(JobError):
    """The job raised: ``kind`` is the exception's class name in the worker."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(f"{kind}: {message}" if kind not in ("ParamError", "ValueError") else message)
        self.kind = kind
        self.http_status = 400 if kind == "ParamError" else 500


class JobTimeout(JobError):
    http_status = 504


class WorkerDied(JobError):
    http_status = 500


class Overloaded(JobError):
    http_status = 503


class PoolClosed(JobError):
    http_status = 503


class JobCancelled(Exception):
    """Raised inside a stoppable job when its ``should_stop()`` turns true (nobody waits for it)."""


_ids = itertools.count(1)


@dataclass(eq=False)
class Job:
    """One job: ``future`` gets the result; ``cached`` when it came from the result cache."""

    key: tuple
    fn: Callable[..., Any]
    args: tuple
    stoppable: bool
    future: concurrent.futures.Future = field(default_factory=concurrent.futures.Future)
    id: int = field(default_factory=lambda: next(_ids))
    waiters: int = 0
    attempts: int = 0
    started: float | None = None
    cached: bool = False
    #: this job's run-time limit (s); None: the pool's ``timeout_s``
    timeout_s: float | None = None


class _Worker:
    def __init__(self, slot: int, process, conn) -> None:
        self.slot, self.process, self.conn = slot, process, conn
        self.ready = False
        self.job: Job | None = None
        self.cancel_sent = False
        self.spawned = time.monotonic()

    @property
    def pid(self) -> int | None:
        return self.process.pid


# --- the worker process ------------------------------------------------------------------------


def _die_with_parent(parent_pid: int) -> None:
    """Make this process die when the server does: SIGKILL from the kernel when the thread that
    started it exits (Linux, prctl PR_SET_PDEATHSIG), and a watchdog thread that exits as soon as
    the parent's pid changes (the fallback elsewhere, and for a parent gone before the prctl)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(0)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(0)

    threading.Thread(target=watch, name="mjgait-parent-watch", daemon=True).start()


def _worker_main(conn, parent_pid: int, warm: Callable[[], Any] | None) -> None:
    """A worker: warm up, say ready, then run the jobs the supervisor sends, one at a time.

    A reader thread takes every message off the pipe, so a ``cancel`` reaches a running job.
    """
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle: it stops us
    if warm is not None:
        try:
            warm()
        except Exception as err:  # noqa: BLE001 - a failed warm-up only makes the first job slower
            print(f"mjgait explorer worker: warm-up failed: {type(err).__name__}: {err}", file=sys.stderr)
    todo: queue.Queue = queue.Queue()
    cancelled: set[int] = set()  # ids of jobs asked to stop, whether they have started or not

    def read() -> None:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                os._exit(0)  # the server has gone
            if msg[0] == "job":
                todo.put(msg)
            elif msg[0] == "cancel":
                cancelled.add(msg[1])
            elif msg[0] == "stop":
                todo.put(None)
                return

    threading.Thread(target=read, name="mjgait-worker-reader", daemon=True).start()
    conn.send(("ready",))
    while (msg := todo.get()) is not None:
        _, job_id, fn, args, stoppable = msg
        try:
            kw = {"should_stop": functools.partial(cancelled.__contains__, job_id)} if stoppable else {}
            out = ("done", job_id, True, fn(*args, **kw))
        except JobCancelled:
            out = ("cancelled", job_id)
        except Exception as err:  # noqa: BLE001 - every failure goes back to the server as data
            out = ("done", job_id, False, (type(err).__name__, str(err).splitlines()[0] if str(err) else ""))
        cancelled.discard(job_id)
        try:
            conn.send(out)
        except Exception as err:  # noqa: BLE001 - e.g. a result that does not pickle
            conn.send(("done", job_id, False, (type(err).__name__, str(err))))


# --- the supervisor -----------------------------------------------------------------------------


class WorkerPool:
    """``workers`` supervised worker processes (see the module docstring)."""

    def __init__(self, *, workers: int = 2, timeout_s: float = 60.0, cache_size: int = 128,
                 max_queued: int = 16, warm: Callable[[], Any] | None = None) -> None:
        if workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        self.timeout_s, self.cache_size, self.max_queued = float(timeout_s), int(cache_size), int(max_queued)
        self._warm = warm
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.RLock()
        self._jobs: dict[tuple, Job] = {}
        self._queue: collections.deque[Job] = collections.deque()
        self._cache: collections.OrderedDict[tuple, Any] = collections.OrderedDict()
        self._slots: list[_Worker | None] = [None] * workers
        self._last_spawn = [0.0] * workers
        self._closing = False
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        self.respawns = 0
        # the supervisor starts the workers itself: PR_SET_PDEATHSIG fires when the thread that
        # started a process exits, so they must come from a thread that lives as long as the pool
        self._thread = threading.Thread(target=self._run, name="mjgait-explore-workers", daemon=True)
        self._thread.start()

    # -- the server's side (event-loop thread) --

    def submit(self, fn: Callable[..., Any], *args: Any, stoppable: bool = False,
               timeout_s: float | None = None) -> Job:
        """The job ``fn(*args)``: shared with an identical job already asked for, or answered from
        the cache. The caller waits on ``job.future`` and calls :meth:`release` when done waiting.
        ``timeout_s``: this job's run-time limit where it is not the pool's (a longer computation)."""
        key = (fn.__module__, fn.__qualname__) + tuple(args)
        with self._lock:
            if self._closing:
                raise PoolClosed("the explorer is shutting down")
            if key in self._cache:
                self._cache.move_to_end(key)
                job = Job(key, fn, args, stoppable, cached=True)
                job.future.set_result(self._cache[key])
                return job
            job = self._jobs.get(key)
            if job is None:
                if sum(1 for j in self._queue if j.waiters > 0) >= self.max_queued:
                    raise Overloaded(f"the explorer is busy: {len(self._queue)} jobs are waiting for a worker; "
                                     "try again in a moment")
                job = Job(key, fn, args, stoppable, timeout_s=timeout_s)
                self._jobs[key] = job
                self._queue.append(job)
            job.waiters += 1
        self._wake()
        return job

    def release(self, job: Job) -> None:
        """One waiter of ``job`` has stopped waiting: a job nobody waits for is dropped or stopped."""
        with self._lock:
            job.waiters = max(0, job.waiters - 1)
            if job.waiters or job.future.done() or job.cached:
                return
            if job in self._queue:
                self._queue.remove(job)
                self._forget(job)
                job.future.cancel()
                return
            w = self._worker_of(job)
            if w is not None and job.stoppable and not w.cancel_sent:
                w.cancel_sent = True
                self._send(w, ("cancel", job.id))

    def stats(self) -> dict[str, Any]:
        """Worker pids and states, jobs queued and running, results cached: what ``/api/health`` shows."""
        with self._lock:
            ws = [{"pid": w.pid, "ready": w.ready, "busy": w.job is not None}
                  for w in self._slots if w is not None]
            return {"workers": ws, "queued": len(self._queue), "running": sum(1 for w in ws if w["busy"]),
                    "cached": len(self._cache), "cache_size": self.cache_size, "respawns": self.respawns,
                    "timeout_s": self.timeout_s}

    def pids(self) -> list[int]:
        with self._lock:
            return [w.pid for w in self._slots if w is not None and w.pid is not None]

    def wait_ready(self, timeout_s: float) -> bool:
        """True once every worker has warmed up (within ``timeout_s``)."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            with self._lock:
                if all(w is not None and w.ready for w in self._slots):
                    return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        """Stop every worker (bounded waits: ask, then SIGTERM, then SIGKILL) and fail what waits."""
        with self._lock:
            if self._closing:
                return
            self._closing = True
        self._wake()
        self._thread.join(timeout=4 * STOP_GRACE_S)

    # -- the supervisor thread --

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except (BlockingIOError, OSError):
            pass

    def _send(self, w: _Worker, msg: tuple) -> bool:
        try:
            w.conn.send(msg)
            return True
        except (OSError, ValueError):
            return False

    def _worker_of(self, job: Job) -> _Worker | None:
        return next((w for w in self._slots if w is not None and w.job is job), None)

    def _forget(self, job: Job) -> None:
        if self._jobs.get(job.key) is job:
            del self._jobs[job.key]

    def _spawn(self, slot: int) -> None:
        parent, child = self._ctx.Pipe(duplex=True)
        p = self._ctx.Process(target=_worker_main, args=(child, os.getpid(), self._warm),
                              name=f"mjgait-explore-worker-{slot}", daemon=True)
        p.start()
        child.close()
        self._slots[slot] = _Worker(slot, p, parent)
        self._last_spawn[slot] = time.monotonic()

    def _run(self) -> None:
        try:
            with self._lock:
                for i in range(len(self._slots)):
                    self._spawn(i)
            while not self._closing:
                try:
                    self._tick()
                except Exception:  # noqa: BLE001 - the supervisor must outlive any one bad event
                    log.exception("explorer worker supervisor")
                    time.sleep(TICK_S)
        finally:
            self._shutdown()

    def _tick(self) -> None:
        with self._lock:
            live = [w for w in self._slots if w is not None]
        objs: list[Any] = [self._wake_r] + [w.conn for w in live] + [w.process.sentinel for w in live]
        ready = multiprocessing.connection.wait(objs, timeout=TICK_S)
        if self._wake_r in ready:
            os.read(self._wake_r, 4096)
        with self._lock:
            for w in live:
                if w.conn in ready:
                    self._receive(w)
            for w in live:
                if self._slots[w.slot] is w and not w.process.is_alive():
                    self._died(w)
            self._deadlines()
            self._fill_slots()
            self._dispatch()

    def _receive(self, w: _Worker) -> None:
        try:
            while w.conn.poll():
                msg = w.conn.recv()
                if msg[0] == "ready":
                    w.ready = True
                    continue
                job, w.job, w.cancel_sent = w.job, None, False
                if job is None or job.id != msg[1]:
                    continue
                if msg[0] == "cancelled":
                    if job.waiters > 0:  # asked for again while it was stopping: run it anew
                        self._queue.appendleft(job)
                    else:
                        self._forget(job)
                        job.future.cancel()
                    continue
                _, _, ok, payload = msg
                self._forget(job)
                if ok:
                    self._cache[job.key] = payload
                    while len(self._cache) > self.cache_size:
                        self._cache.popitem(last=False)
                    job.future.set_result(payload)
                else:
                    job.future.set_exception(JobFailed(*payload))
        except (EOFError, OSError):
            pass  # the worker died: _died sees it

    def _died(self, w: _Worker) -> None:
        code = w.process.exitcode
        self._slots[w.slot] = None
        w.conn.close()
        job = w.job
        if job is not None and not job.future.done():
            if job.attempts < 2 and job.waiters > 0:
                self._queue.appendleft(job)  # retried once, first in line
            else:
                self._forget(job)
                job.future.set_exception(WorkerDied(
                    f"the worker process died running this job (exit code {code}) twice" if job.waiters
                    else "the worker process died"))
        log.warning("explorer worker %s died (exit code %s); starting a new one", w.pid, code)

    def _deadlines(self) -> None:
        now = time.monotonic()
        for w in self._slots:
            job = None if w is None else w.job
            limit = self.timeout_s if job is None or job.timeout_s is None else job.timeout_s
            if job is None or job.started is None or now - job.started <= limit:
                continue
            self._forget(job)
            job.future.set_exception(JobTimeout(f"the job took longer than {limit:g} s and was stopped"))
            w.job = None
            w.process.kill()
            w.process.join(timeout=STOP_GRACE_S)
            self._slots[w.slot] = None
            w.conn.close()

    def _fill_slots(self) -> None:
        now = time.monotonic()
        for i, w in enumerate(self._slots):
            if w is None and now - self._last_spawn[i] >= RESPAWN_MIN_INTERVAL_S:
                self._spawn(i)
                self.respawns += 1

    def _dispatch(self) -> None:
        for w in self._slots:
            if not self._queue:
                return
            if w is None or not w.ready or w.job is not None:
                continue
            job = self._queue.popleft()
            job.attempts += 1
            job.started = time.monotonic()
            w.job, w.cancel_sent = job, False
            if not self._send(w, ("job", job.id, job.fn, job.args, job.stoppable)):
                w.job = None
                job.attempts -= 1
                self._queue.appendleft(job)

    def _shutdown(self) -> None:
        with self._lock:
            live = [w for w in self._slots if w is not None]
            pending = list(self._jobs.values())
            self._jobs.clear()
            self._queue.clear()
        for w in live:
            self._send(w, ("stop",))
        deadline = time.monotonic() + STOP_GRACE_S
        for sig in ("none", "terminate", "kill"):
            for w in live:
                if sig != "none" and w.process.is_alive():
                    getattr(w.process, sig)()
            for w in live:
                w.process.join(timeout=max(0.0, deadline - time.monotonic()))
            if not any(w.process.is_alive() for w in live):
                break
            deadline = time.monotonic() + STOP_GRACE_S
        for w in live:
            w.conn.close()
        for job in pending:
            if not job.future.done():
                job.future.set_exception(PoolClosed("the explorer is shutting down"))
        os.close(self._wake_r)
        os.close(self._wake_w)
