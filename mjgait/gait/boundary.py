"""The boundary of the stable region in two parameters, as curves: each edge continued across a second parameter.

A 2-D map of the walker (crouch x push-off, crouch x hip stiffness) is bounded by edges of its gait branches.
:func:`boundary_curve` follows one of them across the map: at each value of the row parameter it continues the
gait in the edge parameter from just inside the edge found at the previous row, and locates the edge where the
stable gait ends (:func:`mjgait.gait.edges.find_edges`). The edge's kind may change along the curve (a fold
curve meeting a border, say): each point keeps its own kind and constraint, so the curve shows where.

Each row costs one gait solve and a short branch (tens of step maps), against a whole row of failing Newton
solves for a grid that has to find the same edge by bisection.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mjgait.engines.base import Engine
from mjgait.engines.registry import resolve_engine
from mjgait.gait.bifurcation import json_number
from mjgait.gait.edges import field_range, find_edges
from mjgait.walker.params import WalkerParams

__all__ = ["CURVE_COLUMNS", "boundary_curve", "write_curve_csv"]

#: columns of a boundary curve's CSV, one row per value of the row parameter
CURVE_COLUMNS = ("row_value", "edge_value", "kind", "constraint", "multiplier", "tol", "engine", "reason")


def _start_point(base: WalkerParams, edge_field: str, value: float, engine: Engine, direction: int):
    """The stable gait at ``edge_field = value`` (stepping back towards the nominal value when it is not)."""
    from mjgait.gait.continuation import find_gait

    nominal = float(getattr(WalkerParams(), edge_field))
    for frac in (0.0, 0.25, 0.5, 1.0):
        x = value + frac * (nominal - value)
        g = find_gait(base.replace(**{edge_field: x}), engine=engine.name)
        if g.stable:
            return x, g
    return None, g


def boundary_curve(base: WalkerParams, edge_field: str, row_field: str, rows: Sequence[float], *,
                   direction: int = 1, start: float | None = None, back: float | None = None,
                   engine: str | Engine = "analytic") -> list[dict[str, Any]]:
    """The stable region's edge in ``edge_field`` (reached going ``direction`` from ``start``) at each value of
    ``row_field`` in ``rows``: one dict per row with the columns of :data:`CURVE_COLUMNS`.

    start: where the first row's branch starts (default: the nominal walker's value of ``edge_field``); each
    later row starts ``back`` (default: two arclength steps) inside the previous row's edge."""
    eng = resolve_engine(engine)
    lo, hi = field_range(edge_field)
    field_range(row_field)  # a number field, or ValueError
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    from mjgait.gait.edges import default_steps

    back = 2.0 * default_steps(edge_field)[1] if back is None else float(back)
    x0 = float(getattr(WalkerParams(), edge_field)) if start is None else float(start)
    out: list[dict[str, Any]] = []
    for r in rows:
        params = base.replace(**{row_field: float(r)})
        row: dict[str, Any] = {"row_value": float(r), "edge_value": math.nan, "kind": "", "constraint": "",
                               "multiplier": math.nan, "tol": math.nan, "engine": eng.name, "reason": ""}
        x, g = _start_point(params, edge_field, min(max(x0, lo), hi), eng, direction)
        if x is None:
            row["reason"] = f"no stable gait to start from: {g.reason or g.status}"
            out.append(row)
            continue
        rng = (x, hi) if direction > 0 else (lo, x)
        es = find_edges(params.replace(**{edge_field: x}), edge_field, direction=direction, engine=eng,
                        p_range=rng, guess=g.fixed_point, with_gaits=False, max_points=80)
        st = es.stable_edge
        if st is None:
            row["reason"] = f"no edge found ({es.branch.end})"
        else:
            row.update(edge_value=st.value, kind=st.kind, constraint=st.edge.constraint,
                       multiplier=st.edge.multiplier, tol=st.edge.tol)
            x0 = st.value - direction * back
        out.append(row)
    return out


def write_curve_csv(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """Write a boundary curve as CSV (atomically: a temporary file renamed over the target)."""
    from mjgait.infra.outputs import atomic_path

    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=CURVE_COLUMNS)
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if isinstance(row[k], float) and not math.isfinite(row[k])
                            else (repr(row[k]) if isinstance(row[k], float) else row[k])) for k in CURVE_COLUMNS})
    return Path(path)


def curve_dicts(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The curve as JSON-able dicts (non-finite numbers as None)."""
    return [{k: (json_number(v) if isinstance(v, float) else v) for k, v in row.items()} for row in rows]
