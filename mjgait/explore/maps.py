"""ΔKFS maps of the explorer: crouch x push-off and crouch x hip stiffness, on coarse grids.

The grids ship with the package (``data/maps.json``, written by
``python -m mjgait.explore.maps``); each point is the analytic gait continued
from its grid neighbour, ``null`` where no stable gait was found.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAPS_PATH", "load_maps", "compute_maps", "main"]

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


def compute_maps() -> dict[str, Any]:
    """Both maps as one JSON-ready dict (about a minute, analytic engine)."""
    return {
        "crouch_deg": CROUCH_DEG.tolist(),
        "pushoff": {"field": "pushoff_Ns", "unit": "N s", "values": PUSHOFF_NS.tolist(),
                    "delta_kfs_deg": _grid("pushoff_Ns", PUSHOFF_NS)},
        "hip_k": {"field": "hip_k_Nm_per_rad", "unit": "N m/rad", "values": HIP_K_NM_PER_RAD.tolist(),
                  "delta_kfs_deg": _grid("hip_k_Nm_per_rad", HIP_K_NM_PER_RAD)},
    }


@functools.lru_cache(maxsize=1)
def load_maps() -> dict[str, Any]:
    """The shipped maps."""
    return json.loads(MAPS_PATH.read_text())


def main(argv: list[str] | None = None) -> int:
    """Recompute the shipped maps: ``python -m mjgait.explore.maps [OUT.json]``."""
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else MAPS_PATH
    out.write_text(json.dumps(compute_maps()) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
