"""Walk studies (issue 13, "Beyond the paper"): trips against crouch, the largest floor step
survived, by bisection. Coarse default resolutions, so each runs in minutes on 2 cores.

    python -m mjgait.studies.walks trip_crouch [--out DIR] [--crouch-step DEG]
    python -m mjgait.studies.walks stepdown_crouch [--out DIR] [--engine analytic|mujoco|both]

* ``trip_crouch`` (MuJoCo, floor contact): for push-off 24, 40, 70 N s and crouch
  0-28° (default every 4°), the steps completed out of 20 and the swing-floor contacts;
  the trip onset per push-off is the first crouch whose walk ends early.
* ``gsn_crouch`` (both engines): the gait sensitivity norm (Hobbelen and Wisse) for a
  floor-height step, beside the largest |Floquet multiplier|, crouch 0-28° every 4°.
* ``stepdown_crouch`` (both engines): the largest step down and the largest step up
  (mm) survived for 20 steps, by bisection to 0.5 mm within 0-40 mm, at the given
  crouch angles (default 0, 10, 22.5°).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Sequence

from mjgait.params import WalkerParams

__all__ = ["trip_row", "trip_crouch", "largest_floor_step", "stepdown_crouch", "gait_sensitivity_norm",
           "gsn_crouch", "main"]

TRIP_PUSHOFFS_NS = (24.0, 40.0, 70.0)
STEPDOWN_CROUCH_DEG = (0.0, 10.0, 22.5)


def trip_row(crouch_deg: float, pushoff_Ns: float, steps: int = 20) -> dict:
    """One point of ``trip_crouch``: the MuJoCo walk with floor contact."""
    from mjgait.gait.shooting import find_gait
    from mjgait.gait.walk import walk

    p = WalkerParams(crouch_deg=crouch_deg, pushoff_Ns=pushoff_Ns)
    g = find_gait(p, engine="mujoco")
    row = {"crouch_deg": crouch_deg, "pushoff_Ns": pushoff_Ns, "periodic": bool(g.periodic),
           "clearance_mm": g.measures.get("foot_clearance_mm", math.nan) if g.periodic else math.nan}
    if not g.periodic:
        return {**row, "steps_completed": None, "tripped": None, "n_contacts": None, "reason": g.reason}
    w = walk(p, engine="mujoco", steps=steps, gait=g, floor_contact=True)
    return {**row, "steps_completed": w.steps_completed, "tripped": w.fell, "n_contacts": len(w.contacts),
            "contact_impulse_Ns": sum(c["impulse_Ns"] for c in w.contacts), "reason": w.reason}


def trip_crouch(crouch_step_deg: float = 4.0, pushoffs=TRIP_PUSHOFFS_NS, max_crouch_deg: float = 28.0) -> dict:
    """All rows and the trip onset (first crouch whose walk ends early) per push-off."""
    n = int(round(max_crouch_deg / crouch_step_deg))
    rows, onset = [], {}
    for P in pushoffs:
        onset[P] = None
        for i in range(n + 1):
            r = trip_row(i * crouch_step_deg, P)
            rows.append(r)
            if r["tripped"] and onset[P] is None:
                onset[P] = r["crouch_deg"]
    return {"rows": rows, "trip_onset_crouch_deg": {str(k): v for k, v in onset.items()}}


def _survives(p: WalkerParams, engine: str, gait, h_m: float, steps: int) -> bool:
    from mjgait.gait.walk import walk

    return not walk(p, engine=engine, steps=steps, gait=gait, floor_step_m=h_m).fell


def largest_floor_step(p: WalkerParams, engine: str, *, down: bool = True, gait=None, steps: int = 20,
                       tol_m: float = 5e-4, max_m: float = 0.04) -> float:
    """The largest floor step (m; down, or up) survived for ``steps`` steps, by bisection
    to ``tol_m`` within [0, max_m] (max_m when even that is survived; NaN without a gait)."""
    from mjgait.gait.shooting import find_gait

    g = gait if gait is not None else find_gait(p, engine=engine)
    if not g.periodic:
        return math.nan
    sign = 1.0 if down else -1.0
    if _survives(p, engine, g, sign * max_m, steps):
        return max_m
    lo, hi = 0.0, max_m
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        if _survives(p, engine, g, sign * mid, steps):
            lo = mid
        else:
            hi = mid
    return lo


def stepdown_crouch(crouches=STEPDOWN_CROUCH_DEG, engines=("analytic", "mujoco")) -> dict:
    from mjgait.gait.shooting import find_gait

    rows = []
    for c in crouches:
        p = WalkerParams(crouch_deg=c)
        for e in engines:
            g = find_gait(p, engine=e)
            rows.append({"crouch_deg": c, "engine": e,
                         "step_down_mm": 1e3 * largest_floor_step(p, e, down=True, gait=g),
                         "step_up_mm": 1e3 * largest_floor_step(p, e, down=False, gait=g)})
    return {"rows": rows}


def gait_sensitivity_norm(gait, engine: str, *, h_m: float = 5e-4, eps: float = 1e-6,
                          max_steps: int = 500) -> dict:
    """The gait sensitivity norm of Hobbelen and Wisse for a unit floor-height step (1 m down).

    Indicators: step time (s) and step length (m) of each step. Linearised: the step onto
    the new floor and the one after it (whose trailing foot starts off the new floor) by
    central differences of the walk over ±``h_m``; every later step by the Floquet Jacobian
    ``A`` of the gait (``gait.jacobian``) and the indicators' sensitivity ``C`` (2, 3) to the
    section state (central differences, ``eps``):
    ``x_2 = dx_2/dh``, ``x_{k+1} = A x_k``, ``g_k = C x_k``; GSN = sqrt(Σ_k |g_k|²).
    Returns ``gsn`` (s/m and m/m together, unscaled as in the paper), ``gsn_direct`` (the
    first two steps alone) and ``floquet_max``.
    """
    import numpy as np

    from mjgait.engines.registry import resolve_engine
    from mjgait.gait.walk import walk

    eng = resolve_engine(engine)
    p = gait.params
    v0 = np.asarray(gait.fixed_point, dtype=float)

    def ind(r) -> np.ndarray:
        return np.array([r.step_time_s, r.step_length_m])

    C = np.zeros((2, 3))
    for j in range(3):
        dv = np.zeros(3)
        dv[j] = eps
        C[:, j] = (ind(eng.step(v0 + dv, p, record=False)) - ind(eng.step(v0 - dv, p, record=False))) / (2 * eps)
    ws = [walk(p, engine=engine, steps=2, gait=gait, floor_step_m=s * h_m) for s in (1.0, -1.0)]
    if any(w.fell for w in ws):
        return {"gsn": math.nan, "gsn_direct": math.nan, "floquet_max": math.nan}
    g0 = (ind(ws[0].steps[0]) - ind(ws[1].steps[0])) / (2 * h_m)
    g1 = (ind(ws[0].steps[1]) - ind(ws[1].steps[1])) / (2 * h_m)
    x = (ws[0].steps[1].v_end - ws[1].steps[1].v_end) / (2 * h_m)
    A = np.asarray(gait.jacobian, dtype=float)
    direct = float(g0 @ g0 + g1 @ g1)
    total = direct
    for _ in range(max_steps):
        g = C @ x
        total += float(g @ g)
        x = A @ x
        if float(np.linalg.norm(x)) < 1e-12:
            break
    return {"gsn": math.sqrt(total), "gsn_direct": math.sqrt(direct),
            "floquet_max": float(np.max(np.abs(np.linalg.eigvals(A))))}


def gsn_crouch(crouches=tuple(range(0, 29, 4)), engines=("analytic", "mujoco")) -> dict:
    from mjgait.gait.shooting import find_gait

    rows = []
    for c in crouches:
        p = WalkerParams(crouch_deg=float(c))
        for e in engines:
            g = find_gait(p, engine=e)
            r = gait_sensitivity_norm(g, e) if g.periodic and g.jacobian is not None else {}
            rows.append({"crouch_deg": float(c), "engine": e, "stable": bool(g.stable), **r})
    return {"rows": rows}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjgait.studies.walks", description=__doc__.split("\n")[0])
    ap.add_argument("study", choices=("trip_crouch", "stepdown_crouch", "gsn_crouch"))
    ap.add_argument("--out", default=None, help="folder for <study>.json (default: print only)")
    ap.add_argument("--crouch-step", type=float, default=4.0, help="trip_crouch: crouch spacing, deg (default 4)")
    ap.add_argument("--crouch", type=float, nargs="*", default=None, help="stepdown_crouch: crouch angles, deg")
    ap.add_argument("--engine", choices=("analytic", "mujoco", "both"), default="both")
    a = ap.parse_args(argv)
    if a.study == "trip_crouch":
        res = trip_crouch(a.crouch_step)
    elif a.study == "gsn_crouch":
        res = gsn_crouch(tuple(a.crouch) if a.crouch else tuple(range(0, 29, 4)),
                         ("analytic", "mujoco") if a.engine == "both" else (a.engine,))
    else:
        engines = ("analytic", "mujoco") if a.engine == "both" else (a.engine,)
        res = stepdown_crouch(tuple(a.crouch) if a.crouch else STEPDOWN_CROUCH_DEG, engines)
    text = json.dumps(res, indent=2, default=lambda x: None)
    print(text)
    if a.out:
        Path(a.out).mkdir(parents=True, exist_ok=True)
        (Path(a.out) / f"{a.study}.json").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
