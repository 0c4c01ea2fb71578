"""The patient's measured knee flexion over the gait cycle, and its comparison with the model's.

Files (by the suffix):

* ``.mot`` / ``.sto``: an OpenSim Storage file (IK results): a header ending in ``endheader``, a row of
  column labels, then the table. The knee is the ``knee_angle_r`` column, else ``knee_angle_l``; in
  degrees or radians as the header's ``inDegrees`` says (missing: radians, as OpenSim reads it). The %
  cycle is a ``pct`` column when there is one (mjgait's export writes it), else the time mapped linearly
  onto 0-100 %: the file holds one gait cycle of that leg, initial contact to initial contact.
* ``.csv``: % cycle and knee flexion in degrees: a header row naming them (a column whose name holds
  ``pct``, ``percent`` or ``cycle``, and one holding ``knee``, ``knee_angle_r`` first), or two bare
  columns in that order. The % cycle must lie within 0-100.

Sign: the model's knee angle is flexion positive (as OpenSim's Rajagopal model and mjgait's export
write ``knee_angle_r``); gait2392 and its descendants write knee flexion negative. A gait cycle's knee
is flexed over nearly all of it, so the sign is told by the majority of the samples: a curve that is
negative at most samples is negated (``flipped``) and the comparison is always in flexion-positive
degrees.

The curve is resampled to 101 points (0-100 %) periodically (the cycle's end joins its start) and
compared with the model's (:func:`compare`): RMS over swing (50-100 %), the peak swing flexion's
difference (patient - model, deg) and its timing's difference (% cycle).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["KneeCurve", "KneeComparison", "read_knee_curve", "model_knee_curve", "compare", "KneeCurveError",
           "N_POINTS", "SWING_PCT", "KNEE_COLUMNS", "CURVE_SUFFIXES"]

N_POINTS = 101
#: the part of the cycle the RMS and the peak are taken over
SWING_PCT = (50.0, 100.0)
#: the knee columns of an OpenSim file, in order of preference
KNEE_COLUMNS = ("knee_angle_r", "knee_angle_l")
CURVE_SUFFIXES = (".mot", ".sto", ".csv")


class KneeCurveError(ValueError):
    """A knee curve file cannot be used (one line, naming the file)."""


@dataclass
class KneeCurve:
    """Knee flexion (deg, flexion positive) at ``pct`` (0-100 %, 101 points). ``source``: the file;
    ``column``: the column read; ``flipped``: the file's sign was flexion-negative; ``in_degrees``:
    the file was in degrees."""

    pct: np.ndarray
    knee_deg: np.ndarray
    source: str = ""
    column: str = ""
    flipped: bool = False
    in_degrees: bool = True

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "column": self.column, "flipped": self.flipped,
                "in_degrees": self.in_degrees, "pct": self.pct.tolist(), "knee_deg": self.knee_deg.tolist()}


@dataclass
class KneeComparison:
    """Patient against model: RMS over swing (deg), peak swing flexion difference (patient - model, deg),
    peak timing difference (patient - model, % cycle)."""

    rms_swing_deg: float
    peak_diff_deg: float
    peak_timing_diff_pct: float

    def to_dict(self) -> dict[str, float]:
        return {"rms_swing_deg": self.rms_swing_deg, "peak_diff_deg": self.peak_diff_deg,
                "peak_timing_diff_pct": self.peak_timing_diff_pct}


def _resample(pct: np.ndarray, y: np.ndarray, n: int = N_POINTS) -> np.ndarray:
    """``y(pct)`` at n points over 0-100 %, interpolated periodically (100 % is 0 %)."""
    order = np.argsort(pct, kind="stable")
    pct, y = pct[order], y[order]
    keep = np.concatenate([[True], np.diff(pct) > 0])
    pct, y = pct[keep], y[keep]
    xp = np.concatenate([pct - 100.0, pct, pct + 100.0])
    fp = np.concatenate([y, y, y])
    return np.interp(np.linspace(0.0, 100.0, n), xp, fp)


def _signed(name: str, knee: np.ndarray) -> tuple[np.ndarray, bool]:
    neg = int(np.count_nonzero(knee < 0.0))
    pos = int(np.count_nonzero(knee > 0.0))
    return (-knee, True) if neg > pos else (knee, False)


def _check_pct(name: str, pct: np.ndarray) -> None:
    if pct.size < 3:
        raise KneeCurveError(f"{name}: needs at least 3 samples over the cycle, got {pct.size}")
    if not np.all(np.isfinite(pct)):
        raise KneeCurveError(f"{name}: the % cycle column has a value that is not a number")
    lo, hi = float(pct.min()), float(pct.max())
    if lo < 0.0 or hi > 100.0:
        raise KneeCurveError(f"{name}: % cycle outside 0-100 (from {lo:g} to {hi:g})")
    if hi - lo <= 0.0:
        raise KneeCurveError(f"{name}: the % cycle does not advance")


def _number(name: str, text: str, row: int) -> float:
    try:
        return float(text)
    except ValueError:
        raise KneeCurveError(f"{name}: row {row}: {text!r} is not a number") from None


def _read_storage(path: Path) -> KneeCurve:
    name = path.name
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    header: dict[str, str] = {}
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None or end + 1 >= len(lines):
        raise KneeCurveError(f"{name}: not an OpenSim Storage file (no 'endheader' line followed by column labels)")
    for ln in lines[:end]:
        if "=" in ln:
            k, v = ln.split("=", 1)
            header[k.strip().lower()] = v.strip().lower()
    split = (lambda s: s.split("\t")) if "\t" in lines[end + 1] else str.split
    labels = [c.strip() for c in split(lines[end + 1])]
    col = next((c for c in KNEE_COLUMNS if c in labels), None)
    if col is None:
        shown = ", ".join(labels[:8]) + (", ..." if len(labels) > 8 else "")
        raise KneeCurveError(f"{name}: no knee column ({' or '.join(KNEE_COLUMNS)}); its columns: {shown}")
    rows = [split(ln) for ln in lines[end + 2:] if ln.strip()]
    ki = labels.index(col)
    ti = labels.index("time") if "time" in labels else 0
    pi = labels.index("pct") if "pct" in labels else None
    try:
        knee = np.array([_number(name, r[ki], i + 1) for i, r in enumerate(rows)])
        t = np.array([_number(name, r[ti], i + 1) for i, r in enumerate(rows)])
        pct = None if pi is None else np.array([_number(name, r[pi], i + 1) for i, r in enumerate(rows)])
    except IndexError:
        raise KneeCurveError(f"{name}: a row has fewer values than there are column labels") from None
    in_deg = header.get("indegrees", "no") == "yes"
    if not np.all(np.isfinite(knee)):
        raise KneeCurveError(f"{name}: {col} has a value that is not a number")
    if not in_deg:
        if knee.size and float(np.max(np.abs(knee))) > 2.0 * math.pi:
            raise KneeCurveError(f"{name}: {col} exceeds 2 pi but the header does not say inDegrees=yes")
        knee = np.degrees(knee)
    if pct is None:
        if t.size < 2 or not t[-1] > t[0]:
            raise KneeCurveError(f"{name}: the time column does not advance")
        pct = 100.0 * (t - t[0]) / (t[-1] - t[0])
    _check_pct(name, pct)
    knee, flipped = _signed(name, knee)
    return KneeCurve(np.linspace(0.0, 100.0, N_POINTS), _resample(pct, knee), str(path), col, flipped, in_deg)


def _read_csv(path: Path) -> KneeCurve:
    import csv

    name = path.name
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if not rows:
        raise KneeCurveError(f"{name}: empty")
    first = [c.strip() for c in rows[0]]
    try:
        [float(c) for c in first[:2]]
        has_header = False
    except ValueError:
        has_header = True
    if has_header:
        low = [c.lower() for c in first]
        pi = next((i for i, c in enumerate(low) if any(w in c for w in ("pct", "percent", "cycle"))), None)
        ki = next((i for k in KNEE_COLUMNS for i, c in enumerate(low) if c.startswith(k)), None)
        if ki is None:
            ki = next((i for i, c in enumerate(low) if "knee" in c), None)
        if pi is None or ki is None:
            raise KneeCurveError(f"{name}: needs a % cycle column (pct, percent or cycle in its name) and a knee "
                                 f"column (knee in its name); its columns: {', '.join(first[:8])}")
        col, body = first[ki], rows[1:]
    else:
        if len(first) < 2:
            raise KneeCurveError(f"{name}: needs two columns (% cycle, knee flexion in degrees)")
        pi, ki, col, body = 0, 1, "column 2", rows
    try:
        pct = np.array([_number(name, r[pi], i + 1) for i, r in enumerate(body)])
        knee = np.array([_number(name, r[ki], i + 1) for i, r in enumerate(body)])
    except IndexError:
        raise KneeCurveError(f"{name}: a row has fewer values than the header") from None
    _check_pct(name, pct)
    if not np.all(np.isfinite(knee)):
        raise KneeCurveError(f"{name}: the knee column has a value that is not a number")
    knee, flipped = _signed(name, knee)
    return KneeCurve(np.linspace(0.0, 100.0, N_POINTS), _resample(pct, knee), str(path), col, flipped, True)


def read_knee_curve(path: str | os.PathLike) -> KneeCurve:
    """The knee curve of a ``.mot``/``.sto``/``.csv`` file (module docstring); :class:`KneeCurveError`
    (one line) for a file that cannot be used, ``OSError`` for one that cannot be read."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CURVE_SUFFIXES:
        raise KneeCurveError(f"knee curve file must end in {', '.join(CURVE_SUFFIXES)}, got {path.name!r}")
    if not path.is_file():
        raise KneeCurveError(f"knee curve file {str(path)!r} does not exist")
    return _read_csv(path) if suffix == ".csv" else _read_storage(path)


def model_knee_curve(gait: Any, n: int = N_POINTS) -> KneeCurve:
    """The model's knee flexion over the cycle (:func:`mjgait.gait.measures.cycle_angles`)."""
    from mjgait.gait.measures import cycle_angles

    ca = cycle_angles(gait.step, n=n)
    return KneeCurve(ca["pct"], ca["knee_deg"], source="model", column="knee_deg")


def _peak(curve: KneeCurve) -> tuple[float, float]:
    """Peak swing flexion (deg) and its % cycle, refined by the parabola through the top three samples."""
    lo, hi = SWING_PCT
    idx = np.flatnonzero((curve.pct >= lo) & (curve.pct <= hi))
    i = int(idx[np.argmax(curve.knee_deg[idx])])
    x, y = curve.pct, curve.knee_deg
    if i - 1 in idx and i + 1 in idx:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0.0:
            d = 0.5 * (y0 - y2) / den
            if abs(d) <= 1.0:
                return float(y1 - 0.25 * (y0 - y2) * d), float(x[i] + d * (x[i + 1] - x[i]))
    return float(y[i]), float(x[i])


def compare(patient: KneeCurve, model: KneeCurve) -> KneeComparison:
    """RMS over swing, peak and peak-timing differences (patient - model), on the 101-point grid."""
    if patient.pct.shape != model.pct.shape or not np.allclose(patient.pct, model.pct):
        raise ValueError("both curves must be on the same % cycle grid")
    lo, hi = SWING_PCT
    sw = (patient.pct >= lo) & (patient.pct <= hi)
    rms = float(np.sqrt(np.mean((patient.knee_deg[sw] - model.knee_deg[sw]) ** 2)))
    pp, tp = _peak(patient)
    pm, tm = _peak(model)
    return KneeComparison(rms, pp - pm, tp - tm)
