"""The paper report's section on the treatment what-ifs (joint torques, toe-off knee velocity).

:func:`whatif_lines` summarises the studies ``knee_torque_needed`` (and ``_clearance``; each also with the
unilateral knee stop, ``_unilateral``),
``knee_velocity_toe_off``, ``rectus_femoris``, ``crouch_constant_speed`` with its variants and
``child_crouch`` against ``crouch`` from
their records (as :mod:`mjgait.cli.paper` holds them: a list of flat rows per study).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["whatif_lines", "CONSTANT_SPEED"]

#: the constant-speed study and its variants, with what each adjusts
CONSTANT_SPEED = (("crouch_constant_speed", "push-off and hip stiffness (speed and step length held)"),
                  ("crouch_constant_speed_pushoff_only", "push-off alone (speed held)"),
                  ("crouch_constant_speed_stiffness_only", "hip stiffness alone (speed held)"))


def _ok(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok" and r.get("role", "grid") == "grid"]


def _f(x: Any, fmt: str = ".3g") -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "–"
    return "–" if not math.isfinite(v) else format(v, fmt)


def _pulse_table(kd: list[dict[str, Any]] | None, kc: list[dict[str, Any]] | None, title: str,
                 rule: str) -> list[str]:
    """The knee pulse table of one knee stop rule (``title``, ``rule``: what the heading and the text add)."""
    if kd is None and kc is None:
        return []
    by: dict[float, dict[str, Any]] = {}
    for key, rows in (("d", kd or []), ("c", kc or [])):
        for r in rows:
            if r.get("role", "grid") == "grid":
                by.setdefault(float(r["crouch_deg"]), {})[key] = r
    L = [f"## Treatment what-ifs: knee flexion pulse needed{title}", "",
         "Half-sine knee flexion pulse over 0-30 % of the reference swing time (0.97 s), the amplitude "
         "solved so that ΔKFS, or the foot clearance, equals the upright gait's; work = the pulse's "
         f"work per step. '–': no stable gait reaches the target there.{rule}", "",
         "| crouch (deg) | pulse for ΔKFS (N m) | its work (J) | pulse for clearance (N m) | its work (J) |",
         "|---|---|---|---|---|"]
    for c in sorted(by):
        cells = []
        for key in ("d", "c"):
            r = by[c].get(key)
            good = r is not None and r.get("status") == "ok"
            cells += [_f(r["knee_pulse_Nm"]) if good else "–",
                      _f(r["energy_J.knee_torque_work"]) if good else "–"]
        L.append(f"| {c:g} | " + " | ".join(cells) + " |")
    L.append("")
    return L


def whatif_lines(rows_of: dict[str, list[dict[str, Any]]]) -> list[str]:
    """Markdown lines (empty when none of the what-if studies ran)."""
    L: list[str] = []
    for suffix, title, rule in (("", "", ""), ("_unilateral", " (unilateral knee stop)",
                                              " The swing knee's stop releases the knee when holding it would "
                                              "need a pull (`knee_stop = \"unilateral\"`).")):
        L += _pulse_table(rows_of.get(f"knee_torque_needed{suffix}"),
                          rows_of.get(f"knee_torque_needed_clearance{suffix}"), title, rule)
    runs = [(n, what, rows_of[n]) for n, what in CONSTANT_SPEED if n in rows_of]
    if runs:
        L += ["## Treatment what-ifs: crouch at constant speed", "",
              "| study | adjusts | crouch covered (deg) | crouch with negative hip stiffness (deg) |",
              "|---|---|---|---|"]
        for n, what, rows in runs:
            ok = _ok(rows)
            cr = [float(r["crouch_deg"]) for r in ok]
            neg = [float(r["crouch_deg"]) for r in ok if float(r.get("swing_hip_k_Nm_per_rad", 0.0) or 0.0) < 0.0]
            span = f"{min(cr):g}-{max(cr):g}" if cr else "–"
            nspan = f"{min(neg):g}-{max(neg):g}" if neg else "none"
            L.append(f"| `{n}` | {what} | {span} | {nspan} |")
        L.append("")
    child, adult = rows_of.get("child_crouch"), rows_of.get("crouch")
    if child is not None and adult is not None:
        ad = {float(r["crouch_deg"]): r for r in _ok(adult)}
        L += ["## Body size: an 8-year-old (1.28 m, 26 kg) against the adult, in Froude terms", "",
              "| crouch (deg) | ΔKFS adult / child (deg) | v/sqrt(gL) adult / child | step/L adult / child |",
              "|---|---|---|---|"]
        for r in sorted(_ok(child), key=lambda r: float(r["crouch_deg"])):
            a = ad.get(float(r["crouch_deg"]))
            if a is None:
                continue
            L.append(f"| {float(r['crouch_deg']):g} | {_f(a['delta_kfs_deg'], '.3f')} / {_f(r['delta_kfs_deg'], '.3f')}"
                     f" | {_f(a['speed_froude'], '.4f')} / {_f(r['speed_froude'], '.4f')}"
                     f" | {_f(a['step_length_per_leg'], '.4f')} / {_f(r['step_length_per_leg'], '.4f')} |")
        L.append("")
    return L
