"""The integrator's kernels that read the walker's flat array against the forms they replace, bit for bit.

The event functions, the last (first-same-as-last) stage of a DOP853 step and the right-hand side's small
linear solve run on :attr:`CompiledModel.flat` and the scratch array instead of the walker's tuple of
arrays and views of it, so that numba counts no references on each call. They run the same floating-point
operations on the same numbers as the forms they replace, so every comparison here is exact: no tolerance.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mjgait.engines.analytic.dynamics import (
    CONTACT_ARC,
    CONTACT_HELD,
    CONTACT_NONE,
    CONTACT_TOE,
    compiled_model,
)
from mjgait.engines.analytic.events import EV_NAMES, REARM_HEIGHT_M
from mjgait.engines.analytic.integrate import _NS, _NX, _rk_step, event_values, phase_rhs
from mjgait.engines.analytic.linsolve import gauss_solve, gauss_solve_work
from mjgait.gait.continuation import find_gait
from mjgait.walker.geometry import model_arrays, sole_lowest
from mjgait.walker.params import WalkerParams

EV = {n: i for i, n in enumerate(EV_NAMES)}


@pytest.fixture(scope="module")
def nominal_gait():
    g = find_gait(WalkerParams())
    assert g.periodic, g.reason
    return g


@pytest.mark.parametrize("params", [WalkerParams(), WalkerParams(crouch_deg=22.5),
                                    WalkerParams(slope_deg=3.0, hip_k_Nm_per_rad=2.0)])
def test_swing_sole_event_equals_sole_lowest_bit_for_bit(params, nominal_gait):
    """The heel-strike event functions (the swing sole's lowest point over the floor, and the re-arm
    height above it) read the swing ankle's row and the sole's numbers from the flat array: equal to
    ``sole_lowest`` on the walker's point table, exactly, at states along a gait (the sole's lowest point
    on its arc, at its toe and at its heel: all three kinds are met along a step's swing)."""
    g = nominal_gait
    model = compiled_model(model_arrays(params))
    m = model_arrays(params)
    kinds = set()
    q, qd = g.step.q, g.step.qd
    for i in range(q.shape[0]):
        y = np.concatenate([q[i], qd[i]])
        for y_floor in (0.0, 0.013):
            ev = event_values(y, model, CONTACT_ARC, False, 0.0, 0.3, y_floor)
            _, h, kind = sole_lowest(q[i], m.pa, m.pb, m.scalars, 1)
            kinds.add(kind)
            assert ev[EV["heel_crossing"]] == h - y_floor, i
            assert ev[EV["heel_rearm"]] == (h - y_floor) - REARM_HEIGHT_M, i
    assert len(kinds) >= 2  # the comparison covered more than one branch of the sole


def test_last_stage_on_the_flat_array_equals_the_tuple_form(nominal_gait):
    """A DOP853 step whose last stage runs on the flat array (no joint torques) equals the same step with
    that stage on the walker's tuple (the same walker marked as having joint torques, all of them zero):
    the new state, the stages and the multipliers, in every contact and knee mode."""
    p = WalkerParams()
    fast = compiled_model(model_arrays(p))
    assert not fast.torque_on and not np.any(fast.torque[:, [0, 3, 6, 8]])
    slow = fast._replace(torque_on=True, work=fast.work.copy(), clock=np.zeros(2))
    q, qd = nominal_gait.step.q, nominal_gait.step.qd
    rows = range(0, q.shape[0], max(1, q.shape[0] // 12))
    modes = list(itertools.product(rows, (CONTACT_ARC, CONTACT_TOE, CONTACT_NONE, CONTACT_HELD), (False, True)))
    assert len(modes) > 50
    for i, contact, locked in modes:
        y = np.concatenate([q[i], qd[i]])
        out = []
        for model in (fast, slow):
            k0 = phase_rhs(y, model, contact, locked, 0.01)[0]
            K, yy = np.zeros((_NX, 12)), np.zeros(12)
            y_new, lam = _rk_step(y, k0, 2e-3, model, contact, locked, 0.01, K, yy)
            out.append((y_new, lam, K[:_NS + 1]))
        for a, b in zip(out[0], out[1], strict=True):
            assert np.array_equal(a, b, equal_nan=True), (i, contact, locked)


def _reference_elimination(A, b):
    """Gaussian elimination with partial pivoting in plain Python floats (the same IEEE operations, in the
    same order, as the compiled solver is meant to run): x, or None for a zero pivot column."""
    n = len(b)
    A = [list(map(float, row)) for row in A]
    b = list(map(float, b))
    for col in range(n):
        piv = max(range(col, n), key=lambda r: (abs(A[r][col]), -r))
        if abs(A[piv][col]) == 0.0:
            return None
        if piv != col:
            A[col][col:], A[piv][col:] = A[piv][col:], A[col][col:]
            b[col], b[piv] = b[piv], b[col]
        inv = 1.0 / A[col][col]
        for r in range(col + 1, n):
            fac = A[r][col] * inv
            if fac != 0.0:
                for c in range(col + 1, n):
                    A[r][c] -= fac * A[col][c]
                b[r] -= fac * b[col]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= A[r][c] * b[c]
        b[r] = acc / A[r][r]
    return np.array(b)


def test_gauss_solve_on_the_scratch_array_is_the_partial_pivoting_elimination():
    """The right-hand side solves its reduced system in place in the scratch array (``gauss_solve_work``;
    ``gauss_solve`` runs it on a copy): both equal a plain-Python elimination with the same pivoting,
    bit for bit, rows that need a swap included, write nothing outside the system and leave ``gauss_solve``'s
    matrix as it was; a singular system is refused."""
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 4, 5):
        for _ in range(40):
            A = rng.normal(size=(n, n))
            A[0, 0] *= 1e-3  # the first pivot is small: rows are swapped
            b = rng.normal(size=n)
            ref = _reference_elimination(A, b)
            work = np.full(40, np.nan)
            work[3:3 + n * n] = A.ravel()
            work[30:30 + n] = b
            gauss_solve_work(work, 3, 30, n)
            assert work[30:30 + n].tobytes() == ref.tobytes()
            assert np.isnan(work[:3]).all() and np.isnan(work[30 + n:]).all()  # nothing written outside
            A0 = A.copy()
            assert gauss_solve(A, b.copy()).tobytes() == ref.tobytes() and np.array_equal(A, A0)
    work = np.zeros(20)
    work[4:8] = [1.0, 2.0, 2.0, 4.0]
    with pytest.raises(np.linalg.LinAlgError):
        gauss_solve_work(work, 4, 10, 2)
