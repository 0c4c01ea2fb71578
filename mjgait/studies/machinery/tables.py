"""The results table of a study: ``results.csv`` columns and rows, and reading it back.

One row per point, sorted (grid points by parameter value, then edge points);
columns named as the record keys (:mod:`mjgait.gait.record`), ``energy_J.*``
flattened, the Floquet multiplier magnitudes as ``floquet_abs_1..3`` (largest
first; empty when fewer), the fixed point as ``fixed_point.<name>``. Timings are
kept out of it, so it is identical for local, Dask and resumed runs.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from mjgait.studies.machinery.files import Study
from mjgait.walker.params import GAIT_PARAMS, WalkerParams
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, SECTION_NAMES

__all__ = ["FLOQUET_COLUMNS", "StudyTable", "csv_columns", "csv_text", "read_results", "sort_key"]

#: one column per Floquet multiplier magnitude (the reduced section state has 3)
FLOQUET_COLUMNS = tuple(f"floquet_abs_{i}" for i in range(1, len(SECTION_NAMES) + 1))
_TEXT = ("role", "branch", "status", "reason")
_DEFAULTS: dict[str, float] = WalkerParams().to_dict()


def csv_columns(study: Study) -> list[str]:
    """Column names of ``results.csv`` for ``study``."""
    extra = [p for p in study.varied if p not in GAIT_PARAMS]
    if study.targets:
        extra += [a for a in study.targets.adjust if a not in GAIT_PARAMS and a not in extra]
    cols = ["role", "branch", *GAIT_PARAMS, *extra]
    cols += ["status", "reason", "periodic", "stable", "knee_locked_by_impact", *MEASURE_KEYS]
    cols += [f"energy_J.{k}" for k in ENERGY_KEYS]
    cols += [*FLOQUET_COLUMNS, "pushoff_direction_deg"] + [f"fixed_point.{n}" for n in SECTION_NAMES]
    return cols


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def _csv_row(rec: dict[str, Any], cols: list[str]) -> list[str]:
    p = rec.get("params", {})
    fp = rec.get("fixed_point") or [None] * len(SECTION_NAMES)
    fl = list(rec.get("floquet_abs") or [])
    row = []
    for c in cols:
        if c in ("role", "branch"):
            v = rec["meta"][c]
        elif c in p or c in _DEFAULTS:
            v = float(p.get(c, _DEFAULTS[c]))
        elif c.startswith("fixed_point."):
            v = fp[SECTION_NAMES.index(c.split(".", 1)[1])]
        elif c in FLOQUET_COLUMNS:
            i = FLOQUET_COLUMNS.index(c)
            v = float(fl[i]) if i < len(fl) else None
        else:
            v = rec.get(c)
        row.append(_fmt(v))
    return row


def sort_key(rec: dict[str, Any], study: Study) -> tuple:
    p = rec.get("params", {})
    return (rec["meta"]["role"] != "grid",) + tuple(float(p.get(v, 0.0)) for v in study.varied)


def csv_text(records: list[dict[str, Any]], cols: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in records:
        w.writerow(_csv_row(r, cols))
    return buf.getvalue()


class StudyTable(list):
    """The rows of a study's ``results.csv`` (a list of dicts), with :meth:`to_frame`."""

    def to_frame(self):
        """The rows as a pandas DataFrame, one column per CSV column (``floquet_abs`` split into
        ``floquet_abs_1..3`` as in the CSV). Needs pandas (``pip install 'mjgait[pandas]'``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("DataFrames need pandas: pip install 'mjgait[pandas]' (or pip install pandas)") from None
        flat = []
        for r in self:
            row = {k: v for k, v in r.items() if k != "floquet_abs"}
            fl = list(r.get("floquet_abs") or [])
            for i, col in enumerate(FLOQUET_COLUMNS):
                row[col] = fl[i] if i < len(fl) else float("nan")
            flat.append(row)
        return pd.DataFrame(flat)


def read_results(path: str | Path) -> StudyTable:
    """Read ``results.csv`` back: numbers as float, booleans as bool, ``floquet_abs`` as a list again.
    The result is a list of dicts with ``.to_frame()`` for a pandas DataFrame."""
    rows = StudyTable()
    with open(path, newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            out: dict[str, Any] = {}
            fl: list[float] = []
            for k, v in r.items():
                if k in _TEXT:
                    out[k] = v
                elif v in ("true", "false"):
                    out[k] = v == "true"
                elif k in FLOQUET_COLUMNS:
                    if v:
                        fl.append(float(v))
                else:
                    out[k] = float(v) if v != "" else float("nan")
            out["floquet_abs"] = fl
            rows.append(out)
    return rows
