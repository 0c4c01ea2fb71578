"""A patient's results: the terminal table, the JSON object and the one-page report (PDF or HTML).

:class:`PatientResult` bundles the fit, the interventions and the knee curves; :meth:`PatientResult.to_dict`
is the ``--json`` object (``patient``, ``fit``, ``predicted``, ``reference``, ``knee_curve``, ``target``,
``interventions``), :func:`format_text` the table, :func:`write_report` the page: the knee curves
(patient, model, upright reference), the intervention table and a bar chart of the doses; a PDF drawn by
matplotlib, or a self-contained HTML page with the figure inline as SVG (by the file's suffix).
"""

from __future__ import annotations

import html
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mjgait.gait.record import dotted
from mjgait.patient.fitting import PatientFit
from mjgait.patient.knee_curve import KneeComparison, KneeCurve, compare, model_knee_curve
from mjgait.patient.levers import InterventionSet, work_per_step

__all__ = ["PatientResult", "format_text", "write_report", "predicted_json", "REPORT_SUFFIXES"]

REPORT_SUFFIXES = (".pdf", ".html", ".htm")


def predicted_json(gait: Any) -> dict[str, Any]:
    """The measures of a gait as ``mjgait run`` reports them (measure keys, ``energy_J`` nested,
    Floquet multipliers, status), plus the work put in per step."""
    from mjgait.gait.record import gait_record
    from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS

    rec = gait_record(gait, classify=False)
    out: dict[str, Any] = {k: rec[k] for k in MEASURE_KEYS}
    out["energy_J"] = {k: rec[f"energy_J.{k}"] for k in ENERGY_KEYS}
    out["work_J_per_step"] = work_per_step(rec)
    out.update(floquet_abs=rec["floquet_abs"], periodic=rec["periodic"], stable=rec["stable"], status=rec["status"],
               reason=rec["reason"], knee_locked_by_impact=rec["knee_locked_by_impact"])
    return out


@dataclass
class PatientResult:
    """Everything ``mjgait patient`` computes: the fit, the interventions (None when the fit failed), the
    patient's knee curve (None when not given) and the model's and the upright reference's curves."""

    fit: PatientFit
    interventions: InterventionSet | None = None
    knee: KneeCurve | None = None

    @property
    def model_curve(self) -> KneeCurve | None:
        return model_knee_curve(self.fit.gait) if self.fit.gait is not None else None

    @property
    def reference_curve(self) -> KneeCurve | None:
        ref = self.interventions.reference if self.interventions is not None else None
        return model_knee_curve(ref.gait) if ref is not None and ref.gait is not None else None

    @property
    def comparison(self) -> KneeComparison | None:
        m = self.model_curve
        return compare(self.knee, m) if self.knee is not None and m is not None else None

    def to_dict(self) -> dict[str, Any]:
        """The JSON object (NaN as null)."""
        from mjgait._version import __version__
        from mjgait.gait.record import json_safe

        f = self.fit
        out: dict[str, Any] = {"patient": f.patient.to_dict(), "engine": f.engine, "fit": f.to_dict(),
                               "predicted": predicted_json(f.gait) if f.gait is not None else None,
                               "reference": None, "knee_curve": None, "target": None, "interventions": []}
        iset = self.interventions
        if iset is not None:
            t = iset.target
            out["target"] = {"measure": t.measure, "value": t.value, "unit": t.unit, "source": t.source}
            out["interventions"] = iset.to_dicts()
            ref = iset.reference
            if ref is not None:
                out["reference"] = {"how": ref.how, "reached": ref.fit.reached, "pushoff_Ns": ref.fit.pushoff_Ns,
                                    "hip_k_Nm_per_rad": ref.fit.hip_k_Nm_per_rad,
                                    "predicted": predicted_json(ref.gait) if ref.gait is not None else None}
        c = self.comparison
        if c is not None and self.knee is not None:
            k = self.knee
            out["knee_curve"] = {**c.to_dict(), "source": k.source, "column": k.column, "flipped": k.flipped,
                                 "in_degrees": k.in_degrees}
        out["mjgait_version"] = __version__
        return json_safe(out)


_PRED_ROWS = (("speed_m_s", "speed", "m/s", "{:.4f}"), ("step_length_m", "step length", "m", "{:.4f}"),
              ("step_frequency_steps_s", "step frequency", "steps/s", "{:.4f}"),
              ("peak_knee_flexion_deg", "peak swing knee flexion (PKFS)", "deg", "{:.2f}"),
              ("delta_kfs_deg", "swing knee flexion (dKFS)", "deg", "{:.2f}"),
              ("peak_knee_flexion_pct", "PKFS at", "% cycle", "{:.1f}"),
              ("foot_clearance_mm", "foot clearance (60-90 %)", "mm", "{:.2f}"),
              ("energy_J.pushoff", "push-off work", "J", "{:.3f}"),
              ("energy_J.heel_strike_loss", "heel-strike loss", "J", "{:.3f}"),
              ("energy_J.knee_strike_loss", "knee-strike loss", "J", "{:.3f}"),
              ("work_J_per_step", "work put in per step", "J", "{:.3f}"))


def _f(fmt: str, x: Any) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt.format(x)


def _stopped_by(reason: str) -> str:
    """The short form of a lever's reason: what ended it (before the explanation)."""
    end = reason.split("; ", 1)[-1]
    return end.split(": ", 1)[0]


def intervention_rows(d: dict[str, Any]) -> list[list[str]]:
    """The intervention table's rows as text (lever, dose, reached, dKFS, clearance, speed, work, stopped by)."""
    rows = []
    for r in d["interventions"]:
        rows.append([r["lever"], f"{_f('{:+.4g}', r['dose'])} {r['unit']}", "yes" if r["reached"] else "no",
                     _f("{:.2f}", r["delta_kfs_deg"]), _f("{:.2f}", r["foot_clearance_mm"]),
                     _f("{:.3f}", r["speed_m_s"]),
                     f"{_f('{:.3f}', r['work_J_per_step'])} ({_f('{:+.3f}', r['extra_work_J'])})",
                     "" if r["reached"] else _stopped_by(r["reason"] or "")])
    return rows


INTERVENTION_HEAD = ["lever", "dose", "reached", "dKFS deg", "clearance mm", "speed m/s", "work/step J (extra)",
                     "stopped by"]


def _patient_line(d: dict[str, Any]) -> str:
    p = d["patient"]
    return (f"patient: crouch {p['crouch_deg']:g} deg, speed {p['speed_m_s']:g} m/s, step length "
            f"{p['step_length_m']:g} m, height {p['height_m']:.3g} m, mass {p['mass_kg']:.3g} kg "
            f"(Froude number {p['froude']:.3g})")


def _fit_line(d: dict[str, Any]) -> str:
    f = d["fit"]
    r = f["residual"]
    state = "fitted" if f["reached"] else "NOT fitted (nearest stable gait)"
    return (f"fit ({d['engine']}): {state}: push-off {_f('{:.5g}', f['pushoff_Ns'])} N s, hip spring "
            f"{_f('{:.5g}', f['hip_k_Nm_per_rad'])} N m/rad; residual (relative): speed "
            f"{_f('{:.2g}', r.get('speed_m_s'))}, step length {_f('{:.2g}', r.get('step_length_m'))}; "
            f"{f['evaluations']} gait solves, {_f('{:.1f}', f['solve_time_s'])} s")


def format_text(result: PatientResult) -> str:
    """The terminal table: patient, fit, predicted gait (and the upright reference), knee curve,
    interventions."""
    d = result.to_dict()
    lines = [_patient_line(d), _fit_line(d)]
    if not d["fit"]["reached"]:
        lines.append(f"  {d['fit']['reason']}")
    ref = (d.get("reference") or {}).get("predicted")
    head = f"{'predicted gait':<34}{'unit':<9}{'patient':>12}" + (f"{'upright ref':>13}" if ref else "")
    lines += ["", head, "-" * len(head)]
    for key, label, unit, fmt in _PRED_ROWS:
        row = f"{label:<34}{unit:<9}{_f(fmt, dotted(d['predicted'], key)):>12}"
        if ref:
            row += f"{_f(fmt, dotted(ref, key)):>13}"
        lines.append(row)
    if d.get("reference"):
        r = d["reference"]
        lines.append(f"upright reference: {r['how']} (push-off {_f('{:.5g}', r['pushoff_Ns'])} N s, hip spring "
                     f"{_f('{:.5g}', r['hip_k_Nm_per_rad'])} N m/rad)")
    k = d.get("knee_curve")
    if k:
        lines += ["", f"knee curve {os.path.basename(k['source'])} ({k['column']}"
                      f"{', flexion-negative: negated' if k['flipped'] else ''}"
                      f"{'' if k['in_degrees'] else ', radians'}): RMS over swing {k['rms_swing_deg']:.3f} deg, "
                      f"peak patient - model {k['peak_diff_deg']:+.2f} deg, peak timing "
                      f"{k['peak_timing_diff_pct']:+.1f} % cycle"]
    if d["target"]:
        t = d["target"]
        name = {"delta_kfs_deg": "dKFS", "foot_clearance_mm": "foot clearance"}.get(t["measure"], t["measure"])
        src = f" ({t['source']})" if t["source"] else ""
        lines += ["", f"interventions, each lever alone: target {name} {t['value']:.4g} {t['unit']}{src}"]
        rows = [INTERVENTION_HEAD] + intervention_rows(d)
        widths = [max(len(r[i]) for r in rows) for i in range(len(INTERVENTION_HEAD) - 1)]
        for j, r in enumerate(rows):
            lines.append("  ".join(c.ljust(w) for c, w in zip(r[:-1], widths, strict=False)) + "  " + r[-1])
            if j == 0:
                lines.append("-" * len(lines[-1]))
    return "\n".join(lines)


def _wrap(text: str, width: int = 150) -> str:
    import textwrap

    return "\n".join(textwrap.fill(line, width) for line in text.splitlines())


def _figure(result: PatientResult, d: dict[str, Any], *, with_table: bool):
    """The report's figure: knee curves and dose bars; for the PDF also the title, the fit, the table and
    the notes on the levers that fall short, on one A4 page."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.27, 11.69) if with_table else (8.27, 7.0), dpi=100, layout="constrained")
    heights = [0.7, 2.4, 1.5, 1.1, 1.2] if with_table else [2.4, 1.5]
    gs = fig.add_gridspec(len(heights), 1, height_ratios=heights)
    row = 0
    if with_table:
        ax = fig.add_subplot(gs[0])
        ax.axis("off")
        ax.text(0.0, 1.0, "mjgait patient: fit and treatment comparison", fontsize=13, weight="bold", va="top")
        ax.text(0.0, 0.55, _wrap(_patient_line(d) + "\n" + _fit_line(d)), fontsize=7, va="top")
        row = 1
    ax = fig.add_subplot(gs[row])
    for curve, label, style in ((result.knee, "patient", dict(color="k", lw=2.0)),
                                (result.model_curve, "model (fitted)", dict(color="tab:red", lw=1.6)),
                                (result.reference_curve, "upright reference", dict(color="tab:blue", lw=1.2, ls="--"))):
        if curve is not None:
            ax.plot(curve.pct, curve.knee_deg, label=label, **style)
    ax.axvspan(50, 100, color="0.93", zorder=0)
    ax.set_xlim(0, 100)
    ax.set_xlabel("gait cycle (%; 0 initial contact, 50 toe-off)")
    ax.set_ylabel("knee flexion (deg)")
    ax.set_title("knee flexion over the cycle (swing shaded)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax = fig.add_subplot(gs[row + 1])
    rows = d["interventions"]
    if rows:
        names = [r["lever"] for r in rows][::-1]
        doses = [r["dose"] or 0.0 for r in rows][::-1]
        colors = ["tab:green" if r["reached"] else "tab:gray" for r in rows][::-1]
        ax.barh(names, doses, color=colors)
        for i, r in enumerate(rows[::-1]):
            ax.annotate(f" {_f('{:.4g}', r['dose'])} {r['unit']}{'' if r['reached'] else ' (not reached)'}",
                        (doses[i], i), va="center", fontsize=8)
        ax.axvline(0, color="k", lw=0.6)
        ax.set_xlabel("dose (each lever in its own unit; green: reached, grey: the closest stable gait)")
        ax.tick_params(axis="y", labelsize=8)
        ax.margins(x=0.45)
    else:
        ax.axis("off")
        ax.text(0.5, 0.5, "no interventions (no fitted gait)", ha="center", va="center")
    ax.set_title("doses, " + _target_line(d), fontsize=9)
    if with_table:
        ax = fig.add_subplot(gs[row + 2])
        ax.axis("off")
        if rows:
            widths = [0.2, 0.14, 0.07, 0.09, 0.11, 0.09, 0.16, 0.14]
            tab = ax.table(cellText=intervention_rows(d), colLabels=INTERVENTION_HEAD, colWidths=widths,
                           loc="upper center", cellLoc="left")
            tab.auto_set_font_size(False)
            tab.set_fontsize(6)
            tab.scale(1.0, 1.25)
        ax = fig.add_subplot(gs[row + 3])
        ax.axis("off")
        notes = [f"{r['lever']}: {r['reason']}" for r in rows if not r["reached"]]
        if d.get("reference"):
            notes.insert(0, f"upright reference: {d['reference']['how']}")
        ax.text(0.0, 1.0, _wrap("\n".join(notes), 150), fontsize=6, va="top")
    return fig


def _target_line(d: dict[str, Any]) -> str:
    t = d.get("target")
    if not t:
        return ""
    return f"target: {t['measure']} = {t['value']:.4g} {t['unit']}" + (f" ({t['source']})" if t["source"] else "")


def _html(result: PatientResult, d: dict[str, Any]) -> str:
    fig = _figure(result, d, with_table=False)
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    svg = buf.getvalue()
    svg = svg[svg.index("<svg"):]
    e = html.escape
    rows = intervention_rows(d)
    table = "<tr>" + "".join(f"<th>{e(h)}</th>" for h in INTERVENTION_HEAD) + "</tr>\n" + "\n".join(
        "<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows)
    notes = "".join(f"<li><b>{e(r['lever'])}</b>: {e(r['reason'])}</li>"
                    for r in d["interventions"] if not r["reached"])
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>mjgait patient</title>\n"
            "<style>body{font-family:sans-serif;max-width:60em;margin:1em auto;font-size:14px}"
            "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;text-align:left}"
            "svg{max-width:100%;height:auto}</style></head><body>\n"
            "<h1>mjgait patient: fit and treatment comparison</h1>\n"
            f"<p>{e(_patient_line(d))}<br>{e(_fit_line(d))}</p>\n"
            f"{svg}\n<h2>Interventions</h2>\n<p>{e(_target_line(d))}</p>\n<table>\n{table}\n</table>\n"
            f"<ul>{notes}</ul>\n<p>mjgait {e(str(d['mjgait_version']))}</p>\n</body></html>\n")


def write_report(path: str | os.PathLike, result: PatientResult) -> Path:
    """The one-page report at ``path``: PDF (``.pdf``) or self-contained HTML (``.html``/``.htm``)."""
    from mjgait.infra.outputs import save_figure, write_text

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in REPORT_SUFFIXES:
        raise ValueError(f"report file must end in {', '.join(REPORT_SUFFIXES)}, got {path.name!r}")
    d = result.to_dict()
    if suffix == ".pdf":
        save_figure(_figure(result, d, with_table=True), path)
    else:
        write_text(path, _html(result, d))
    return path
