"""The compiled code reads the walker's named points and scalars by name.

The contact rows, the sole's lowest point and the event functions take their point
rows from ``geometry.POINT_ROW`` (as compile-time constants) and their numbers from
the scalars record: checked here against the Python-side name lookups and
WalkerParams: exactly where the same floating-point operations run on the same numbers,
to 1e-14 m against segment_points (vectorized sums in another order: round-off only; a
wrong row is off by centimetres).
"""

from __future__ import annotations

import numpy as np
import pytest

from mjgait.engines.analytic.dynamics import CONTACT_ARC, CONTACT_TOE, compiled_model, constraints
from mjgait.engines.analytic.integrate import EV_NAMES, event_values
from mjgait.walker.geometry import (
    POINT_NAMES,
    POINT_ROW,
    SCALARS_DTYPE,
    model_arrays,
    point_jac,
    point_pos,
    point_row,
    rolling_jac,
    segment_points,
    sole_lowest,
)
from mjgait.walker.params import WalkerParams
from mjgait.walker.sole import sole_geometry, sole_lowest_world

Q = np.array([0.1, 0.9, 0.2, -0.1, -0.3, -0.5])
QD = np.array([0.8, -0.1, -1.0, -1.0, 0.5, 2.0])


@pytest.fixture(scope="module", params=[0.0, 22.5])
def params(request):
    return WalkerParams(crouch_deg=request.param, hip_k_Nm_per_rad=1.5)


def test_scalars_record_holds_the_params(params):
    s = model_arrays(params).scalars
    assert s.dtype == SCALARS_DTYPE and s.shape == (1,)
    assert s[0]["crouch_rad"] == params.crouch_rad
    assert s[0]["hip_k_Nm_per_rad"] == params.hip_k_Nm_per_rad
    assert s[0]["gravity_m_s2"] == params.gravity_m_s2
    for name, value in sole_geometry(params)._asdict().items():
        assert s[0][name] == value, name


def test_point_rows_follow_the_name_table(params):
    m = model_arrays(params)
    assert [point_row(n, 0) for n in POINT_NAMES] == list(range(len(POINT_NAMES)))
    pts = segment_points(Q, params)
    for leg, tag in ((0, "st"), (1, "sw")):
        for name in POINT_NAMES:
            np.testing.assert_allclose(point_pos(Q, *m.point(name, leg)), pts[f"{name}_{tag}"], rtol=0, atol=1e-14)
            assert m.row(name, leg) == POINT_ROW[name] + len(POINT_NAMES) * leg


@pytest.mark.parametrize("contact", [CONTACT_ARC, CONTACT_TOE])
def test_compiled_contact_rows_are_the_named_points(params, contact):
    m = model_arrays(params)
    D, _, _ = constraints(Q, QD, m.pa, m.pb, m.scalars, contact, True, True, 0.0)
    expected = rolling_jac(m, Q, 0) if contact == CONTACT_ARC else point_jac(Q, *m.point("toe", 0))
    np.testing.assert_array_equal(D[:2], expected)
    np.testing.assert_array_equal(D[2], [0, 0, 1, -1, 0, 0])  # stance knee lock
    np.testing.assert_array_equal(D[3], [0, 0, 0, 0, 1, -1])  # swing knee lock


@pytest.mark.parametrize("leg", [0, 1])
def test_sole_lowest_is_taken_at_the_ankle(params, leg):
    tag = ("st", "sw")[leg]
    ankle = segment_points(Q, params)[f"ankle_{tag}"]
    expected = sole_lowest_world(ankle[0], ankle[1], Q[3 + 2 * leg], *sole_geometry(params))
    m = model_arrays(params)
    assert sole_lowest(Q, m.pa, m.pb, m.scalars, leg) == pytest.approx(expected, rel=0, abs=1e-14)


def test_event_functions_read_the_named_scalars(params):
    model = compiled_model(model_arrays(params))
    y = np.concatenate([Q, QD])
    g = event_values(y, model, CONTACT_ARC, False, 0.0, 0.3)
    ev = {n: i for i, n in enumerate(EV_NAMES)}
    assert g[ev["toe"]] == -Q[3] - params.toe_arc_angle_rad
    assert g[ev["knee_strike"]] == Q[4] - Q[5] - params.crouch_rad
    assert g[ev["fall"]] == Q[1] - 0.3
    assert g[ev["hip_backwards"]] == QD[0]
