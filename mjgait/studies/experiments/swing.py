"""The swing-leg experiments of the paper's discussion (non-cyclic simulations).

Both start from the *swing-start* state of a periodic gait: the state just after
heel strike (the Poincare section, :func:`mjgait.walker.section.section_to_full`),
when the trailing leg, just pushed off, begins to swing with its knee at the
crouch angle. Both are the analytic engine's step, ended at the knee strike
(``until="knee_strike"``, see :meth:`mjgait.engines.analytic.engine.AnalyticEngine.step`):

(i) ``hip = "gait"``, ``gravity = false``: single support of the whole walker
    (stance leg rolling on its arc, then pivoting on its toe; swing knee free)
    with gravity removed from the three swing-leg bodies only (``gravity_scale``),
    from the cyclic positions and velocities.
(ii) ``hip = "fixed"``, ``initial_velocity = "zero"``: the swing leg alone as a
    double pendulum about a fixed hip (``hip_held``: the hip and the stance leg held
    still), in gravity, from the cyclic positions at rest. Its equations are the
    swing-leg block of the walker's reduced mass matrix and force vector, so no second
    copy of the equations of motion exists.

The simulation stops at knee strike (the swing knee extends back to the crouch
angle), at the time limit, or at a fall / stance-foot lift. Reported: peak swing
knee flexion (deg), ΔKFS = peak - crouch (deg), its time (s), and the traces.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjgait.studies.machinery.files import Study, StudyError
from mjgait.walker.params import WalkerParams

__all__ = ["SwingRun", "swing_from_gait", "run_swing_study", "plot_swing_runs"]

# body order of the analytic model arrays: upper body, stance thigh, shank, foot, swing thigh, shank, foot
_SWING_BODIES = (4, 5, 6)


@dataclass
class SwingRun:
    """One swing-leg simulation. Angles in deg, times in s."""

    crouch_deg: float
    status: str
    reason: str
    t: np.ndarray
    knee_deg: np.ndarray
    thigh_deg: np.ndarray
    shank_deg: np.ndarray
    peak_knee_flexion_deg: float
    delta_kfs_deg: float
    t_peak_s: float
    t_end_s: float
    ended_by: str
    cyclic_delta_kfs_deg: float = math.nan
    meta: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in (
            ("crouch_deg", self.crouch_deg), ("status", self.status), ("reason", self.reason),
            ("peak_knee_flexion_deg", self.peak_knee_flexion_deg), ("delta_kfs_deg", self.delta_kfs_deg),
            ("t_peak_s", self.t_peak_s), ("t_end_s", self.t_end_s), ("ended_by", self.ended_by),
            ("cyclic_delta_kfs_deg", self.cyclic_delta_kfs_deg))}


def _result(p: WalkerParams, t: np.ndarray, Y: np.ndarray, status: str, reason: str, ended_by: str,
            cyc: float) -> SwingRun:
    th, sh = np.degrees(Y[:, 4]), np.degrees(Y[:, 5])
    knee = th - sh
    i = int(np.argmax(knee)) if knee.size else 0
    pk = float(knee[i]) if knee.size else math.nan
    return SwingRun(p.crouch_deg, status, reason, t, knee, th, sh, pk, pk - p.crouch_deg,
                    float(t[i]) if t.size else math.nan, float(t[-1]) if t.size else 0.0, ended_by, cyc)


#: the engine's failure status -> the experiment's name for it (the guard's)
_FAILED = {"stance_foot_lift": "stance_lift", "fall": "fall"}


def _run(p: WalkerParams, fixed_point: np.ndarray, Q0: np.ndarray, Qd0: np.ndarray, *, gravity: bool, held: bool,
         duration_s: float, rtol: float, record_dt_s: float, cyc: float) -> SwingRun:
    """One experiment: the analytic engine's single support until the knee strike
    (``until="knee_strike"``), the swing leg's gravity scaled by 0 or 1, the hip moving or held.

    The trace: every integration step of at most ``record_dt_s`` with the hip moving (the
    event states included), the samples at k * ``record_dt_s`` with the hip held (the knee
    strike's state left out, so that ``t_end_s`` is the last sample)."""
    from mjgait.engines.analytic.engine import AnalyticEngine, StepOptions

    g_scale = np.ones(7)
    if not gravity:
        g_scale[list(_SWING_BODIES)] = 0.0
    eng = AnalyticEngine(StepOptions(rtol=rtol, atol=rtol * 1e-2, t_max_s=duration_s, max_step_s=record_dt_s,
                                     record_dt_s=record_dt_s if held else 0.0))
    r = eng.step(fixed_point, p, start=(Q0, Qd0), gravity_scale=g_scale, hip_held=held, until="knee_strike")
    ended = r.extra["ended_by"]
    t, Y = r.t, np.concatenate([r.q, r.qd], axis=1)
    if held and ended == "knee_strike" and t.size > 1:
        t, Y = t[:-1], Y[:-1]
    status, reason = "ok", ""
    if ended == "knee_locked":
        reason = "knee stays at its extension limit"
    elif r.status != "ok":
        status = _FAILED.get(str(r.status), str(r.status))
        reason = f"{status} at t = {r.extra['t_end_s']:.3f} s" if status in _FAILED.values() else r.reason
        ended = status if status in _FAILED.values() else "error"
    return _result(p, t, Y, status, reason, ended, cyc)


def swing_from_gait(gait: Any, *, gravity: bool, hip: str, initial_velocity: str,
                    duration_s: float | None = None, rtol: float = 1e-10, record_dt_s: float = 1e-3) -> SwingRun:
    """Run one swing experiment from ``gait``'s swing-start state (a PeriodicGait, analytic engine).

    ``duration_s`` defaults to the gait's step time (s).
    """
    from mjgait.walker.section import section_to_full

    p = gait.params
    Q0, Qd0, _ = section_to_full(np.asarray(gait.fixed_point, dtype=float), p)
    if initial_velocity == "zero":
        Qd0 = np.zeros_like(Qd0)
    dur = float(duration_s) if duration_s else float(gait.step.step_time_s)
    cyc = float(gait.measures.get("delta_kfs_deg", math.nan))
    run = _run(p, np.asarray(gait.fixed_point, dtype=float), Q0, Qd0, gravity=gravity, held=hip == "fixed",
               duration_s=dur, rtol=rtol, record_dt_s=record_dt_s, cyc=cyc)
    run.meta = {"gravity_on_swing_leg": gravity, "hip": hip, "initial_velocity": initial_velocity,
                "duration_s": dur}
    return run


def plot_swing_runs(runs: list[SwingRun], out_path: str | Path, *, title: str = "") -> Path:
    """Knee flexion (deg) against time (s), one curve per crouch angle."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 3.6), dpi=110, layout="constrained")
    a = fig.subplots()
    n = max(1, len(runs) - 1)
    for i, r in enumerate(runs):
        a.plot(r.t, r.knee_deg, color=(0.15 + 0.7 * i / n, 0.2, 0.8 - 0.6 * i / n),
               label=f"crouch {r.crouch_deg:g}°: ΔKFS {r.delta_kfs_deg:.1f}°")
    a.set_xlabel("time from swing start (s)")
    a.set_ylabel("swing knee flexion (deg)")
    a.legend(fontsize=7)
    if title:
        a.set_title(title, fontsize=9)
    out = Path(out_path)
    fig.savefig(out)
    return out


def run_swing_study(study: Study, *, engine: str = "analytic", out_dir: str | Path | None = None,
                    gaits: dict[float, Any] | None = None) -> dict[str, Any]:
    """Run a ``kind = "swing"`` study: solve each cyclic gait, then the swing experiment from it.

    ``gaits`` may supply already-solved periodic gaits by crouch angle (deg). The
    swing experiments always use the analytic model functions; ``engine`` is
    recorded only (the cyclic states come from the analytic engine). Writes
    ``results.json`` and a figure into ``out_dir``; returns the summary.
    """
    if study.kind != "swing" or study.swing is None:
        raise StudyError(f"{study.source}: not a swing study")
    from mjgait.gait.continuation import find_gait

    sp = study.swing
    out = Path(out_dir) if out_dir is not None else Path("sweep_out") / study.name
    out.mkdir(parents=True, exist_ok=True)
    runs: list[SwingRun] = []
    gaits = dict(gaits or {})
    prev = None
    for c in sorted(sp.crouch_deg):
        p = WalkerParams(**{**study.base, "crouch_deg": c})
        g = gaits.get(c)
        if g is None:
            g = find_gait(p, engine="analytic", guess=None if prev is None else prev.fixed_point,
                          guess_params=None if prev is None else prev.params)
        if g.fixed_point is None or g.status != "ok":
            e = np.zeros(0)
            runs.append(SwingRun(c, "no_gait", f"no stable periodic gait: {g.reason}", e, e, e, e,
                                 math.nan, math.nan, math.nan, 0.0, "none"))
            continue
        prev = g
        runs.append(swing_from_gait(g, gravity=sp.gravity, hip=sp.hip, initial_velocity=sp.initial_velocity,
                                    duration_s=sp.duration_s))
    fig = plot_swing_runs(runs, out / f"{study.name}.png", title=study.title)
    summary = {"study": study.to_dict(), "engine": "analytic", "runs": [r.summary() for r in runs],
               "figure": str(fig), "out_dir": str(out)}
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n")
    tmp.replace(out / "results.json")
    return summary
