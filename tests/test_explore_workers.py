"""The explorer's supervised worker pool: dead workers replaced, jobs retried, dropped, stopped, timed out.

The jobs here are tiny stand-ins (sleeps, a counter, a process exit), so each test takes a few
seconds; the workers start without the explorer's warm-up. Waits are bounded throughout.
"""

from __future__ import annotations

import os
import signal
import time

import pytest

from mjgait.explore.workers import (
    JobCancelled,
    JobFailed,
    JobTimeout,
    Overloaded,
    WorkerDied,
    WorkerPool,
)

#: a worker starts (spawn, import of mjgait.explore.workers) in about a second; 30 s allows a loaded machine
READY_S = 30.0


def slow_loop(seconds: float, *, should_stop) -> str:
    """A stoppable job: ``seconds`` of work in 10 ms slices, asking ``should_stop`` between them."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        if should_stop():
            raise JobCancelled("stopped")
        time.sleep(0.01)
    return "finished"


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.fixture
def pool():
    p = WorkerPool(workers=1, timeout_s=20.0, cache_size=3, max_queued=2)
    assert p.wait_ready(READY_S)
    yield p
    pids = p.pids()
    p.close()
    assert not any(_alive(pid) for pid in pids), "a worker outlived close()"


def test_a_dead_idle_worker_is_replaced(pool):
    (pid,) = pool.pids()
    os.kill(pid, signal.SIGKILL)
    job = pool.submit(time.sleep, 0.0)
    assert job.future.result(timeout=READY_S) is None
    pool.release(job)
    assert pool.pids() != [pid] and pool.stats()["respawns"] == 1


def test_a_job_that_kills_its_worker_is_retried_once_then_fails(pool):
    job = pool.submit(os._exit, 3)
    with pytest.raises(WorkerDied) as err:
        job.future.result(timeout=2 * READY_S)
    pool.release(job)
    assert err.value.http_status == 500 and "twice" in str(err.value)
    ok = pool.submit(time.sleep, 0.0)
    assert ok.future.result(timeout=READY_S) is None  # and the pool still works
    pool.release(ok)
    assert pool.stats()["respawns"] == 2  # one after the first try, one after the retry


def test_a_killed_running_job_is_retried_on_a_new_worker(pool):
    job = pool.submit(time.sleep, 1.5)
    time.sleep(0.3)
    assert pool.stats()["running"] == 1
    os.kill(pool.pids()[0], signal.SIGKILL)
    assert job.future.result(timeout=2 * READY_S) is None
    pool.release(job)


def test_a_job_past_its_time_is_stopped_with_504(pool):
    pool.timeout_s = 0.5
    job = pool.submit(time.sleep, 30.0)
    t0 = time.monotonic()
    with pytest.raises(JobTimeout) as err:
        job.future.result(timeout=10)
    pool.release(job)
    # the deadline is checked every 0.1 s: 0.5 s plus a few ticks, well under the job's 30 s
    assert time.monotonic() - t0 < 5.0 and err.value.http_status == 504
    pool.timeout_s = 20.0
    ok = pool.submit(time.sleep, 0.0)
    assert ok.future.result(timeout=READY_S) is None  # on the worker that replaced it
    pool.release(ok)


def test_an_abandoned_queued_job_never_runs_and_a_running_one_stops(pool):
    busy = pool.submit(slow_loop, 30.0, stoppable=True)
    time.sleep(0.3)
    queued = pool.submit(os._exit, 4)  # it would kill the worker if it ever ran
    pool.release(queued)
    assert queued.future.cancelled()
    pool.release(busy)  # nobody waits: the running job is asked to stop
    t0 = time.monotonic()
    nxt = pool.submit(time.sleep, 0.0)
    assert nxt.future.result(timeout=10) is None
    pool.release(nxt)
    # the loop asks every 10 ms; 3 s allows a loaded machine, against the 30 s it would have run
    assert time.monotonic() - t0 < 3.0
    assert busy.future.cancelled() and pool.stats()["respawns"] == 0


def test_identical_jobs_are_shared_and_results_cached_lru(pool):
    a, b = pool.submit(time.sleep, 0.2), pool.submit(time.sleep, 0.2)
    assert a is b and a.waiters == 2
    assert a.future.result(timeout=READY_S) is None
    pool.release(a), pool.release(b)
    again = pool.submit(time.sleep, 0.2)
    assert again.cached and again.future.done()
    for x in (0.01, 0.02, 0.03):  # cache_size 3: these push 0.2 out
        j = pool.submit(time.sleep, x)
        j.future.result(timeout=READY_S)
        pool.release(j)
    st = pool.stats()
    assert st["cached"] == 3
    late = pool.submit(time.sleep, 0.2)
    assert not late.cached
    late.future.result(timeout=READY_S)
    pool.release(late)


def test_too_many_queued_jobs_is_503(pool):
    busy = pool.submit(time.sleep, 3.0)
    time.sleep(0.3)
    waiting = [pool.submit(time.sleep, 0.1 + i / 100) for i in range(2)]  # max_queued 2
    with pytest.raises(Overloaded) as err:
        pool.submit(time.sleep, 0.5)
    assert err.value.http_status == 503
    for j in [busy, *waiting]:
        pool.release(j)


def test_an_error_in_a_job_comes_back_with_its_kind(pool):
    job = pool.submit(int, "not a number")
    with pytest.raises(JobFailed) as err:
        job.future.result(timeout=READY_S)
    pool.release(job)
    assert err.value.kind == "ValueError" and err.value.http_status == 500


def test_a_job_with_its_own_time_limit(pool):
    """A job's own ``timeout_s`` (the patient fit's, longer than the pool's) replaces the pool's for that job."""
    pool.timeout_s = 0.5
    try:
        long_ok = pool.submit(time.sleep, 1.5, timeout_s=20.0)  # three times the pool's limit: it still finishes
        assert long_ok.future.result(timeout=READY_S) is None
        pool.release(long_ok)
        pool.timeout_s = 20.0
        short = pool.submit(time.sleep, 30.0, timeout_s=0.5)  # and a shorter own limit stops it
        t0 = time.monotonic()
        with pytest.raises(JobTimeout) as err:
            short.future.result(timeout=10)
        pool.release(short)
        assert time.monotonic() - t0 < 5.0 and "0.5 s" in str(err.value)
    finally:
        pool.timeout_s = 20.0
