"""The study driver: :func:`run_study` runs a ``sweep`` or ``grid`` study and writes its files.

Files in the output folder (default ``sweep_out/<study>``):

* ``points.jsonl``: the journal (:mod:`mjgait.studies.machinery.journal`);
* ``results.csv``: one row per point (:mod:`mjgait.studies.machinery.tables`), written
  atomically at the end;
* ``results.json``: the study definition, engine, package versions, range edges,
  counts by status and wall time.

The folder is locked while the study runs (``.lock``, removed at the end). A run that starts a
new journal first moves the files of an earlier run (journal, results, figures) into a fresh
hidden folder and deletes it, so a journal never sits beside another run's results, even when
the run is killed at any moment (``--overwrite``; without it such a folder is refused). The
progress bar counts every point, grid and edge, as the summary does.

A point is *stable* (status ``ok``) when the solver returns status "ok", a
periodic gait and a stable one; a periodic but unstable gait gets ``unstable``.
The branches (:mod:`mjgait.studies.machinery.branches`) run on an executor
(:mod:`mjgait.studies.machinery.executors`); each finished point is journaled before the
branch that asked for it goes on.
"""

from __future__ import annotations

import json
import math
import os
import platform
import queue
import shutil
import tempfile
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mjgait.gait.record import as_float, failed_record
from mjgait.infra.outputs import write_text
from mjgait.studies.machinery.branches import Ctx, Emit, Point, Spawn, study_root
from mjgait.studies.machinery.executors import PARENT_ONLY_FDS, InfrastructureError, make_backend
from mjgait.studies.machinery.files import FIGURE_LABEL, Study, StudyError, check_name
from mjgait.studies.machinery.journal import Journal, journal_header
from mjgait.studies.machinery.points import DEFAULT_SOLVER, SOLVER_DEFAULTS, shares_step_maps, solve_point
from mjgait.studies.machinery.tables import csv_columns, csv_text, sort_key
from mjgait.walker.results import Status

__all__ = ["SweepOutcome", "lock_folder", "package_versions", "run_study"]

#: the files of a finished run, set aside (in this order, the journal last) before a new run
_RESULTS = ("results.json", "results.csv", "boundary.csv")
_JOURNAL = "points.jsonl"
_LOCK = ".lock"
#: the hidden folder the files of an earlier run are moved into before it is deleted
_ASIDE = ".mjgait-replaced-"


@dataclass
class SweepOutcome:
    """What :func:`run_study` produced."""

    study: Study
    out_dir: Path
    records: list[dict[str, Any]]
    edges: list[dict[str, Any]]
    wall_s: float
    n_solved: int
    n_resumed: int
    interrupted: bool = False
    #: (line, why) of journal lines skipped on resume
    skipped_lines: list = field(default_factory=list)

    @property
    def csv_path(self) -> Path:
        return self.out_dir / "results.csv"

    @property
    def json_path(self) -> Path:
        return self.out_dir / "results.json"


def package_versions() -> dict[str, str]:
    """Versions of Python and the packages a result depends on."""
    from importlib.metadata import PackageNotFoundError, version

    from mjgait._version import __version__

    out = {"python": platform.python_version(), "mjgait": __version__}
    for name in ("numpy", "scipy", "numba", "mujoco", "dask", "distributed", "matplotlib"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _drive(root: Generator, backend: Any, journal: Journal, solver: str, engine: str,
           on_record: Callable[[dict[str, Any]], None], step_memo: str | None = None,
           seeds: dict[str, dict[str, Any]] | None = None) -> tuple[list[dict], int, int]:
    """Run the branch generators to completion; returns (summaries, n_solved, n_resumed).
    ``step_memo``: the folder of step maps the points share (see points.shared_step_maps). ``seeds``: see
    :func:`run_study`."""
    done_q: queue.Queue = queue.Queue()
    active: dict[Any, tuple[Generator, Point]] = {}
    summaries: list[dict[str, Any]] = []
    runnable: list[tuple[Generator, Any]] = [(root, None)]
    n_solved = n_resumed = 0

    def finish(pt: Point, rec: dict[str, Any]) -> dict[str, Any]:
        rec = dict(rec)
        rec.update(meta=pt.meta, params=dict(pt.params))
        if "adjusted" in rec:
            rec["params"].update(rec["adjusted"])
        journal.add(pt.key, rec)
        on_record(journal.records[pt.key])
        return journal.records[pt.key]

    while runnable or active:
        while runnable:
            gen, value = runnable.pop(0)
            while True:
                try:
                    item = gen.send(value)
                except StopIteration as stop:
                    if stop.value:
                        summaries.append(stop.value)
                    break
                value = None
                if isinstance(item, Spawn):
                    runnable.extend((g, None) for g in item.branches)
                elif isinstance(item, Emit):
                    if item.key not in journal.records:
                        journal.add(item.key, item.record)
                        on_record(journal.records[item.key])
                    else:
                        n_resumed += 1
                        on_record(journal.records[item.key])
                elif isinstance(item, Point):
                    if item.key in journal.records:
                        n_resumed += 1
                        value = journal.records[item.key]
                        on_record(value)
                        continue
                    if item.kwargs and not all(math.isfinite(as_float(v)) for v in item.kwargs.values()):
                        value = finish(item, failed_record(
                            Status.ERROR, "constant push-off direction: the reference gait reports no "
                                          "push-off direction (StepResult.pushoff_direction_deg)"))
                        continue
                    seeded = (seeds or {}).get(item.key)
                    if seeded is not None and not (item.locate or item.targets or item.kwargs):
                        n_solved += 1
                        value = finish(item, seeded)
                        continue
                    task = {"solver": solver, "engine": engine, "params": item.params, "carry": item.carry,
                            "targets": item.targets, "kwargs": item.kwargs or None, "step_memo": step_memo,
                            "locate": item.locate, "probe": item.probe}
                    try:
                        fut = backend.submit(solve_point, task)
                    except (RuntimeError, OSError) as e:  # a broken pool, a closed client
                        raise InfrastructureError(f"{type(e).__name__}: {e}") from None
                    active[fut] = (gen, item)
                    fut.add_done_callback(done_q.put)
                    break
                else:  # pragma: no cover
                    raise TypeError(f"unexpected branch item {item!r}")
        if not active:
            break
        while True:
            try:
                fut = done_q.get(timeout=0.5)
                break
            except queue.Empty:
                continue
        gen, pt = active.pop(fut)
        try:
            rec = fut.result()
        except BaseException as e:  # a worker died, the cluster lost the task, the task was cancelled
            if isinstance(e, KeyboardInterrupt):
                raise
            raise InfrastructureError(f"{type(e).__name__}: {e}".rstrip(": ")) from None
        n_solved += 1
        runnable.append((gen, finish(pt, rec)))
    return summaries, n_solved, n_resumed


def run_study(study: Study, *, engine: str = "analytic", out_dir: str | Path | None = None, workers: int = 2,
              dask: Any = None, resume: bool = False, solver: str = DEFAULT_SOLVER, progress: bool = True,
              backend: Any = None, overwrite: bool = False, seeds: dict[str, dict[str, Any]] | None = None
              ) -> SweepOutcome:
    """Run a ``sweep`` or ``grid`` study and write its journal, CSV and JSON.

    ``seeds``: records of points solved before, by point key (the default solver's stable gaits, e.g. the
    MuJoCo gait solved from the analytic one at the same parameters: :mod:`mjgait.studies.experiments.crosscheck`);
    a point whose key is there, without solver options or held targets, takes its record instead of a solve.

    ``dask``: a scheduler address or a ``distributed.Client``; else a local pool of
    ``workers`` processes (1: in this process). ``backend`` (from
    :func:`make_backend`) may be shared by several studies. ``resume`` replays
    ``points.jsonl`` in ``out_dir``; without it a folder holding a journal, or the results of
    an earlier run, is refused unless ``overwrite`` (which sets those files aside, once the
    executor is reached). The folder is locked (``.lock``, ``fcntl``) while the study runs.

    Raises :class:`StudyError` (bad input: a swing study, a name that is not a slug, an unusable
    or busy folder, a journal of another run) before anything is deleted, and
    :class:`~mjgait.studies.machinery.executors.InfrastructureError` when the executor fails
    (the journal keeps every finished point).
    """
    if study.kind == "swing":
        raise StudyError(f"{study.source}: kind 'swing' is run by mjgait.studies.experiments.swing, "
                         "not by the sweep runner")
    name = check_name(study.name, study.source)  # a Study made by hand, not by parse_study
    out = Path(out_dir) if out_dir is not None else Path("sweep_out") / name
    lock = lock_folder(out)
    try:
        return _run_locked(study, out, engine=engine, workers=workers, dask=dask, resume=resume, solver=solver,
                           progress=progress, backend=backend, overwrite=overwrite, seeds=seeds)
    finally:
        lock.close()


def lock_folder(out: Path) -> Any:
    """Create ``out`` and hold an exclusive lock on ``out/.lock``; StudyError when it cannot be had.

    The lock file is deleted when the lock is released (:meth:`_ParentOnlyLock.close`); a process
    that locked a file meanwhile deleted finds it is no longer ``out/.lock`` and locks the new one."""
    import fcntl

    if out.exists() and not out.is_dir():
        raise StudyError(f"--out {out}: exists and is not a folder")
    path = out / _LOCK
    busy = f"--out {out}: another sweep is writing into this folder (it holds {path})"
    for _ in range(100):  # each retry follows a sweep that released the folder just now
        try:
            out.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as e:
            raise StudyError(f"--out {out}: cannot create the folder or write into it ({e.strerror or e})"
                             ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise StudyError(busy) from None
        mine = os.fstat(fd)
        try:
            now = os.stat(path, follow_symlinks=False)
        except OSError:
            now = None
        if now is not None and (now.st_ino, now.st_dev) == (mine.st_ino, mine.st_dev):
            return _ParentOnlyLock(fd, path)
        os.close(fd)  # the file was deleted by the sweep that held it: lock the one now there
    raise StudyError(busy)


class _ParentOnlyLock:
    """The lock of an output folder (an open ``.lock`` file); forked workers close their copy at start."""

    def __init__(self, fd: int, path: Path) -> None:
        self.fd = fd
        self.path = path
        PARENT_ONLY_FDS.add(self.fd)

    def close(self) -> None:
        """Delete the lock file, then release it (while locked, no other sweep has it open as its lock)."""
        PARENT_ONLY_FDS.discard(self.fd)
        try:
            if os.stat(self.path, follow_symlinks=False).st_ino == os.fstat(self.fd).st_ino:
                os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)


def _figure_names(name: Any, figure: Any) -> list[str]:
    """The figure files a study of ``name`` (and ``figure`` label) writes into its folder."""
    from mjgait.studies.machinery.figures import FIGURE_FORMATS

    try:
        check_name(name)
    except StudyError:
        return []
    stems = [name] + ([f"fig{figure}_{name}"] if isinstance(figure, str) and FIGURE_LABEL.fullmatch(figure) else [])
    return [f"{s}.{fmt}" for s in stems for fmt in FIGURE_FORMATS]


def _earlier_files(out: Path, study: Study, *, resuming: bool = False) -> list[str]:
    """The files of an earlier run in ``out``: results and figures (of this study's name and of the
    study in ``results.json``), then the journal. ``resuming`` (the journal is this study's): the
    results and figures only when ``results.json`` names another study (a folder that an older
    version's killed ``--overwrite`` left mixed), else none."""
    figures = _figure_names(study.name, study.figure)
    try:
        old = json.loads((out / "results.json").read_text(encoding="utf-8")).get("study", {})
        figures += _figure_names(old.get("study", {}).get("name"), old.get("study", {}).get("figure"))
    except (OSError, ValueError, AttributeError, RecursionError):
        old = None
    if resuming:
        if old is None or old == json.loads(json.dumps(study.to_dict(), default=str)):
            return []
        names = [*_RESULTS, *dict.fromkeys(figures)]
    else:
        names = [*_RESULTS, *dict.fromkeys(figures), _JOURNAL]
    return [n for n in names if os.path.lexists(out / n)]


def _set_aside(out: Path, names: list[str]) -> None:
    """Move ``names`` (in order) out of ``out`` into a fresh hidden folder, then delete it. Each
    move is one rename: killed at any moment, ``out`` holds the rest of the earlier run only."""
    if not names:
        return
    aside = Path(tempfile.mkdtemp(prefix=_ASIDE, dir=out))
    for n in names:
        os.replace(out / n, aside / n)
    shutil.rmtree(aside, ignore_errors=True)


def _remove_leftovers(out: Path) -> None:
    """Delete the hidden folders of a set-aside that was killed before it deleted them."""
    for e in os.scandir(out):
        if e.name.startswith(_ASIDE) and e.is_dir(follow_symlinks=False):
            shutil.rmtree(e.path, ignore_errors=True)


def _run_locked(study: Study, out: Path, *, engine: str, workers: int, dask: Any, resume: bool, solver: str,
                progress: bool, backend: Any, overwrite: bool, seeds: dict[str, dict[str, Any]] | None = None
                ) -> SweepOutcome:
    jpath = out / _JOURNAL
    if jpath.exists() and not resume and not overwrite:
        raise StudyError(f"--out {out}: holds the journal of an earlier run ({jpath.name}): "
                         "continue it with --resume or replace it with --overwrite")
    _remove_leftovers(out)
    resuming = resume and jpath.exists() and jpath.stat().st_size > 0
    earlier = _earlier_files(out, study, resuming=resuming)
    stray = [n for n in earlier if n != _JOURNAL]
    if stray and not overwrite and not resuming:
        raise StudyError(f"--out {out}: holds results of an earlier run ({', '.join(stray[:3])}) without their "
                         "journal: replace them with --overwrite")
    header = journal_header(study, engine=engine, solver=solver, options=SOLVER_DEFAULTS)
    own_backend = backend is None
    t0 = time.perf_counter()
    from tqdm import tqdm

    bar = tqdm(total=study.n_grid_points(), desc=study.name, unit="pt", disable=not progress, leave=False,
               dynamic_ncols=True)
    counts: dict[str, int] = {}

    seen: dict[str, dict[str, Any]] = {}  # the records of the points this run visits

    def on_record(rec: dict[str, Any]) -> None:
        seen[rec["key"]] = rec
        if rec["meta"]["role"] == "locate":  # names an edge; no point of the table or the progress bar
            return
        counts[rec["status"]] = counts.get(rec["status"], 0) + 1
        if rec["meta"]["role"] != "grid":  # an edge point: their number is known only as they come
            bar.total += 1
        bar.update(1)
        bar.set_postfix(ok=counts.get(Status.OK, 0), failed=sum(counts.values()) - counts.get(Status.OK, 0),
                        refresh=False)

    ctx = Ctx(study, locate_edges=solver == DEFAULT_SOLVER)
    reference: dict[str, Any] = {}
    interrupted = False
    summaries: list[dict] = []
    n_solved = n_resumed = 0
    journal = None
    # the points' step maps, shared by the workers of this run (points.shared_step_maps): the points
    # past a stability edge repeat each other's maps; the folder lives as long as the run, and those
    # of killed runs are deleted here
    from mjgait.engines.mujoco.memo import new_memo_folder, remove_stale_memo_folders

    remove_stale_memo_folders()
    memo = new_memo_folder() if shares_step_maps(engine) else None
    try:
        if own_backend:
            backend = make_backend(workers=workers, dask=dask)
        if not resuming:  # after the executor is reached: nothing lost before
            _set_aside(out, earlier)
        journal = Journal(jpath, header, resume=resume)
        if resuming:  # the journal is this study's: another study's results beside it go
            _set_aside(out, earlier)
        summaries, n_solved, n_resumed = _drive(study_root(ctx, reference), backend, journal, solver, engine,
                                                on_record, memo, seeds)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        if journal is not None:
            journal.close()
        if own_backend and backend is not None:
            try:
                backend.close()
            except Exception:
                pass
        if memo is not None:
            shutil.rmtree(memo, ignore_errors=True)
    wall = time.perf_counter() - t0
    # finished: the points this run visited (every journal record of this study, and nothing else);
    # interrupted: every point the journal keeps
    done = seen if not interrupted else journal.records if journal is not None else {}
    # the records of the gait points (a "locate" record names an edge, it is no point of the table)
    records = sorted((r for r in done.values() if r["meta"]["role"] != "locate"), key=lambda r: sort_key(r, study))
    edges = sorted((s for s in summaries if s.get("branch") != "start"), key=lambda s: s["branch"])
    outcome = SweepOutcome(study, out, records, edges, wall, n_solved, n_resumed, interrupted,
                           journal.skipped if journal is not None else [])
    if interrupted:
        return outcome
    cols = csv_columns(study)
    write_text(out / "results.csv", csv_text(records, cols))
    by_status: dict[str, int] = {}
    for r in records:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    times = [r.get("solve_time_s", 0.0) for r in records if "solve_time_s" in r]
    meta = {
        "study": study.to_dict(), "study_file": study.source, "engine": engine, "solver": solver,
        "versions": package_versions(), "cpu_count": os.cpu_count(),
        "backend": type(backend).__name__.lstrip("_").lower() if backend is not None else None,
        "edges": edges, "counts_by_status": by_status, "n_points": len(records),
        "n_solved_this_run": n_solved,
        "n_resumed": n_resumed, "wall_s": wall, "solve_time_s_total": float(sum(times)),
        "targets": ctx.targets, "solver_options": ctx.kwargs,
        "columns": cols,
    }
    write_text(out / "results.json", json.dumps(meta, indent=2, default=str) + "\n")
    if study.rows is not None:
        write_text(out / "boundary.csv", boundary_csv(edges, study.rows.param))
    return outcome


def boundary_csv(edges: list[dict[str, Any]], row_param: str) -> str:
    """The stable region's boundary of a grid as CSV: the edge of each row branch (kind, value, critical
    multiplier, constraint), one line per row value and direction; the row parameter's own branches left out."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["branch", row_param, "param", "kind", "edge", "multiplier", "constraint", "tol"])
    for e in edges:
        if e.get("param") == row_param or row_param not in e:
            continue
        w.writerow([e["branch"], repr(float(e[row_param])), e["param"], e.get("kind") or "bisected",
                    "" if e.get("edge") is None else repr(float(e["edge"])),
                    "" if e.get("multiplier") is None else repr(float(e["multiplier"])),
                    e.get("constraint") or "", "" if e.get("edge_tol") is None else repr(float(e["edge_tol"]))])
    return buf.getvalue()
