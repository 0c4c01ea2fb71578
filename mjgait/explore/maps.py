"""ΔKFS maps of the explorer: crouch x push-off and crouch x hip stiffness, on coarse grids.

The grids ship with the package (``data/maps.json``, written by
``python -m mjgait.explore.maps``); each point is the analytic gait continued
from its grid neighbour, ``null`` where no stable gait was found. Beside each grid,
``boundary``: the stable region's crouch edge at each row, located by continuation
(:func:`mjgait.gait.boundary.boundary_curve`), which the page draws over the map as a curve:
the grid shows where the edge lies to a grid step, the curve where it is.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAPS_PATH", "load_maps", "compute_maps", "compute_boundaries", "boundary", "main"]

MAPS_PATH = Path(__file__).resolve().parent / "data" / "maps.json"
CROUCH_DEG = np.arange(0.0, 30.01, 2.0)
PUSHOFF_NS = np.arange(16.0, 100.01, 6.0)
HIP_K_NM_PER_RAD = np.arange(0.0, 5.01, 0.5)


def _grid(other: str, values: np.ndarray) -> list[list[float | None]]:
    """ΔKFS (deg) rows over ``values`` of ``other``, columns over CROUCH_DEG (row-wise continuation)."""
    from mjgait.gait.continuation import find_gait
    from mjgait.walker.params import WalkerParams

    rows = []
    for x in values:
        p = WalkerParams(**{other: float(x)})
        g = find_gait(p, engine="analytic")
        row: list[float | None] = []
        for c in CROUCH_DEG:
            if g.fixed_point is not None:
                g_new = find_gait(p.replace(crouch_deg=float(c)), engine="analytic", guess=g.fixed_point,
                                  guess_params=g.params)
            else:
                g_new = g
            ok = g_new.periodic and g_new.stable
            row.append(round(float(g_new.measures["delta_kfs_deg"]), 3) if ok else None)
            if g_new.fixed_point is not None:
                g = g_new
        rows.append(row)
    return rows


def boundary(other: str, values: np.ndarray) -> list[dict[str, Any]]:
    """The stable region's crouch edge at each of ``values`` of ``other`` (a row of the map), as
    :func:`mjgait.gait.boundary.boundary_curve` locates it (kind, critical multiplier, constraint): the
    boundary curve the page draws over the map, JSON-ready (a row with no edge has ``edge_value`` None
    and its ``reason``)."""
    from mjgait.gait.boundary import boundary_curve, curve_dicts
    from mjgait.walker.params import WalkerParams

    rows = boundary_curve(WalkerParams(), "crouch_deg", other, [float(x) for x in values], direction=1)
    return curve_dicts(rows)


def compute_boundaries() -> dict[str, list[dict[str, Any]]]:
    """The boundary curve of each map (a few minutes, analytic engine): ``{"pushoff": [...], "hip_k": [...]}``."""
    return {"pushoff": boundary("pushoff_Ns", PUSHOFF_NS), "hip_k": boundary("hip_k_Nm_per_rad", HIP_K_NM_PER_RAD)}


def compute_maps() -> dict[str, Any]:
    """Both maps and their boundary curves as one JSON-ready dict (minutes, analytic engine)."""
    curves = compute_boundaries()
    return {
        "crouch_deg": CROUCH_DEG.tolist(),
        "pushoff": {"field": "pushoff_Ns", "unit": "N s", "values": PUSHOFF_NS.tolist(),
                    "delta_kfs_deg": _grid("pushoff_Ns", PUSHOFF_NS), "boundary": curves["pushoff"]},
        "hip_k": {"field": "hip_k_Nm_per_rad", "unit": "N m/rad", "values": HIP_K_NM_PER_RAD.tolist(),
                  "delta_kfs_deg": _grid("hip_k_Nm_per_rad", HIP_K_NM_PER_RAD), "boundary": curves["hip_k"]},
    }


@functools.lru_cache(maxsize=1)
def load_maps() -> dict[str, Any]:
    """The shipped maps."""
    return json.loads(MAPS_PATH.read_text())


def main(argv: list[str] | None = None) -> int:
    """Recompute the shipped maps: ``python -m mjgait.explore.maps [--boundaries] [OUT.json]``
    (``--boundaries``: only the boundary curves, added to the maps already in OUT.json)."""
    args = list(sys.argv[1:] if argv is None else argv)
    only_curves = "--boundaries" in args
    args = [a for a in args if a != "--boundaries"]
    out = Path(args[0]) if args else MAPS_PATH
    if only_curves:
        data = json.loads(out.read_text())
        for which, curve in compute_boundaries().items():
            data[which]["boundary"] = curve
    else:
        data = compute_maps()
    out.write_text(json.dumps(data) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
