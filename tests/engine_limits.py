"""The cross-engine limits on a gait's measures, written once for every test that compares MuJoCo's gait with the
analytic one (tests/test_cross_engine.py says why the limits are what they are): 1 % on speed, step length and
frequency, 1 deg on the knee angles named, 1 mm on clearance, and (where asked) each energy within ``energy_rel``
or ``energy_abs`` J."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pytest

from mjgait.walker.results import ENERGY_KEYS


def assert_measures_agree(a: dict[str, Any], m: dict[str, Any], *, knee_keys: Sequence[str] = ("delta_kfs_deg",),
                          energy_rel: float | None = None, energy_abs: float = 0.0) -> None:
    """MuJoCo's measures ``m`` within the limits of the analytic ``a`` (``energy_rel`` None: energies not checked)."""
    for k in ("speed_m_s", "step_length_m", "step_frequency_steps_s"):
        assert m[k] == pytest.approx(a[k], rel=1e-2), k
    for k in knee_keys:
        assert m[k] == pytest.approx(a[k], abs=1.0), k
    assert m["foot_clearance_mm"] == pytest.approx(a["foot_clearance_mm"], abs=1.0)
    if energy_rel is not None:
        for k in ENERGY_KEYS:
            assert m["energy_J"][k] == pytest.approx(a["energy_J"][k], rel=energy_rel, abs=energy_abs), k
