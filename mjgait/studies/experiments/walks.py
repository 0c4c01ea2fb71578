"""Walk studies (``kind = "walk"``, "Beyond the paper"): perturbed walks and
robustness measures over crouch, run by ``mjgait sweep NAME`` like the other studies.

A walk study's ``[walk]`` table (validated by :func:`mjgait.studies.experiments.walk_spec.parse_walk`, one-line
:class:`~mjgait.studies.machinery.files.StudyError` s) names a ``measure`` and its grid:

``measure = "trip"`` (MuJoCo)
    walks of ``steps`` steps with the swing foot's floor contact on, from the periodic
    gait at every ``crouch_deg`` × ``pushoff_Ns``: steps completed and swing-floor contacts;
    the trip onset per push-off is the smallest crouch whose walk ends early.
``measure = "floor_step"`` (``engines``)
    the largest step down and step up (mm) survived for ``steps`` steps, by bisection to
    ``tol_mm`` within [0, ``max_mm``] (``max_mm`` when even that is survived).
``measure = "gsn"`` (``engines``)
    the gait sensitivity norm for a floor-height step
    (:func:`mjgait.gait.robustness.gait_sensitivity_norm`) beside the largest |Floquet multiplier|.
``measure = "pushoff_duration"`` (MuJoCo)
    periodic gaits with the push-off a constant force over each of ``duration_ms`` of late
    stance, ending at heel strike (:mod:`mjgait.engines.mujoco.perturb`), continued in T
    from the impulsive gait (where a duration's Newton from the gait before it fails, it is retried from the
    impulsive gait; after :data:`DURATION_MAX_FAILURES` consecutive durations without a gait the longer ones
    are skipped):
    ΔKFS, clearance, speed, stability and whether the Floquet estimate saw a smooth map.

Files in ``--out``: ``results.csv`` (one row per point), ``results.json`` (the study as read,
the rows, the summary, wall time, package versions) and the figure ``<name>.png``
(:mod:`mjgait.studies.experiments.walk_figures`). Points run in ``workers`` forked processes.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from mjgait.gait.record import gait_record, json_safe
from mjgait.studies.experiments.walk_spec import WalkSpec
from mjgait.walker.params import WalkerParams

__all__ = ["walk_tasks", "run_walk_task", "run_walk_study", "summarize", "walk_out_dir", "reused_results",
           "write_walk_study", "task_cost_order"]

# ---- points -------------------------------------------------------------------------------

def _gait_row(g) -> dict[str, Any]:
    """A gait's columns of a walk-study row, from its flat record
    (:func:`mjgait.gait.record.gait_record`, the gait's own status) and the Floquet smoothness."""
    rec = gait_record(g, classify=False)
    return {"periodic": rec["periodic"], "stable": rec["stable"],
            "floquet_max": max(rec["floquet_abs"], default=math.nan),
            "floquet_smooth": (g.measures or {}).get("floquet_smooth") if rec["periodic"] else None,
            "delta_kfs_deg": rec["delta_kfs_deg"], "foot_clearance_mm": rec["foot_clearance_mm"],
            "speed_m_s": rec["speed_m_s"], "gait_status": rec["status"], "reason": rec["reason"]}


#: the duration series of one crouch ends after this many consecutive durations without a periodic gait (as a
#: sweep's branch does): a longer duration spreads the same impulse as a smaller force, which does less work
#: on the walker, so a gait that is lost does not come back; the rest are recorded as skipped
DURATION_MAX_FAILURES = 2


def _skipped_row(key: dict[str, Any], T: float, why: str) -> dict[str, Any]:
    return {**key, "duration_ms": T, "periodic": False, "stable": False, "floquet_max": math.nan,
            "floquet_smooth": None, "delta_kfs_deg": math.nan, "foot_clearance_mm": math.nan, "speed_m_s": math.nan,
            "gait_status": "skipped", "reason": why, "wall_s": 0.0}


def run_walk_task(task: dict[str, Any]) -> list[dict[str, Any]]:
    """One task: the rows of one (engine, push-off, crouch), or one crouch's duration series."""
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.robustness import gait_sensitivity_norm, largest_floor_step
    from mjgait.gait.solve import solve_gait
    from mjgait.gait.walking import walk

    m, e = task["measure"], task["engine"]
    p = WalkerParams(**{**task["base"], "crouch_deg": task["crouch_deg"], "pushoff_Ns": task["pushoff_Ns"]})
    key = {"engine": e, "crouch_deg": p.crouch_deg, "pushoff_Ns": p.pushoff_Ns}
    if m == "pushoff_duration":
        rows, prev, fails, last_fail = [], None, 0, math.nan
        impulse = None  # this crouch's impulsive gait (T = 0), where the continuation in T restarts
        for T in task["duration_ms"]:
            if fails >= DURATION_MAX_FAILURES:
                rows.append(_skipped_row(key, T, f"the continuation in the duration ended after {fails} "
                                                 f"consecutive durations without a periodic gait (last at "
                                                 f"{last_fail:g} ms)"))
                continue
            t0 = time.perf_counter()
            g = find_gait(p, engine=e, pushoff_duration_s=T * 1e-3,
                          guess=None if prev is None else prev.fixed_point, guess_params=None if prev is None else p)
            if not g.periodic and prev is not None and prev is not impulse:
                # the continuation in T lost it: Newton from the impulsive gait of the same walker, with its
                # Jacobian (what find_gait would start from, less its walk from the nominal gait with this
                # duration, which repeats the same failing solves at every crouch on its way)
                g = (solve_gait(p, impulse.fixed_point, engine=e, jacobian=impulse.jacobian,
                                step_options={"pushoff_duration_s": T * 1e-3})
                     if impulse is not None else find_gait(p, engine=e, pushoff_duration_s=T * 1e-3))
            if g.periodic:
                prev = g
                if T == 0.0:
                    impulse = g
            fails, last_fail = (0, last_fail) if g.periodic else (fails + 1, T)
            rows.append({**key, "duration_ms": T, **_gait_row(g), "wall_s": time.perf_counter() - t0})
        return rows
    t0 = time.perf_counter()
    g = find_gait(p, engine=e)
    row = {**key, **_gait_row(g)}
    if not g.periodic:
        return [{**row, "wall_s": time.perf_counter() - t0}]
    if m == "trip":
        w = walk(p, engine=e, steps=task["steps"], gait=g, floor_contact=True)
        row.update(steps_completed=w.steps_completed, tripped=w.fell, walk_status=str(w.status),
                   n_contacts=len(w.contacts), contact_impulse_Ns=sum(c["impulse_Ns"] for c in w.contacts),
                   first_contact_pct=w.contacts[0]["pct_cycle"] if w.contacts else math.nan,
                   reason=w.reason)
    elif m == "floor_step":
        kw = {"gait": g, "steps": task["steps"], "tol_m": task["tol_mm"] * 1e-3, "max_m": task["max_mm"] * 1e-3}
        row.update(step_down_mm=1e3 * largest_floor_step(p, e, down=True, **kw),
                   step_up_mm=1e3 * largest_floor_step(p, e, down=False, **kw))
    elif m == "gsn":
        r = gait_sensitivity_norm(g, e) if g.jacobian is not None else {}
        row.update(gsn=r.get("gsn", math.nan), gsn_direct=r.get("gsn_direct", math.nan))
    row["wall_s"] = time.perf_counter() - t0
    return [row]


def walk_tasks(study) -> list[dict[str, Any]]:
    """The study's independent tasks (see :func:`run_walk_task`)."""
    sp: WalkSpec = study.walk
    base = {k: v for k, v in study.base.items() if k not in ("crouch_deg", "pushoff_Ns")}
    common = {"measure": sp.measure, "base": base, "steps": sp.steps, "tol_mm": sp.tol_mm, "max_mm": sp.max_mm,
              "duration_ms": list(sp.duration_ms)}
    return [{**common, "engine": e, "pushoff_Ns": P, "crouch_deg": c}
            for e in sp.engines for P in sp.pushoff_Ns for c in sp.crouch_deg]


#: the measures in the order :func:`task_cost_order` gives their tasks to a shared pool
_COST_RANK = {"pushoff_duration": 0, "trip": 1, "floor_step": 2, "gsn": 3}


def task_cost_order(task: dict[str, Any]) -> tuple:
    """Sort key putting the costlier walk tasks first where they share a worker pool with other work
    (longest first, so that the end of a run does not wait on one long task started late): a duration
    series (one MuJoCo gait after another) before a trip walk, before a floor-step bisection, before a
    gait sensitivity norm; within a measure, the larger crouch and push-off first (gaits near the crouch
    edge, and searches past it that find none, cost the most maps)."""
    return (_COST_RANK.get(task["measure"], len(_COST_RANK)), -task["crouch_deg"], -task["pushoff_Ns"])


def summarize(spec: WalkSpec, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The study's headline numbers (what the paper's report tables show)."""
    if spec.measure == "trip":
        onset = {}
        for P in spec.pushoff_Ns:
            trips = sorted(r["crouch_deg"] for r in rows if r["pushoff_Ns"] == P and r.get("tripped"))
            onset[f"{P:g}"] = trips[0] if trips else None
        return {"trip_onset_crouch_deg": onset, "steps": spec.steps}
    if spec.measure == "floor_step":
        return {"largest_step_mm": [{k: r.get(k) for k in ("engine", "crouch_deg", "pushoff_Ns", "step_down_mm",
                                                            "step_up_mm")} for r in rows],
                "tol_mm": spec.tol_mm, "max_mm": spec.max_mm, "steps": spec.steps}
    if spec.measure == "pushoff_duration":
        out = {}
        for c in spec.crouch_deg:
            st = [r["duration_ms"] for r in rows if r["crouch_deg"] == c and r["stable"]]
            per = [r["duration_ms"] for r in rows if r["crouch_deg"] == c and r["periodic"]]
            out[f"{c:g}"] = {"periodic_ms": per, "stable_ms": st}
        return {"by_crouch": out}
    return {}


# ---- files --------------------------------------------------------------------------------

def _csv(rows: list[dict[str, Any]]) -> str:
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(k) is None or (isinstance(r.get(k), float) and math.isnan(r[k]))
                    else (f"{r[k]:.12g}" if isinstance(r.get(k), float) else r[k]) for k in cols])
    return buf.getvalue()


def run_walk_study(study, *, out_dir: str | Path | None = None, workers: int = 1, reuse: bool = False,
                   fmt: str = "png", progress: bool = False) -> dict[str, Any]:
    """Run a ``kind = "walk"`` study and write its files; returns the results object.

    ``reuse``: return the ``results.json`` already in ``out_dir`` when it holds this very
    study (the same parsed tables) from this package version, without running anything.
    """
    out = walk_out_dir(study, out_dir)
    if reuse and (old := reused_results(study, out)) is not None:
        return old
    t0 = time.perf_counter()
    tasks = walk_tasks(study)
    if workers > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(min(workers, len(tasks)), mp_context=multiprocessing.get_context("fork")) as ex:
            parts = list(ex.map(run_walk_task, tasks))
    else:
        parts = []
        for i, t in enumerate(tasks):
            parts.append(run_walk_task(t))
            if progress:
                print(f"  {study.name}: {i + 1}/{len(tasks)}", flush=True)
    return write_walk_study((study, str(out), parts, time.perf_counter() - t0, workers, fmt))


def walk_out_dir(study, out_dir: str | Path | None) -> Path:
    """The study's output folder (``sweep_out/<name>`` by default), created; a study that is not a walk
    study is refused here."""
    from mjgait.studies.machinery.files import StudyError

    if study.kind != "walk" or study.walk is None:
        raise StudyError(f"{study.source}: not a walk study")
    out = Path(out_dir) if out_dir is not None else Path("sweep_out") / study.name
    out.mkdir(parents=True, exist_ok=True)
    return out


def reused_results(study, out: Path) -> dict[str, Any] | None:
    """The ``results.json`` in ``out`` where it holds this very study (the same parsed tables) from this
    package version; None otherwise."""
    from mjgait._version import __version__

    res_path = out / "results.json"
    if not res_path.is_file():
        return None
    try:
        old = json.loads(res_path.read_text())
    except (OSError, ValueError):
        return None
    if old and old.get("study") == json_safe(study.to_dict()) and old.get("version") == __version__:
        return old
    return None


def write_walk_study(job: tuple) -> dict[str, Any]:
    """Write a walk study's files from the rows of its tasks and return its results object; ``job``:
    ``(study, out folder, parts, wall_s, workers, fmt)``, ``parts`` the lists of rows that
    :func:`run_walk_task` returned for :func:`walk_tasks`, in their order (one argument: a task of a worker
    pool, which draws the figure away from the threads of the process that runs the pool)."""
    from mjgait._version import __version__
    from mjgait.infra.outputs import write_text
    from mjgait.studies.experiments.walk_figures import plot_walk_study
    from mjgait.studies.machinery.runner import package_versions

    study, out, parts, wall_s, workers, fmt = job
    out = Path(out)
    rows = [r for part in parts for r in part]
    res = {"study": json_safe(study.to_dict()), "name": study.name, "measure": study.walk.measure,
           "version": __version__, "rows": rows, "summary": summarize(study.walk, rows), "wall_s": wall_s,
           "workers": workers, "versions": package_versions()}
    res = json_safe(res)
    write_text(out / "results.csv", _csv(rows))
    fig = plot_walk_study(study, rows, out / f"{study.name}.{fmt}")
    res["figure"] = str(fig)
    write_text(out / "results.json", json.dumps(res, indent=2) + "\n")
    return res
