"""The paper report: every study of the paper run and written up in Markdown with its figures.

:func:`run_paper` (the ``mjgait paper`` command, :mod:`mjgait.cli.paper`) runs each study file
in ``sweeps/`` (continuation sweeps and grids through
:func:`mjgait.studies.machinery.runner.run_study`, all at once on one shared worker pool; swing
experiments through :mod:`mjgait.studies.experiments.swing`),
then writes ``DIR/report.md`` with: the nominal and 22.5 deg gaits (measures
and stick figures), our nominal measures beside the paper's published ones,
Figs 4-9, the range edges found, the ΔKFS-with-crouch trend per grid row, the
discussion experiments and the wall times. Each study's CSV/JSON lie in
``DIR/<study>/``; ``--resume`` continues interrupted studies.
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np

from mjgait.studies.machinery.files import SWEEPS_DIR, Study, StudyError, load_study
from mjgait.walker.params import WalkerParams

__all__ = ["PAPER_NOMINAL", "run_paper"]

#: the paper's published nominal gait (its nominal-results section); a comparison column only.
PAPER_NOMINAL: dict[str, tuple[float, str]] = {
    "speed_m_s": (0.85, "m/s"),
    "step_frequency_steps_s": (1.03, "steps/s"),
    "step_length_m": (0.83, "m"),
    "delta_kfs_deg": (38.0, "deg"),
    "knee_strike_pct": (75.0, "% cycle"),
    "foot_clearance_mm": (2.2, "mm"),
    "energy_J.pushoff": (10.2, "J"),
    "energy_J.knee_strike_loss": (2.5, "J"),
    "energy_J.heel_strike_loss": (7.7, "J"),
    "pushoff_swing_share": (0.25, "fraction"),
}

#: Fig 5 families: (panel, parameter, values)
FIG5 = (("(a) crouch", "crouch", "crouch_deg", (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)),
        ("(b) push-off", "pushoff", "pushoff_Ns", (20.0, 32.0, 40.0, 60.0, 80.0, 96.0)),
        ("(c) hip stiffness", "hip", "hip_k_Nm_per_rad", (0.0, 1.0, 2.0, 3.0, 4.0)))

ORDER = ("crouch", "pushoff", "hip", "pushoff_x_crouch", "hip_x_crouch", "crouch_constant_speed",
         "crouch_constant_pushoff_direction", "swing_no_gravity", "swing_fixed_hip")
#: the classic passive walkers' slope studies: run (with the report's "Classic walkers" section) only
#: when asked for (``classic=True``, ``mjgait paper --classic``) or named in ``only``
CLASSIC_STUDIES = ("simplest_slope", "compass_slope")


def _flat(gait: Any) -> dict[str, float]:
    """The gait's flat record (:func:`mjgait.gait.record.gait_record`) plus the push-off share of the swing leg."""
    from mjgait.gait.record import gait_record

    out = gait_record(gait, classify=False)
    e = out["energy_J.pushoff"]
    out["pushoff_swing_share"] = out["energy_J.pushoff_swing_leg"] / e if e else math.nan
    return out


def _noop(i: int) -> int:
    return i


def _plot(job: tuple[str, Study, str]) -> list[Path]:
    """One study's figures (:func:`mjgait.studies.machinery.figures.plot_study`) from ``(csv path, study,
    output folder)``: a task of the worker pool, so that drawing never holds up the study drivers."""
    from mjgait.studies.machinery.figures import plot_study

    csv_path, study, out = job
    return plot_study(Path(csv_path), study, out_dir=Path(out))


def _nearest_ok(rows: list[dict[str, Any]], param: str, value: float) -> dict[str, Any] | None:
    ok = [r for r in rows if r["status"] == "ok"]
    return min(ok, key=lambda r: abs(r[param] - value)) if ok else None


def _gait_at(params: WalkerParams, rows: list[dict[str, Any]] | None, param: str, engine: str) -> Any:
    """Solve the gait at ``params``, warm-started from the nearest stable row of a sweep."""
    from mjgait.gait.continuation import find_gait
    from mjgait.walker.results import SECTION_NAMES

    near = _nearest_ok(rows or [], param, getattr(params, param))
    if near is None:
        return find_gait(params, engine=engine)
    fp = np.array([near[f"fixed_point.{n}"] for n in SECTION_NAMES])
    gp = params.replace(**{k: near[k] for k in ("crouch_deg", "pushoff_Ns", "hip_k_Nm_per_rad")})
    return find_gait(params, engine=engine, guess=fp, guess_params=gp)


def _stick_figure(gait: Any, out_path: Path, title: str) -> Path:
    """Stick figures of one step at a few instants (Fig 2d/2e style)."""
    from mjgait.infra.outputs import save_figure
    from mjgait.studies.machinery.figures import new_figure
    from mjgait.walker.geometry import segment_points

    st = gait.step
    p = gait.params
    fig = new_figure(8.0, 2.8)
    a = fig.subplots()
    idx = np.linspace(0, len(st.t) - 1, 6).astype(int)
    for j, i in enumerate(idx):
        pts = segment_points(st.q[i], p)
        dx = 0.9 * j
        for leg, col in (("st", "k"), ("sw", "tab:blue")):
            chain = np.array([pts["hip"], pts[f"knee_{leg}"], pts[f"ankle_{leg}"]])
            a.plot(chain[:, 0] + dx, chain[:, 1], "-", color=col, lw=2)
            sole = pts[f"sole_{leg}"]
            a.plot(sole[:, 0] + dx, sole[:, 1], "-", color=col, lw=1)
        a.plot(pts["hip"][0] + dx, pts["hip"][1], "o", color="tab:red", ms=8)
        a.text(pts["hip"][0] + dx, pts["hip"][1] + 0.08, f"{100 * st.t[i] / st.step_time_s / 2:.0f}%",
               ha="center", fontsize=7)
    a.axhline(0.0, color="0.4", lw=0.8)
    a.set_aspect("equal")
    a.set_axis_off()
    a.set_title(title, fontsize=9)
    return save_figure(fig, out_path)


#: ΔKFS counts as not rising between neighbouring stable crouch values when it grows by at most this
#: (deg). A row whose swing knee no longer flexes reads 0 deg at every further crouch, up to the
#: measure's float round-off: such a flat row is "falls with crouch", not a failure. 1e-6 deg is far
#: below any physical change between grid points (~0.5 deg of ΔKFS per deg of crouch).
DKFS_TOL_DEG = 1e-6


def _trend(rows: list[dict[str, Any]], row_param: str) -> dict[str, Any]:
    """Per grid row: is ΔKFS non-increasing with crouch over the stable points (within
    :data:`DKFS_TOL_DEG`)? Slope by least squares (deg/deg)."""
    by: dict[float, list[tuple[float, float]]] = {}
    for r in rows:
        if r["status"] == "ok":
            by.setdefault(r[row_param], []).append((r["crouch_deg"], r["delta_kfs_deg"]))
    out = []
    for rv in sorted(by):
        pts = sorted(by[rv])
        if len(pts) < 2:
            continue
        c, d = np.array(pts).T
        mono = bool(np.all(np.diff(d) <= DKFS_TOL_DEG))
        out.append({"row": rv, "n": len(pts), "crouch_max": float(c.max()), "dkfs_at_0": float(d[0]),
                    "dkfs_at_max": float(d[-1]), "slope": float(np.polyfit(c, d, 1)[0]), "monotone": mono})
    return {"rows": out, "all_monotone": all(o["monotone"] for o in out) if out else False}


def _fmt(x: Any, nd: int = 3) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        return "—" if math.isnan(x) else f"{x:.{nd}g}"
    return str(x)


def run_paper(out_dir: str | Path, *, engine: str = "analytic", workers: int = 2,
              only: list[str] | None = None, resume: bool = False, progress: bool = True,
              overwrite: bool = False, beyond: bool = True, classic: bool = False) -> Path:
    """Run the studies and write ``report.md``; returns its path. ``beyond``: also the walk
    studies (kind "walk") and the report's "Beyond the paper" section; ``classic``: also the classic
    passive walkers' slope studies (:data:`CLASSIC_STUDIES`) and the "Classic walkers" section.

    The steps: choose the studies (:func:`_choose`), run them, the walk studies with the others
    (:func:`_run_studies`), solve the gaits the report shows (:func:`_report_gaits`) and write the report
    (:func:`_report`)."""
    t_all = time.perf_counter()
    names, studies, walk_studies = _choose(only, beyond, classic)
    out = _out_folder(out_dir)
    results, figures, timings, limps, (beyond_res, beyond_t) = _run_studies(
        studies, names, out, engine=engine, workers=workers, resume=resume, progress=progress,
        overwrite=overwrite, walk_studies=walk_studies)
    t0 = time.perf_counter()
    gaits = _report_gaits(results, out, engine)
    timings["gaits_and_fig5"] = time.perf_counter() - t0
    timings.update(beyond_t)
    wall = time.perf_counter() - t_all
    rep = out / "report.md"
    lines = _report(studies, names, results, figures, timings, gaits, (walk_studies, beyond_res, beyond_t), out,
                    engine=engine, workers=workers, wall=wall, limps=limps)
    rep.write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "paper.json").write_text(json.dumps({"wall_s": wall, "timings_s": timings, "engine": engine,
                                                "workers": workers}, indent=2) + "\n")
    return rep


def _choose(only: list[str] | None, beyond: bool, classic: bool = False
            ) -> tuple[list[str], dict[str, Study], dict[str, Study]]:
    """The study names in report order, the studies run here and the walk studies (``beyond``); the
    classic walkers' studies only with ``classic`` or when ``only`` names them."""
    files = {p.stem: p for p in SWEEPS_DIR.glob("*.toml")}
    if not classic and only is None:
        files = {n: f for n, f in files.items() if n not in CLASSIC_STUDIES}
    names = [n for n in ORDER if n in files] + sorted(set(files) - set(ORDER))
    if only is not None:
        unknown = [n for n in only if n not in files]
        if unknown:
            raise StudyError(f"--only: unknown stud{'y' if len(unknown) == 1 else 'ies'} "
                             f"{', '.join(map(repr, unknown))} (known: {', '.join(names)})")
        names = [n for n in names if n in only]
    studies: dict[str, Study] = {n: load_study(files[n]) for n in names}
    # the walk studies form the "Beyond the paper" section (mjgait.studies.report.beyond)
    walk_studies = {n: st for n, st in studies.items() if st.kind == "walk"} if beyond else {}
    studies = {n: st for n, st in studies.items() if st.kind != "walk"}
    return [n for n in names if n in studies], studies, walk_studies


def _out_folder(out_dir: str | Path) -> Path:
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise StudyError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise StudyError(f"--out {out}: cannot create the folder ({e.strerror or e})") from None
    return out


def _run_studies(studies: dict[str, Study], names: list[str], out: Path, *, engine: str, workers: int,
                 resume: bool, progress: bool, overwrite: bool, walk_studies: dict[str, Study] | None = None
                 ) -> tuple[dict[str, dict[str, Any]], dict[str, list[Path]], dict[str, float], dict[tuple, list[str]],
                            tuple[dict[str, dict], dict[str, float]]]:
    """Run every sweep, grid and swing study, and the walk studies ``walk_studies``; (results, figures, wall
    times) by name, the report's lines on the two-step gaits past the sweeps' period doublings
    (:func:`mjgait.studies.report.edges.limp_lines`) and the walk studies' (results, wall times) by name.

    One work queue for all studies: every sweep and grid runs at once on its own driver thread,
    all feeding the shared worker pool (a study's tail, a lone branch or an edge bisection, no
    longer leaves cores idle), and so do the walk studies, on one more driver thread
    (:func:`mjgait.studies.report.beyond.run_beyond`, costliest tasks first, a few at a time, so the sweeps'
    points are not queued behind them all); the swing experiments run here once the crouch study is done. Each study's
    figures and the two-step gaits past a sweep's period doublings are tasks of the same pool, given to it as
    soon as their study is done (drawing in this process would hold up the driver threads that keep the
    workers busy)."""
    from mjgait.studies.machinery.executors import make_backend
    from mjgait.studies.machinery.runner import run_study
    from mjgait.studies.machinery.tables import read_results
    from mjgait.studies.report.beyond import run_beyond
    from mjgait.studies.report.edges import limp_jobs, limp_key, limp_lines

    results: dict[str, dict[str, Any]] = {}
    limp_futs: dict[tuple[str, str], Any] = {}
    fig_futs: dict[str, Any] = {}
    figures: dict[str, list[Path]] = {}
    timings: dict[str, float] = {}
    backend = make_backend(workers=workers)
    sweep_names = sorted((n for n in names if studies[n].kind != "swing"),
                         key=lambda n: (studies[n].kind != "grid", names.index(n)))
    swing_names = [n for n in names if studies[n].kind == "swing"]

    def one(n: str) -> tuple[Any, float]:
        t0 = time.perf_counter()
        oc = run_study(studies[n], engine=engine, out_dir=out / n, backend=backend, resume=resume,
                       progress=progress, overwrite=overwrite)
        return oc, time.perf_counter() - t0

    # start the workers now, from this thread alone: a pool that forks them later would fork
    # from a process running the driver threads
    for f in [backend.submit(_noop, i) for i in range(max(1, workers))]:
        f.result()
    drivers = ThreadPoolExecutor(max_workers=max(1, len(sweep_names) + 1), thread_name_prefix="mjgait-study")
    try:
        futs = {drivers.submit(one, n): n for n in sweep_names}
        pending = set(futs)
        walks_f = drivers.submit(run_beyond, walk_studies or {}, out, workers=workers, resume=resume,
                                 backend=backend)

        def collect(done: set) -> None:
            for f in sorted(done, key=lambda f: names.index(futs[f])):
                n = futs[f]
                oc, dt = f.result()
                if oc.interrupted:
                    raise KeyboardInterrupt
                results[n] = {"rows": read_results(oc.csv_path), "edges": oc.edges, "wall_s": oc.wall_s}
                for job in limp_jobs(n, studies[n], oc.edges, engine):
                    limp_futs[limp_key(n, job[2])] = backend.submit(limp_lines, job)
                fig_futs[n] = backend.submit(_plot, (str(oc.csv_path), studies[n], str(out)))
                timings[n] = dt

        crouch_f = next((f for f, n in futs.items() if n == "crouch"), None)
        while crouch_f is not None and crouch_f in pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            collect(done)
        for n in swing_names:
            t0 = time.perf_counter()
            results[n] = {"swing": _run_swing(studies[n], results, out / n, engine)}
            figures[n] = [Path(results[n]["swing"]["figure"])]
            timings[n] = time.perf_counter() - t0
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            collect(done)
        t0 = time.perf_counter()
        limps = {k: f.result() for k, f in limp_futs.items()}
        figures.update({n: f.result() for n, f in fig_futs.items()})
        timings["figures_and_two_step_gaits_wait"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        walks = walks_f.result()
        timings["walk_studies_wait"] = time.perf_counter() - t0
    except BaseException:
        drivers.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        drivers.shutdown(wait=True)
    finally:
        backend.close()
    return results, figures, timings, limps, walks


def _run_swing(st: Study, results: dict[str, dict[str, Any]], out: Path, engine: str) -> dict[str, Any]:
    """One swing experiment, its cyclic gaits warm-started from the crouch study's fixed points
    when the experiment's base is the crouch study's (push-off 40 N s, no hip spring)."""
    from mjgait.studies.experiments.swing import run_swing_study

    crows = results.get("crouch", {}).get("rows") if st.base.get("pushoff_Ns", 40.0) == 40.0 \
        and st.base.get("hip_k_Nm_per_rad", 0.0) == 0.0 else None
    gaits = None
    if crows:
        gaits = {c: _gait_at(WalkerParams(**{**st.base, "crouch_deg": c}), crows, "crouch_deg", "analytic")
                 for c in st.swing.crouch_deg}
    return run_swing_study(st, engine=engine, out_dir=out, gaits=gaits)


def _report_gaits(results: dict[str, dict[str, Any]], out: Path, engine: str) -> dict[str, Any]:
    """The nominal and 22.5 deg gaits with their stick figures, and Fig 5 (knee angle families)."""
    from mjgait.gait.measures import cycle_angles
    from mjgait.studies.machinery.figures import plot_knee_families

    crouch_rows = results.get("crouch", {}).get("rows")
    nominal = _gait_at(WalkerParams(), crouch_rows, "crouch_deg", engine)
    crouch22 = _gait_at(WalkerParams(crouch_deg=22.5), crouch_rows, "crouch_deg", engine)
    sticks = []
    for g, lab in ((nominal, "upright (crouch 0°)"), (crouch22, "crouch 22.5°")):
        if g.step is not None and g.fixed_point is not None:
            sticks.append(_stick_figure(g, out / f"fig2_{int(round(10 * g.params.crouch_deg)):03d}.png",
                                        f"one step, {lab}"))
    fams = []
    for panel, study_name, param, values in FIG5:
        rows = results.get(study_name, {}).get("rows")
        if rows is None:
            continue
        curves = []
        for v in values:
            near = _nearest_ok(rows, param, v)
            if near is None or abs(near[param] - v) > 1e-9:
                continue
            g = _gait_at(WalkerParams(**{param: v}), rows, param, engine)
            if g.step is not None and g.status == "ok":
                ca = cycle_angles(g.step)
                curves.append((f"{v:g}", ca["pct"], ca["knee_deg"]))
        fams.append((f"{panel} ({param})", curves))
    fig5 = plot_knee_families(fams, out / "fig5_knee_families.png") if fams else None
    return {"nominal": nominal, "crouch22": crouch22, "sticks": sticks, "fig5": fig5}


def _report(studies: dict[str, Study], names: list[str], results: dict[str, dict[str, Any]],
            figures: dict[str, list[Path]], timings: dict[str, float], gaits: dict[str, Any],
            walks: tuple[dict[str, Study], dict[str, dict], dict[str, float]], out: Path, *, engine: str,
            workers: int, wall: float, limps: dict[tuple, list[str]] | None = None) -> list[str]:
    """The report's Markdown lines, section by section; ``walks``: the walk studies, their results
    and wall times."""
    from mjgait.studies.report.beyond import beyond_section
    from mjgait.studies.report.classic import classic_section
    from mjgait.studies.report.edges import edges_section
    from mjgait.studies.report.whatif import whatif_lines  # the joint-torque what-ifs (none ran: no lines)

    L: list[str] = [f"# mjgait: reproduction of the paper's studies ({engine} engine)", ""]
    L += [f"Total wall time: {wall:.1f} s on {os.cpu_count()} cores, {workers} worker processes.", ""]
    L += _nominal_lines(gaits["nominal"], gaits["crouch22"], gaits["sticks"])
    L += _edge_lines(names, results)
    L += edges_section(names, studies, results, engine=engine, limps=limps)
    L += classic_section(names, studies, results, engine=engine)
    for n in names:
        L += _study_lines(n, studies[n], results[n], figures.get(n, []), timings, out)
    if gaits["fig5"] is not None:
        L += ["## Fig 5: knee angle over the gait cycle", "", f"![fig5]({gaits['fig5'].name})", ""]
    L += beyond_section(*walks[:2], out, walks[2])
    L += whatif_lines({n: results[n]["rows"] for n in names if studies[n].kind != "swing"})
    L += ["## Wall times", "", "| part | s |", "|---|---|"]
    L += [f"| {k} | {v:.1f} |" for k, v in timings.items()] + [f"| total | {wall:.1f} |", ""]
    return L


def _nominal_lines(nominal: Any, crouch22: Any, sticks: list[Path]) -> list[str]:
    """Our nominal and 22.5 deg gaits beside the paper's published nominal gait."""
    L = ["## Nominal and 22.5° crouch gaits", "",
         "| measure | ours, crouch 0° | paper, crouch 0° (published) | ours, crouch 22.5° |",
         "|---|---|---|---|"]
    fn, fc = _flat(nominal), _flat(crouch22)
    keys = list(PAPER_NOMINAL) + [k for k in ("peak_knee_flexion_deg", "peak_knee_flexion_pct",
                                              "energy_J.pushoff_swing_leg") if k not in PAPER_NOMINAL]
    for k in keys:
        pv, unit = PAPER_NOMINAL.get(k, (None, ""))
        L.append(f"| `{k}` {unit} | {_fmt(fn.get(k))} | {_fmt(pv)} | {_fmt(fc.get(k))} |")
    fl_n = _fmt(max(nominal.floquet_abs, default=math.nan))
    fl_c = _fmt(max(crouch22.floquet_abs, default=math.nan))
    L += [f"| stable (max abs Floquet) | {nominal.stable} ({fl_n}) | stable | {crouch22.stable} ({fl_c}) |",
          ""]
    return L + [f"![{p.stem}]({p.name})" for p in sticks] + [""]


def _edge_lines(names: list[str], results: dict[str, dict[str, Any]]) -> list[str]:
    L = ["## Range edges", "", "| study | branch | parameter | last stable | first failed | "
         "tolerance | why it fails |", "|---|---|---|---|---|---|---|"]
    for n in names:
        for e in results[n].get("edges", []):
            if e.get("edge") is None and n.endswith("_x_crouch"):
                continue
            L.append(f"| {n} | {e['branch']} | `{e['param']}` | {_fmt(e.get('edge'), 5)} | "
                     f"{_fmt(e.get('first_failed'), 5)} | {_fmt(e.get('edge_tol'))} | "
                     f"{(e.get('reason') or '')[:90]} |")
    return L + [""]


def _study_lines(n: str, st: Study, res: dict[str, Any], figs: list[Path], timings: dict[str, float],
                 out: Path) -> list[str]:
    """One study's section: its table (swing runs, a crouch grid's trend per row, or its points)
    and its figures."""
    L = [f"## {st.title} (`sweeps/{n}.toml`)", ""]
    if st.kind == "swing":
        L += ["| crouch (deg) | ΔKFS, experiment (deg) | ΔKFS, cyclic gait (deg) | ended by | note |",
              "|---|---|---|---|---|"]
        for r in res["swing"]["runs"]:
            L.append(f"| {r['crouch_deg']:g} | {_fmt(r['delta_kfs_deg'])} | "
                     f"{_fmt(r['cyclic_delta_kfs_deg'])} | {r['ended_by']} | {r['reason']} |")
    else:
        rows = res["rows"]
        cnt: dict[str, int] = {}
        for r in rows:
            cnt[r["status"]] = cnt.get(r["status"], 0) + 1
        L.append(f"{len(rows)} points ({', '.join(f'{k}: {v}' for k, v in sorted(cnt.items()))}), "
                 f"{timings[n]:.1f} s.")
        L.append("")
        if st.kind == "grid" and st.axis.param == "crouch_deg":
            L += _trend_lines(rows, st.rows.param)
        else:
            L += _point_lines(rows, st)
    L.append("")
    for p in figs:
        L.append(f"![{p.stem}]({p.relative_to(out) if p.is_relative_to(out) else p})")
    return L + [""]


def _trend_lines(rows: list[dict[str, Any]], row_param: str) -> list[str]:
    tr = _trend(rows, row_param)
    L = [f"ΔKFS falls with crouch along every row (non-increasing within {DKFS_TOL_DEG:g}°): "
         f"**{tr['all_monotone']}**.", "",
         f"| `{row_param}` | stable points | largest stable crouch | ΔKFS at 0° | "
         "ΔKFS at largest | slope (deg/deg) | monotone |", "|---|---|---|---|---|---|---|"]
    for o in tr["rows"]:
        L.append(f"| {o['row']:g} | {o['n']} | {o['crouch_max']:g} | {o['dkfs_at_0']:.2f} | "
                 f"{o['dkfs_at_max']:.2f} | {o['slope']:.3f} | {o['monotone']} |")
    return L


def _point_lines(rows: list[dict[str, Any]], st: Study) -> list[str]:
    """A sweep's stable points (about 8 of them), or every point of a grid over another axis than
    crouch (the what-ifs), its row first."""
    ok = sorted((r for r in rows if r["status"] == "ok" and r["role"] == "grid"),
                key=lambda r: (r[st.rows.param] if st.rows else 0.0, r[st.axis.param]))
    sel = ok[:: max(1, len(ok) // 8)] + ok[-1:] if st.rows is None else ok
    extra = ([st.rows.param] if st.rows else []) + [a for a in (st.targets.adjust if st.targets else ())]
    L = ["| " + " | ".join([f"`{st.axis.param}`", "ΔKFS (deg)", "clearance (mm)", "speed (m/s)",
                            "step length (m)", *[f"`{a}`" for a in extra]]) + " |",
         "|" + "---|" * (5 + len(extra))]
    seen = set()
    for r in sel:
        if id(r) in seen:
            continue
        seen.add(id(r))
        L.append("| " + " | ".join([f"{r[st.axis.param]:g}", f"{r['delta_kfs_deg']:.2f}",
                                    f"{r['foot_clearance_mm']:.2f}", f"{r['speed_m_s']:.4f}",
                                    f"{r['step_length_m']:.4f}", *[f"{r[a]:.4g}" for a in extra]]) + " |")
    return L
