"""Running a set of studies in both engines at once, the seeded engine's points from the seeding engine's gaits.

:func:`run_pairs` serves :mod:`mjgait.studies.experiments.crosscheck`. A sweep's branch is a chain (each point
starts from the last stable one), so a sweep of one branch run alone keeps one worker busy; here every run is
driven by its own thread on one shared pool of worker processes. An engine seeded by another
(``capabilities.seeded_by``: MuJoCo by the analytic engine) first solves, all at once, its points at the seeding
engine's stable grid points, each from that engine's fixed point and Jacobian there (:func:`seeded_point`); its
sweeps then take those records and solve only the rest (failures, edges) as before.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from mjgait.engines.base import ENGINE_NAMES

__all__ = ["run_one", "run_pairs", "seeded_point"]


class _Run(tuple):
    """(rows, edges) of one run, with its journal records on ``records``."""

    records: list[dict]

    def __new__(cls, rows: list[dict], edges: list[dict], records: list[dict]) -> _Run:
        t = super().__new__(cls, (rows, edges))
        t.records = records
        return t


def run_one(study: Any, out: Path, eng: str, *, workers: int = 1, resume: bool = True, progress: bool = False,
            backend: Any = None, seeds: dict | None = None) -> tuple[list[dict], list[dict]]:
    """``study`` in engine ``eng`` into ``out/<name>_<eng>`` (a finished or interrupted run there is resumed
    where ``resume``), on ``backend`` where one is shared, with the ``seeds`` of
    :func:`mjgait.studies.machinery.runner.run_study`; (rows, edges), the journal records on ``.records``."""
    from mjgait.studies.machinery.runner import run_study
    from mjgait.studies.machinery.tables import read_results

    d = out / f"{study.name}_{eng}"
    oc = run_study(study, engine=eng, out_dir=d, workers=workers, resume=resume and (d / "points.jsonl").exists(),
                   progress=progress, overwrite=not resume, backend=backend, seeds=seeds)
    if oc.interrupted:
        raise KeyboardInterrupt
    return _Run(list(read_results(oc.csv_path)), oc.edges, oc.records)


def seeded_point(task: dict[str, Any]) -> dict[str, Any] | None:
    """The gait of ``task["engine"]`` at ``task["params"]`` from the seeding engine's fixed point and Jacobian
    there (``fixed_point``, ``jacobian``), as :func:`mjgait.gait.continuation.find_gait`'s fast path takes a
    predicted start: Newton must contract at every iteration to a stable gait. Its record (as a study's point
    has it), or None where that gives no stable gait (the sweep then solves the point as without the seed)."""
    import numpy as np

    from mjgait.gait.continuation import FAST_PATH_MAX_ITER
    from mjgait.gait.record import gait_record
    from mjgait.gait.solve import solve_gait
    from mjgait.walker.params import WalkerParams
    from mjgait.walker.results import Status

    t0 = time.perf_counter()
    g = solve_gait(WalkerParams(**task["params"]), np.asarray(task["fixed_point"], dtype=float),
                   engine=task["engine"], jacobian=np.asarray(task["jacobian"], dtype=float),
                   max_iter=FAST_PATH_MAX_ITER, strict=True)
    if g.status != Status.OK or g.jacobian is None or not np.all(np.isfinite(g.jacobian)):
        return None
    rec = gait_record(g)
    if rec.get("fixed_point") is None:
        return None
    rec["jacobian"] = np.asarray(g.jacobian, dtype=float).tolist()
    rec["solve_time_s"] = time.perf_counter() - t0
    return rec


def _journal_keys(path: Path) -> set[str]:
    """The point keys a journal already holds (nothing to seed there)."""
    keys: set[str] = set()
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                k = json.loads(line).get("key")
            except (ValueError, AttributeError):
                continue
            if k:
                keys.add(k)
    return keys


def _submit_seeds(study: Any, out: Path, eng: str, seed_records: list[dict], backend: Any) -> list[tuple[str, Any]]:
    """:func:`seeded_point` of ``eng`` at every stable grid point of the seeding engine's ``seed_records`` that
    ``eng``'s journal does not hold yet, submitted to ``backend``: (point key, future) each."""
    have = _journal_keys(out / f"{study.name}_{eng}" / "points.jsonl")
    futs = []
    for r in seed_records:
        if (r.get("status") != "ok" or (r.get("meta") or {}).get("role") != "grid" or r.get("key") in have
                or r.get("fixed_point") is None or r.get("jacobian") is None):
            continue
        task = {"engine": eng, "params": r["params"], "fixed_point": r["fixed_point"], "jacobian": r["jacobian"]}
        futs.append((r["key"], backend.submit(seeded_point, task)))
    return futs


def _pool_ready(_: Any) -> None:
    """A worker's first task: every process of the pool is started before any run's thread is."""
    time.sleep(0.2)


def run_pairs(studies: list, out: Path, *, workers: int = 1, progress: bool = False
              ) -> list[dict[str, tuple[list[dict], list[dict]]]]:
    """Every study of ``studies`` in every engine (:func:`run_one`, resuming): [{engine: (rows, edges)}], in the
    order of ``studies``. With ``workers`` > 1 on one shared pool of that many processes, as the module
    docstring says; with 1, one run after another in this process, each point from its neighbour."""
    if workers <= 1:
        return [{e: run_one(st, out, e, workers=workers, progress=progress) for e in ENGINE_NAMES} for st in studies]
    from concurrent.futures import ThreadPoolExecutor

    from mjgait.engines.registry import engine_capabilities, get_engine
    from mjgait.studies.machinery.executors import make_backend

    seeding = {e: engine_capabilities(e).seeded_by for e in ENGINE_NAMES}
    first = [e for e in ENGINE_NAMES if seeding[e] not in ENGINE_NAMES]
    for e in ENGINE_NAMES:
        get_engine(e)  # loaded before the workers fork, as a study's own pool has it
    backend = make_backend(workers=workers)
    runs: dict[tuple[int, str], Any] = {}
    threads = ThreadPoolExecutor(max_workers=max(1, len(studies) * len(ENGINE_NAMES)),
                                 thread_name_prefix="mjgait-pairs")
    try:
        for f in [backend.submit(_pool_ready, None) for _ in range(workers)]:
            f.result()
        futs = {(i, e): threads.submit(run_one, st, out, e, progress=progress, backend=backend)
                for i, st in enumerate(studies) for e in first}
        runs.update({k: f.result() for k, f in futs.items()})
        pending = {(i, e): _submit_seeds(st, out, e, runs[(i, seeding[e])].records, backend)
                   for i, st in enumerate(studies) for e in ENGINE_NAMES if e not in first}
        futs = {(i, e): threads.submit(run_one, studies[i], out, e, progress=progress, backend=backend,
                                       seeds={key: r for key, f in sub if (r := f.result()) is not None})
                for (i, e), sub in pending.items()}
        runs.update({k: f.result() for k, f in futs.items()})
    finally:  # the pool first (an interrupt cancels its queued points), then the threads that drive it
        backend.close()
        threads.shutdown(wait=True)
    return [{e: tuple(runs[(i, e)]) for e in ENGINE_NAMES} for i in range(len(studies))]
