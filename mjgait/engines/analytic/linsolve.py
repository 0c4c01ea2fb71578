"""Small dense linear systems of the analytic engine, compiled: the augmented systems of the impulses
and the right-hand side's reduced system.

For these sizes (2 to 9 unknowns) a plain partial-pivoting elimination is several times faster than a
LAPACK call through numba, whose fixed overhead dominates. ``gauss_solve_work`` is the elimination on
a scratch array at two offsets, the form the right-hand side calls, which must neither allocate nor make
views of its scratch array (:mod:`mjgait.engines.analytic.compiled`, on why); ``gauss_solve`` runs it on
a copy of a matrix and a vector.
"""

from __future__ import annotations

import numpy as np

from mjgait.infra.jit import njit

__all__ = ["gauss_solve", "gauss_solve_work", "augmented", "impulse_solve"]


@njit(cache=True)
def augmented(M, D):
    """The augmented matrix [[M, D^T], [D, 0]] of eqs. (22), (28) and (31)."""
    n = M.shape[0]
    nc = D.shape[0]
    A = np.zeros((n + nc, n + nc))
    # element by element (see integrate._record)
    for i in range(n):
        for j in range(n):
            A[i, j] = M[i, j]
        for k in range(nc):
            A[n + k, i] = D[k, i]
            A[i, n + k] = D[k, i]
    return A


@njit(cache=True, inline="always")
def gauss_solve_work(work, a0, b0, n):
    """Solve the n x n system whose matrix is ``work[a0:a0 + n * n]`` (row-major) and right-hand side
    ``work[b0:b0 + n]`` in place, by Gaussian elimination with partial pivoting: the solution is left at
    ``work[b0:b0 + n]``, the matrix's entries are overwritten. It works on the scratch array itself, with
    no views of it, whose creation numba counts as references (the right-hand side calls it ~650 times
    a step). Raises ``LinAlgError`` on a zero pivot column."""
    for col in range(n):
        piv = col
        best = abs(work[a0 + col * n + col])
        for r in range(col + 1, n):
            v = abs(work[a0 + r * n + col])
            if v > best:
                best = v
                piv = r
        if best == 0.0:
            raise np.linalg.LinAlgError("singular augmented system")
        if piv != col:
            for c in range(col, n):
                tmp = work[a0 + col * n + c]
                work[a0 + col * n + c] = work[a0 + piv * n + c]
                work[a0 + piv * n + c] = tmp
            tmp = work[b0 + col]
            work[b0 + col] = work[b0 + piv]
            work[b0 + piv] = tmp
        inv = 1.0 / work[a0 + col * n + col]
        for r in range(col + 1, n):
            fac = work[a0 + r * n + col] * inv
            if fac != 0.0:
                for c in range(col + 1, n):
                    work[a0 + r * n + c] -= fac * work[a0 + col * n + c]
                work[b0 + r] -= fac * work[b0 + col]
    for r in range(n - 1, -1, -1):
        acc = work[b0 + r]
        for c in range(r + 1, n):
            acc -= work[a0 + r * n + c] * work[b0 + c]
        work[b0 + r] = acc / work[a0 + r * n + r]


@njit(cache=True)
def gauss_solve(A, b):
    """Solve A x = b for a small dense system (partial pivoting): x is written into ``b`` and returned;
    ``A`` is left as it is. :func:`gauss_solve_work` on a copy of both.

    For the (6 + nc)-square augmented systems this is several times faster than a
    LAPACK call through numba, whose fixed overhead dominates at this size.
    """
    n = b.shape[0]
    work = np.empty(n * (n + 1))
    for r in range(n):
        for c in range(n):
            work[r * n + c] = A[r, c]
        work[n * n + r] = b[r]
    gauss_solve_work(work, 0, n * n, n)
    for r in range(n):
        b[r] = work[n * n + r]
    return b


@njit(cache=True)
def impulse_solve(M, D, Qd_minus, gen_impulse):
    """Velocity after an impulse with constraints D held (eqs. 28, 31 with e = 0).

    Solves ``[[M, D^T], [D, 0]] [Qd+; rho] = [M Qd- + gen_impulse; 0]``.
    Returns (Qd+ (6,), rho (nc,)); the constraint impulse on the walker is ``-D^T rho``.
    """
    nc = D.shape[0]
    A = augmented(M, D)
    b = np.zeros(6 + nc)
    for r in range(6):
        acc = gen_impulse[r]
        for c in range(6):
            acc += M[r, c] * Qd_minus[c]
        b[r] = acc
    x = gauss_solve(A, b)
    return x[:6].copy(), x[6:].copy()
