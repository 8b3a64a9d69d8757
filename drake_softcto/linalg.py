"""Small dense linear algebra compiled (numba), for the per-knot kernels.

Cholesky factorization and solves of the 7x7 (or any small) positive
definite matrices of the arm's mass matrix and DDP's ``Q_uu``: called
from other compiled code, where LAPACK's per-call overhead would dominate
at these sizes. Also the maximum the kernels' reductions share
(:func:`max_keep_nan`, NaN kept as ``np.max`` keeps it).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cholesky(H, Lf):
    """Lower Cholesky factor ``Lf`` of ``H`` (False if ``H`` is not
    positive definite)."""
    n = H.shape[0]
    for i in range(n):
        for j in range(i + 1):
            acc = H[i, j]
            for k in range(j):
                acc -= Lf[i, k] * Lf[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                Lf[i, i] = np.sqrt(acc)
            else:
                Lf[i, j] = acc / Lf[j, j]
        for j in range(i + 1, n):
            Lf[i, j] = 0.0
    return True


@njit(cache=True)
def cho_solve(Lf, B):
    """``H^-1 B`` in place (``B`` (n, m)) from :func:`cholesky`'s
    factor."""
    n, m = B.shape
    for c in range(m):
        for i in range(n):
            acc = B[i, c]
            for j in range(i):
                acc -= Lf[i, j] * B[j, c]
            B[i, c] = acc / Lf[i, i]
        for i in range(n - 1, -1, -1):
            acc = B[i, c]
            for j in range(i + 1, n):
                acc -= Lf[j, i] * B[j, c]
            B[i, c] = acc / Lf[i, i]


@njit(cache=True)
def max_keep_nan(worst, value):
    """``max(worst, value)``, NaN if either is NaN (as ``np.max``
    propagates it)."""
    if worst != worst or value != value:
        return np.nan
    return value if value > worst else worst
