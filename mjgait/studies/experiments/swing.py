"""The swing-leg experiments of the paper's discussion (non-cyclic simulations).

Both start from the *swing-start* state of a periodic gait: the state just after
heel strike (the Poincare section, :func:`mjgait.analytic.geometry.section_to_full`),
when the trailing leg, just pushed off, begins to swing with its knee at the
crouch angle.

(i) ``hip = "gait"``, ``gravity = false``: single support of the whole walker
    (stance leg rolling on its arc, then pivoting on its toe; swing knee free)
    with gravity removed from the three swing-leg bodies only, from the cyclic
    positions and velocities. Uses the analytic engine's compiled single-support
    dynamics (``phase_rhs`` through ``integrate_phase``) with a per-body gravity
    scale (``compiled_model(..., g_scale)``).
(ii) ``hip = "fixed"``, ``initial_velocity = "zero"``: the swing leg alone as a
    double pendulum about a fixed hip, in gravity, from the cyclic positions at
    rest. Its equations are the swing-leg block of the walker's reduced mass
    matrix and force vector (``mass_force``) with every other coordinate held
    still, so no second copy of the equations of motion exists.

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


def _model(p: WalkerParams, gravity: bool) -> tuple[Any, Any]:
    """The analytic model arrays of ``p`` and their compiled model, with or without gravity on
    the swing leg."""
    from mjgait.engines.analytic.dynamics import compiled_model
    from mjgait.walker.geometry import model_arrays

    m = model_arrays(p)
    g_scale = np.ones(7)
    if not gravity:
        g_scale[list(_SWING_BODIES)] = 0.0
    return m, compiled_model(m, g_scale)


def _swing_gait_hip(p: WalkerParams, Q0: np.ndarray, Qd0: np.ndarray, *, gravity: bool, duration_s: float,
                    rtol: float, record_dt_s: float, cyc: float) -> SwingRun:
    """Experiment (i): coupled single support, swing-leg gravity scaled by 0 or 1."""
    from mjgait.engines.analytic.dynamics import CONTACT_ARC, CONTACT_TOE
    from mjgait.engines.analytic.integrate import EV_NAMES, integrate_phase, phase_limits, phase_mode, phase_rhs
    from mjgait.walker.geometry import S1, point_pos

    m, model = _model(p, gravity)
    ev = {n: i for i, n in enumerate(EV_NAMES)}
    y = np.concatenate([Q0, Qd0]).astype(float)
    contact = CONTACT_ARC
    # rolling constraint offset: the arc-centre x plus R times the foot angle is constant
    K0 = float(point_pos(y[:6], *m.point("centre", 0))[0] + p.foot_radius_m * y[S1])
    y_fall = 0.5 * p.leg_length_m
    cap = int(duration_s / record_dt_s) + 400
    rec_t, rec_y = np.empty(cap), np.empty((cap, 12))
    rec_t[0], rec_y[0] = 0.0, y
    n_rec, t, h = 1, 0.0, 1e-3
    g_min = np.full(len(EV_NAMES), np.inf)
    dy, _ = phase_rhs(y, model, contact, False, K0)
    if dy[10] - dy[11] < 0.0:  # knee flexion acceleration (dy = (Qd, Qdd)) < 0: it stays locked
        return _result(p, rec_t[:1], rec_y[:1], "ok", "knee stays at its extension limit", "knee_locked", cyc)
    status, reason, ended = "ok", "", "time_limit"
    active = np.zeros(len(EV_NAMES), dtype=np.int64)
    while True:
        active[:] = 0
        active[ev["toe"]] = contact == CONTACT_ARC
        for name in ("knee_strike", "stance_lift", "fall"):
            active[ev[name]] = 1
        t, y, e, h, n_rec, ok = integrate_phase(
            y, t, duration_s, max(h, 1e-6), model, phase_mode(contact, False, K0),
            phase_limits(rtol, rtol * 1e-2, record_dt_s, y_fall, 0.0, 0.0), active, (rec_t, rec_y, g_min), n_rec)
        if not ok:
            status, reason, ended = "sim_error", f"integration step size collapsed at t = {t:.4f} s", "error"
            break
        if e < 0:
            break
        name = EV_NAMES[e]
        if name == "toe":
            contact = CONTACT_TOE
            K0 = float(point_pos(y[:6], *m.point("toe", 0))[0])
            continue
        ended = name
        if name != "knee_strike":
            status, reason = name, f"{name} at t = {t:.3f} s"
        break
    if n_rec < cap:
        rec_t[n_rec], rec_y[n_rec] = t, y
        n_rec += 1
    return _result(p, rec_t[:n_rec], rec_y[:n_rec], status, reason, ended, cyc)


def _swing_fixed_hip(p: WalkerParams, Q0: np.ndarray, Qd0: np.ndarray, *, gravity: bool, duration_s: float,
                     rtol: float, record_dt_s: float, cyc: float) -> SwingRun:
    """Experiment (ii): swing-leg double pendulum about a fixed hip (swing block of the walker's EOM)."""
    from scipy.integrate import solve_ivp

    from mjgait.engines.analytic.dynamics import mass_force

    _, model = _model(p, gravity)
    Qfix = np.asarray(Q0, dtype=float).copy()
    c = p.crouch_rad

    def f(_t: float, s: np.ndarray) -> np.ndarray:
        Q = Qfix.copy()
        Q[4:6] = s[:2]
        Qd = np.zeros(6)
        Qd[4:6] = s[2:]
        M, fr = mass_force(Q, Qd, model)  # includes the hip spring
        qdd = np.linalg.solve(M[4:6, 4:6], fr[4:6])
        return np.concatenate([s[2:], qdd])

    s0 = np.concatenate([Qfix[4:6], np.asarray(Qd0, dtype=float)[4:6]])
    d0 = f(0.0, s0)
    if d0[2] - d0[3] < 0.0 and abs(s0[2] - s0[3]) < 1e-12:
        Y = np.zeros((1, 12))
        Y[0, :6] = Qfix
        return _result(p, np.zeros(1), Y, "ok", "knee stays at its extension limit", "knee_locked", cyc)

    def knee_strike(_t: float, s: np.ndarray) -> float:
        return s[0] - s[1] - c

    knee_strike.terminal = True  # type: ignore[attr-defined]
    knee_strike.direction = -1  # type: ignore[attr-defined]
    # the knee starts exactly at its limit: step off it before watching for the strike
    t_eval = np.arange(0.0, duration_s, record_dt_s)
    sol = solve_ivp(f, (0.0, duration_s), s0, method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                    events=knee_strike, t_eval=t_eval, max_step=record_dt_s)
    t = sol.t
    Y = np.zeros((t.size, 12))
    Y[:, :6] = Qfix
    Y[:, 4:6] = sol.y[:2].T
    ended = "knee_strike" if sol.status == 1 else "time_limit"
    status = "ok" if sol.status >= 0 else "sim_error"
    return _result(p, t, Y, status, "" if status == "ok" else sol.message, ended, cyc)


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
    fn = _swing_fixed_hip if hip == "fixed" else _swing_gait_hip
    run = fn(p, Q0, Qd0, gravity=gravity, duration_s=dur, rtol=rtol, record_dt_s=record_dt_s, cyc=cyc)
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
