"""The "Beyond the paper" section of the paper report: the walk studies
(``kind = "walk"``, :mod:`mjgait.studies.experiments.walks`) run and tabulated.

:func:`run_beyond` runs them into ``OUT/<study>/`` (reusing a finished run of the same study
with ``resume``); :func:`beyond_section` returns the report's Markdown lines.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

__all__ = ["run_beyond", "beyond_section"]


def run_beyond(studies: dict[str, Any], out: Path, *, workers: int = 2, resume: bool = False,
               backend: Any = None) -> tuple[dict[str, dict], dict[str, float]]:
    """Run each walk study; returns (results by name, wall times by name).

    ``backend`` (a task backend of :mod:`mjgait.studies.machinery.executors`, e.g. the paper's shared worker
    pool): the tasks of all the walk studies are given to it, costliest first
    (:func:`mjgait.studies.experiments.walks.task_cost_order`) and at most ``workers`` at a time, so that
    work others give the same pool meanwhile (the paper's sweeps) is not queued behind them all; each
    study's files are written by a task of the pool once its last task is done. A study's wall time is
    then from its first task given to the pool to its files written. Without ``backend``, one study after
    the other, each on its own pool of ``workers`` processes (:func:`run_walk_study`)."""
    from mjgait.studies.experiments.walks import run_walk_study

    if backend is None:
        results, timings = {}, {}
        for n, st in studies.items():
            t0 = time.perf_counter()
            results[n] = run_walk_study(st, out_dir=out / n, workers=workers, reuse=resume)
            timings[n] = time.perf_counter() - t0
        return results, timings
    return _run_on(backend, studies, out, workers=workers, resume=resume)


def _run_on(backend: Any, studies: dict[str, Any], out: Path, *, workers: int, resume: bool
            ) -> tuple[dict[str, dict], dict[str, float]]:
    from concurrent.futures import FIRST_COMPLETED, wait

    from mjgait.studies.experiments.walks import (
        reused_results,
        run_walk_task,
        task_cost_order,
        walk_out_dir,
        walk_tasks,
        write_walk_study,
    )

    results: dict[str, dict] = {}
    timings: dict[str, float] = {}
    parts: dict[str, list] = {}
    folders: dict[str, Path] = {}
    queue: list[tuple[tuple, str, int, dict]] = []
    for n, st in studies.items():
        folders[n] = walk_out_dir(st, out / n)
        if resume and (old := reused_results(st, folders[n])) is not None:
            results[n], timings[n] = old, 0.0
            continue
        tasks = walk_tasks(st)
        parts[n] = [None] * len(tasks)
        queue += [(task_cost_order(t), n, i, t) for i, t in enumerate(tasks)]
    queue.sort(key=lambda q: q[0])  # stable: equal keys keep the studies' and tasks' order
    started: dict[str, float] = {}
    left = {n: len(p) for n, p in parts.items()}
    running: dict[Any, tuple[str, int]] = {}
    finishing: dict[Any, str] = {}

    def write_files(n: str, wall_s: float) -> None:  # a study's files, by a task of the pool
        finishing[backend.submit(write_walk_study, (studies[n], str(folders[n]), parts[n], wall_s, workers,
                                                    "png"))] = n

    for n in [n for n, k in left.items() if k == 0]:  # no tasks: the files at once
        started[n] = time.perf_counter()
        write_files(n, 0.0)
    try:
        while queue or running or finishing:
            while queue and len(running) < max(1, workers):
                _, n, i, t = queue.pop(0)
                started.setdefault(n, time.perf_counter())
                running[backend.submit(run_walk_task, t)] = (n, i)
            done, _ = wait(set(running) | set(finishing), return_when=FIRST_COMPLETED)
            for f in done:
                if f in finishing:
                    n = finishing.pop(f)
                    results[n], timings[n] = f.result(), time.perf_counter() - started[n]
                    continue
                n, i = running.pop(f)
                parts[n][i] = f.result()
                left[n] -= 1
                if left[n] == 0:
                    write_files(n, time.perf_counter() - started[n])
    except BaseException:
        for f in list(running) + list(finishing):
            f.cancel()
        raise
    return {n: results[n] for n in studies}, {n: timings[n] for n in studies}


def _f(x: Any, nd: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


def _trip(st, res) -> list[str]:
    sp, rows = st.walk, res["rows"]
    on = res["summary"]["trip_onset_crouch_deg"]
    L = [f"Walks of {sp.steps} steps (MuJoCo) with the swing foot's floor contact on. Trip onset (smallest "
         "crouch whose walk ends early; — : none tripped up to the largest crouch):", "",
         "| push-off (N s) | trip onset crouch (deg) |", "|---|---|"]
    L += [f"| {P} | {_f(c)} |" for P, c in on.items()] + [""]
    L += ["Steps completed / swing-floor contacts (— : no periodic gait to start from):", "",
          "| crouch (deg) | " + " | ".join(f"{P:g} N s" for P in sp.pushoff_Ns) + " |",
          "|---|" + "---|" * len(sp.pushoff_Ns)]
    for c in sp.crouch_deg:
        cells = []
        for P in sp.pushoff_Ns:
            r = next((r for r in rows if r["crouch_deg"] == c and r["pushoff_Ns"] == P), None)
            cells.append("—" if r is None or r.get("steps_completed") is None
                         else f"{r['steps_completed']} / {r['n_contacts']}")
        L.append(f"| {c:g} | " + " | ".join(cells) + " |")
    return L


def _floor_step(st, res) -> list[str]:
    sp = st.walk
    L = [f"Largest floor step survived for {sp.steps} steps, by bisection to {sp.tol_mm:g} mm within "
         f"0–{sp.max_mm:g} mm:", "", "| crouch (deg) | engine | step down (mm) | step up (mm) |", "|---|---|---|---|"]
    for r in sorted(res["rows"], key=lambda r: (r["crouch_deg"], r["engine"])):
        L.append(f"| {r['crouch_deg']:g} | {r['engine']} | {_f(r.get('step_down_mm'))} | {_f(r.get('step_up_mm'))} |")
    return L


def _gsn(st, res) -> list[str]:
    sp = st.walk
    by = {(r["crouch_deg"], r["engine"]): r for r in res["rows"]}
    L = ["Gait sensitivity norm for a floor-height step (step time s/m and step length m/m together) "
         "beside the largest |Floquet multiplier|:", "",
         "| crouch (deg) | " + " | ".join(f"GSN {e}" for e in sp.engines) + " | "
         + " | ".join(f"max abs Floquet {e}" for e in sp.engines) + " |", "|---|" + "---|" * (2 * len(sp.engines))]
    for c in sp.crouch_deg:
        g = [_f(by.get((c, e), {}).get("gsn")) for e in sp.engines]
        fl = [_f(by.get((c, e), {}).get("floquet_max")) for e in sp.engines]
        L.append(f"| {c:g} | " + " | ".join(g + fl) + " |")
    return L


def _pushoff_duration(st, res) -> list[str]:
    L = ["Periodic MuJoCo gaits with the push-off a constant force over the last T of stance, ending at heel "
         "strike (T = 0: the paper's impulse):", "",
         "| crouch (deg) | T (ms) | periodic | stable | max abs Floquet | smooth map | ΔKFS (deg) | "
         "clearance (mm) | speed (m/s) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(res["rows"], key=lambda r: (r["crouch_deg"], r["duration_ms"])):
        L.append(f"| {r['crouch_deg']:g} | {r['duration_ms']:g} | {_f(r['periodic'])} | {_f(r['stable'])} | "
                 f"{_f(r.get('floquet_max'))} | {_f(r.get('floquet_smooth'))} | {_f(r.get('delta_kfs_deg'), 4)} | "
                 f"{_f(r.get('foot_clearance_mm'))} | {_f(r.get('speed_m_s'), 4)} |")
    return L


_TABLES = {"trip": _trip, "floor_step": _floor_step, "gsn": _gsn, "pushoff_duration": _pushoff_duration}


def beyond_section(studies: dict[str, Any], results: dict[str, dict], out: Path,
                   timings: dict[str, float] | None = None) -> list[str]:
    """The report's "Beyond the paper" section (Markdown lines)."""
    if not studies:
        return []
    L = ["## Beyond the paper", "",
         "Perturbed walks and robustness (`mjgait walk`, the walk studies `sweeps/*.toml` of "
         "kind `walk`). Coarse resolutions, as each study file says.", ""]
    for n, st in studies.items():
        res = results[n]
        L += [f"### {st.title} (`sweeps/{n}.toml`)", ""]
        L += _TABLES[st.walk.measure](st, res)
        L.append("")
        if timings and n in timings:
            L += [f"{len(res['rows'])} rows, {timings[n]:.1f} s.", ""]
        fig = Path(res.get("figure", ""))
        if fig.name:
            rel = fig.relative_to(out) if fig.is_relative_to(out) else fig
            L += [f"![{n}]({rel})", ""]
    return L
